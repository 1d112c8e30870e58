"""The figures' colour mappings, all in display (sRGB-encoded) space: a figure decodes them to
linear light once, so the file shows exactly these colours.

- `viridis`: hair length (Fig. 4(b)), shortest dark purple to longest yellow; NO_HAIR_COLOUR
  for roots without hair.
- `palette`: one colour per scalp region (Tableau 10).
- `direction_colour`: the field's orientation (Fig. 4(c)): hue = the in-plane angle of the
  vector, measured counter-clockwise from the panel's right (0 deg red, 60 yellow, 120 green,
  180 cyan, 240 blue, 300 magenta); saturation = the in-plane fraction of its length (a vector
  straight through the plane is grey); value = the brightness of its strength.
"""

from __future__ import annotations

import numpy as np

# matplotlib's viridis at t = 0, 1/4, 1/2, 3/4, 1 (sRGB), linearly interpolated between
_VIRIDIS = np.array(
    [
        (0.267004, 0.004874, 0.329415),
        (0.229739, 0.322361, 0.545706),
        (0.127568, 0.566949, 0.550556),
        (0.369214, 0.788888, 0.382914),
        (0.993248, 0.906157, 0.143936),
    ]
)
# a categorical palette (Tableau 10), sRGB
_PALETTE = np.array(
    [
        (0.122, 0.467, 0.706),
        (1.000, 0.498, 0.055),
        (0.173, 0.627, 0.173),
        (0.839, 0.153, 0.157),
        (0.580, 0.404, 0.741),
        (0.549, 0.337, 0.294),
        (0.890, 0.467, 0.761),
        (0.498, 0.498, 0.498),
        (0.737, 0.741, 0.133),
        (0.090, 0.745, 0.812),
    ]
)
NO_HAIR_COLOUR = (0.35, 0.35, 0.35)  # sRGB: roots whose length is <= 0


def viridis(t: np.ndarray) -> np.ndarray:
    """sRGB (..., 3) of the viridis colormap at t in 0..1 (clipped)."""
    x = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    lo = np.minimum(np.floor(x).astype(np.int64), len(_VIRIDIS) - 2)
    f = (x - lo)[..., None]
    return _VIRIDIS[lo] * (1.0 - f) + _VIRIDIS[lo + 1] * f


def palette(index: np.ndarray) -> np.ndarray:
    """sRGB (..., 3): a distinct colour per category (cycling after 10)."""
    return _PALETTE[np.asarray(index, dtype=np.int64) % len(_PALETTE)]


def hsv_to_rgb(h: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) RGB of hue h (turns, any real: taken mod 1), saturation s and value v in 0..1:
    channel n (R: 5, G: 3, B: 1) is v - v s clip(min(k, 4 - k), 0, 1), k = (n + 6 h) mod 6."""
    h6 = np.mod(np.asarray(h, dtype=np.float64), 1.0) * 6.0
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    v = np.clip(np.asarray(v, dtype=np.float64), 0.0, 1.0)
    h6, s, v = np.broadcast_arrays(h6, s, v)
    out = np.empty(h6.shape + (3,))
    vs = v * s
    for channel, n in enumerate((5.0, 3.0, 1.0)):
        k = np.mod(n + h6, 6.0)
        out[..., channel] = v - vs * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)
    return out


def rgb_hue(rgb: np.ndarray) -> np.ndarray:
    """The HSV hue (turns, 0..1) of display RGB (..., 3): `hsv_to_rgb` inverted (0 where the
    colour is grey)."""
    c = np.asarray(rgb, dtype=np.float64)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    mx = c.max(axis=-1)
    span = mx - c.min(axis=-1)
    safe = np.where(span > 0, span, 1.0)
    h = np.where(mx == r, (g - b) / safe, np.where(mx == g, 2.0 + (b - r) / safe,
                                                   4.0 + (r - g) / safe))  # fmt: skip
    return np.where(span > 0, np.mod(h / 6.0, 1.0), 0.0)


def direction_colour(angle: np.ndarray, in_plane: np.ndarray, brightness: np.ndarray):
    """sRGB (..., 3) of a field vector whose in-plane part points at `angle` (radians,
    counter-clockwise from the panel's right), `in_plane` its in-plane fraction |F_uv| / |F|
    and `brightness` 0..1 (see the module's docstring)."""
    return hsv_to_rgb(np.asarray(angle) / (2.0 * np.pi), in_plane, brightness)
