"""The typed IR: what the compiler hands the runtime.

Rules of the IR (every lowering obeys them, every runtime stage may rely on them):
- Frozen dataclasses only; tuples, never lists; no lark objects, no AST nodes.
- SI units everywhere: lengths in metres, angles in radians, fractions in 0..1,
  colours as linear-free sRGB triples in 0..1 (as written by the user, #rrggbb / 255).
- Every default is explicit: a field the user did not write holds the default value.
- Every random draw of the script (uniform(), normal()) is already drawn.
- Rigid transforms are 4x4 row-major matrices (local -> world) as 16-tuples.
- Names are resolved: a primitive's domain lists region names that exist in the style.

`to_json(ir)` is the one canonical printer (sorted keys, fixed float formatting).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any

IR_VERSION = 1

Vec3 = tuple[float, float, float]
Mat4 = tuple[float, ...]  # 16 floats, row-major, local -> world
Colour = tuple[float, float, float]

IDENTITY: Mat4 = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)


# ---------------------------------------------------------------- head (§1.1 input)
@dataclass(frozen=True)
class BuiltinHead:
    """The head mesh that hairc builds itself (runtime/head.py)."""

    kind: str = "builtin"
    transform: Mat4 = IDENTITY


@dataclass(frozen=True)
class MeshHead:
    """A user mesh: OBJ, glTF or GLB. `scale` is metres per file unit (1cm -> 0.01)."""

    path: str  # absolute path, resolved against the script's folder
    scale: float = 1.0
    transform: Mat4 = IDENTITY
    kind: str = "mesh"


Head = BuiltinHead | MeshHead


# ---------------------------------------------------------------- shearing (§2)
@dataclass(frozen=True)
class Plane:
    """Points x with dot(normal, x) == offset; `normal` is unit length."""

    normal: Vec3
    offset: float


@dataclass(frozen=True)
class FixedLength:
    """Every strand of the region has the same length."""

    length: float
    kind: str = "fixed"


@dataclass(frozen=True)
class BspCut:
    """A BSP leaf: strands rooted here are cut to `plane` (§2: the length of the shortest path
    outside the scalp sphere from the root to the plane). A root on the far side of the plane
    from the sphere centre is already past it: length 0, no hair."""

    plane: Plane
    kind: str = "cut"


@dataclass(frozen=True)
class BspSplit:
    """An inner BSP node: roots with dot(n, x) >= offset go to `above`, others to `below`."""

    plane: Plane
    above: BspNode
    below: BspNode
    kind: str = "split"


BspNode = BspSplit | BspCut


@dataclass(frozen=True)
class BspLength:
    root: BspNode
    kind: str = "bsp"


@dataclass(frozen=True)
class DiamondLength:
    """§2 six-point diamond: lengths at the intersections of the head with the axes of the
    canonical frame at the scalp centroid. top=+Y, bottom=-Y, front=+Z, back=-Z,
    left=+X (the character's left), right=-X. Lengths <= 0 mean no hair there."""

    top: float
    bottom: float
    front: float
    back: float
    left: float
    right: float
    kind: str = "diamond"


LengthModel = FixedLength | BspLength | DiamondLength


# ---------------------------------------------------------------- scalp regions (§2)
@dataclass(frozen=True)
class ContourPoint:
    """A point of the flattened scalp map in polar coordinates about the top of the scalp:
    `azimuth` = atan2(x, z) of the direction from the scalp centroid (0 = front, +pi/2 = the
    character's left), `polar` = angle from +Y (0 = the top of the scalp)."""

    azimuth: float
    polar: float


@dataclass(frozen=True)
class Region:
    """A scalp region (§2): the closed contour through `contour`, linearly interpolated in
    (azimuth, polar) between consecutive points, the azimuth step taken the short way round;
    `share` is its fraction of the style's hairs (None: by visible area, of what the regions
    with explicit shares leave); `length` None means the style's length."""

    name: str
    contour: tuple[ContourPoint, ...]
    share: float | None
    length: LengthModel | None
    sampling: str = "uniform"  # "uniform" | "poisson"


# ---------------------------------------------------------------- falloffs (§3.1)
@dataclass(frozen=True)
class ConstantFalloff:
    value: float = 1.0
    kind: str = "constant"


@dataclass(frozen=True)
class InversePowerFalloff:
    """Eq. (1): IP(r) = s0 / (r - r0)^e, r in metres."""

    s0: float
    r0: float
    e: float
    kind: str = "inverse_power"


@dataclass(frozen=True)
class SmoothFalloff:
    """Eq. (2): s0 up to r0, cosine blend to s1 at r1, s1 beyond."""

    s0: float
    s1: float
    r0: float
    r1: float
    kind: str = "smooth"


@dataclass(frozen=True)
class ExponentialFalloff:
    """s0 * exp(-r / scale)."""

    s0: float
    scale: float
    kind: str = "exponential"


@dataclass(frozen=True)
class ProductFalloff:
    """The product of its factors (Eq. 1 x Eq. 2 is the paper's example)."""

    factors: tuple[Falloff, ...]
    kind: str = "product"


Falloff = (
    ConstantFalloff | InversePowerFalloff | SmoothFalloff | ExponentialFalloff | ProductFalloff
)


# ---------------------------------------------------------------- field primitives (§3.3)
@dataclass(frozen=True)
class Primitive:
    """A vector-field primitive instance: orientation(kind, params) x strength x falloff(r),
    evaluated in its local frame; `transform` maps local to world. `domain` names the regions
    whose strands feel it (all regions when the user gave none: listed explicitly).

    Kinds and their `params` (local frame; segments lie on the local z axis, centred):
    - uniform:          direction (Vec3, unit)           r = |p| (distance to the local origin)
    - point_charge:     -                                 r = |p|; points away for strength > 0
    - line_charge:      length                            r = distance to the segment
    - ellipsoid_charge: a, b, c (dimensionless)           r from Eq. (3)
    - linear_current:   length, twist (rad)               r = distance to the segment
    - arc_current:      radius, sweep (rad), twist (rad)  arc in the local xy plane from +x
    - comb:             length                            r = distance to the segment; along +z
    - wave:             width_x, width_y, period (rad), phase (rad); a pyramid with its apex at
                        the scalp centroid and its axis along the transform's local +z
    """

    name: str
    kind: str
    strength: float
    falloff: Falloff
    transform: Mat4
    domain: tuple[str, ...]
    params: tuple[tuple[str, Any], ...]  # sorted (name, value) pairs; values float or Vec3

    def param(self, name: str) -> Any:
        for key, value in self.params:
            if key == name:
                return value
        raise KeyError(name)


# ---------------------------------------------------------------- tracing (§3.2), pliability (§3.4)
@dataclass(frozen=True)
class FixedStep:
    size: float
    kind: str = "fixed"


@dataclass(frozen=True)
class AdaptiveStep:
    """Curvature-adaptive: the step shrinks so the direction turns at most `tolerance`
    radians per step, between `min_size` and `max_size`."""

    tolerance: float
    min_size: float
    max_size: float
    kind: str = "adaptive"


Step = FixedStep | AdaptiveStep


@dataclass(frozen=True)
class StraightSweep:
    """The default original sweep: a straight line along the root's surface normal."""

    kind: str = "straight"


@dataclass(frozen=True)
class CurveSweep:
    """Original sweeps imported from a strand file (cyHair .hair, USC .data, TressFX .tfx) or
    from the curves of a glTF (LINES), USD (BasisCurves) or OBJ (`l` records) file."""

    path: str  # absolute
    format: str  # "cyhair" | "usc" | "tfx" | "gltf" | "usd" | "obj"
    scale: float  # metres per file unit
    flip: tuple[str, ...]  # axes to negate, from "x", "y", "z"
    transform: Mat4
    match: str  # "nearest" | "index"
    kind: str = "curves"


Sweep = StraightSweep | CurveSweep


@dataclass(frozen=True)
class Collision:
    enabled: bool = True
    resolution: int = 256  # depth map cells along the polar angle; twice that in azimuth
    margin: float = 0.0005  # metres a pushed-out vertex stays above the surface


# ---------------------------------------------------------------- curliness (§4)
OFFSET_PARAMS = ("A", "B", "C", "D", "alpha", "beta", "gamma", "t0", "R", "P0", "phi0", "bias")


@dataclass(frozen=True)
class Wave:
    """Eq. (4), (5): Wave(t) = Mag(t) sin(2 pi (R t + P0) t + phi0) + bias,
    Mag(t) = A + B t exp(-alpha t) + C (1 - exp(-beta t)) + D exp(gamma (t - t0)).
    SI: A B C D bias t0 in m; alpha beta gamma P0 in 1/m; R in 1/m^2; phi0 in rad."""

    A: float = 0.0
    B: float = 0.0
    C: float = 0.0
    D: float = 0.0
    alpha: float = 0.0
    beta: float = 0.0
    gamma: float = 0.0
    t0: float = 0.0
    R: float = 0.0
    P0: float = 0.0
    phi0: float = 0.0
    bias: float = 0.0


@dataclass(frozen=True)
class Variation:
    """At one noise scale, one offset parameter: `axis` "x" or "y", `param` one of
    OFFSET_PARAMS; the parameter gains mean + std * noise, noise a smooth Perlin field of
    unit spread over this scale's polar grid."""

    axis: str
    param: str
    mean: float
    std: float


@dataclass(frozen=True)
class NoiseScale:
    """One scale of the multi-scale grid over the scalp (§4.3), in polar coordinates of the
    flattened scalp map: `rings` cells along the polar angle, `sectors` around the top."""

    rings: int
    sectors: int
    variations: tuple[Variation, ...]


@dataclass(frozen=True)
class Curl:
    """The offset function (§4.1) for x and y, and its random variation (§4.3)."""

    x: Wave
    y: Wave
    noise: tuple[NoiseScale, ...]
    preset: str  # "none" | "uniplanar" | "helix" | "dished" | "custom" (for display only)


NO_CURL = Curl(x=Wave(), y=Wave(), noise=(), preset="none")


@dataclass(frozen=True)
class Cluster:
    """§4.4: in each cell of the polar grid (rings x sectors), the other strands' vertices move
    towards the representative's: by `amount` metres ("distance") or by the fraction `amount`
    of the gap ("fraction"); with `grow`, the pull rises linearly from 0 at the root to full at
    the tip. amount == 0 disables clustering."""

    mode: str
    amount: float
    rings: int
    sectors: int
    grow: bool


NO_CLUSTER = Cluster(mode="fraction", amount=0.0, rings=1, sectors=1, grow=False)


# ---------------------------------------------------------------- rendering (§5)
@dataclass(frozen=True)
class Camera:
    eye: Vec3
    target: Vec3
    up: Vec3
    fov: float  # vertical field of view, radians
    preset: str  # "front" | "back" | "left" | "right" | "three_quarter" | "custom"


@dataclass(frozen=True)
class Light:
    """A directional light; `direction` points from the scene towards the light."""

    direction: Vec3
    colour: Colour
    intensity: float


@dataclass(frozen=True)
class Render:
    width: int
    height: int
    supersample: int
    camera: Camera
    lights: tuple[Light, ...]
    ambient: float
    background: Colour
    transparent: bool
    hair_colour: Colour
    hair_colour_variation: float  # per-strand relative jitter of the colour, 0..1
    root_width: float  # metres
    tip_width: float  # metres
    specular: float
    shininess: float
    head_colour: Colour
    scalp_colour: Colour  # the skin under the scalp regions, darkened by the roots' hair
    shadows: bool
    shadow_resolution: int


# ---------------------------------------------------------------- the style
@dataclass(frozen=True)
class Style:
    name: str
    source: str  # the path of the script (as given) or "stdlib:NAME"
    seed: int
    hairs: int
    head: Head
    regions: tuple[Region, ...]
    length: LengthModel
    step: Step
    max_steps: int  # per strand; a budget checked before tracing
    primitives: tuple[Primitive, ...]
    pliability: float
    sweep: Sweep
    collision: Collision
    curl: Curl
    cluster: Cluster
    render: Render
    # "euler" (the paper's steps) or "midpoint" (second order: tight curls keep their radius,
    # at two field evaluations a step)
    integrator: str = "euler"
    version: int = IR_VERSION


# ---------------------------------------------------------------- canonical JSON
def _canon(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: _canon(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return out
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return _Float(value)
    if isinstance(value, (tuple, list)):
        return [_canon(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _canon(v) for k, v in value.items()}
    raise TypeError(f"not an IR value: {value!r}")


class _Float(float):
    """A float that prints with 12 significant digits (stable across platforms)."""


def format_float(x: float) -> str:
    if math.isnan(x) or math.isinf(x):
        raise ValueError("the IR never holds NaN or infinity")
    if x == 0.0:
        return "0.0"
    text = f"{x:.12g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        if "." not in mantissa:
            mantissa += ".0"
        return f"{mantissa}e{int(exponent)}"
    if "." not in text:
        text += ".0"
    return text


def _dump(value: Any, indent: int, level: int) -> str:
    pad = " " * (indent * (level + 1))
    end = " " * (indent * level)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [
            f"{pad}{json.dumps(k)}: {_dump(value[k], indent, level + 1)}" for k in sorted(value)
        ]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, list):
        if not value:
            return "[]"
        if all(isinstance(v, (_Float, int)) and not isinstance(v, bool) for v in value):
            return "[" + ", ".join(_dump(v, indent, level + 1) for v in value) + "]"
        items = [pad + _dump(v, indent, level + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    if isinstance(value, _Float):
        return format_float(value)
    return json.dumps(value)


def to_json(node: Any) -> str:
    """The canonical JSON text of an IR node (sorted keys, 2-space indent, 12-digit floats)."""
    return _dump(_canon(node), 2, 0) + "\n"
