"""Tables the compiler and the runtime both read: the camera presets (§5), the curliness
presets of §4.1, and the default look of hair and head (the render settings' defaults, which
the exporters also use for curves written without render settings)."""

from __future__ import annotations

import math

from .types import CAMERA_PRESETS, Camera

# the default look (sRGB colours, widths in metres)
HAIR_COLOUR = (0.23, 0.14, 0.08)
HEAD_COLOUR = (0.85, 0.66, 0.55)
ROOT_WIDTH = 80e-6
TIP_WIDTH = 30e-6
# A render draws a groom of fewer hairs as densely as this many (render.coverage_hairs): a
# preview at 3,000 hairs has the coverage and colour of the final groom at 50,000.
COVERAGE_HAIRS = 50_000

# A head of about 25 cm with some hair below it: a 30 degree vertical field of view 0.75 m away
# sees 0.40 m top to bottom.
PRESET_TARGET: tuple[float, float, float] = (0.0, -0.03, 0.0)
PRESET_DISTANCE = 0.75
PRESET_FOV = math.radians(30.0)
# The three-quarter view: 45 degrees towards the character's left, 10 degrees above.
_THREE_QUARTER_AZIMUTH = math.radians(45.0)
_THREE_QUARTER_ELEVATION = math.radians(10.0)
_DIRECTIONS = {
    "front": (0.0, 0.0, 1.0),
    "back": (0.0, 0.0, -1.0),
    "left": (1.0, 0.0, 0.0),
    "right": (-1.0, 0.0, 0.0),
}


def preset_camera(name: str) -> Camera:
    """The named camera preset (front, back, left, right, three_quarter) as an IR camera.

    "left" looks at the character's left side (the eye is at +X), "right" at -X."""
    if name == "three_quarter":
        ce, se = math.cos(_THREE_QUARTER_ELEVATION), math.sin(_THREE_QUARTER_ELEVATION)
        direction = (
            math.sin(_THREE_QUARTER_AZIMUTH) * ce,
            se,
            math.cos(_THREE_QUARTER_AZIMUTH) * ce,
        )
    elif name in _DIRECTIONS:
        direction = _DIRECTIONS[name]
    else:
        known = ", ".join(CAMERA_PRESETS)
        raise ValueError(f"unknown camera preset {name!r}; expected one of {known}")
    eye = tuple(t + PRESET_DISTANCE * d for t, d in zip(PRESET_TARGET, direction, strict=True))
    return Camera(
        eye=(float(eye[0]), float(eye[1]), float(eye[2])),
        target=PRESET_TARGET,
        up=(0.0, 1.0, 0.0),
        fov=PRESET_FOV,
        preset=name,
    )


def preset_waves(
    name: str, magnitude: float, period: float, phase: float
) -> tuple[dict[str, float], dict[str, float]]:
    """The three natural waves of §4.1 as (x, y) parameter dicts of Eq. (4)/(5).
    uniplanar: a sine on x, nothing on y.
    helix: a sine on x and a (negated) cosine on y of the same magnitude: the runtime keeps
      roots fixed (it moves each vertex by Wave(t) - Wave(0)), so y phi0 = phase - pi/2 puts
      the helix axis `magnitude` outwards of the sweep and the strand never dips into the head.
    dished: a sine on x and on y m/2 sin(2 theta - pi/2) + m/2 = m sin^2(theta), never
      negative, half the period (y = x^2 / m)."""
    f = 1.0 / period
    x = {"A": magnitude, "P0": f, "phi0": phase}
    if name == "uniplanar":
        y: dict[str, float] = {}
    elif name == "helix":
        y = {"A": magnitude, "P0": f, "phi0": phase - math.pi / 2}
    elif name == "dished":
        y = {
            "A": magnitude / 2,
            "P0": 2 * f,
            "phi0": 2 * phase - math.pi / 2,
            "bias": magnitude / 2,
        }
    else:
        raise ValueError(f"unknown curl preset {name!r}")
    return x, y
