"""Colour and width of strands, shared by the renderer and the exporters.

sRGB <-> linear (the IR's colours are sRGB-encoded; the renderer and the exporters work in
linear light, image_io.py encodes it again for 8- and 16-bit files), the per-vertex widths
(the strands' own, or the render settings' root-to-tip taper) and the per-strand colours (the
hair colour with a seeded brightness jitter).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from hairc import ir
from hairc.ir.melanin import colour_absorption, colour_exponent, melanin_absorption
from hairc.runtime import parallel
from hairc.runtime.strands import Strands


# ---------------------------------------------------------------- sRGB
def srgb_to_linear(c: Any) -> np.ndarray:
    """The sRGB transfer function inverted (IEC 61966-2-1): encoded 0..1 -> linear."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: Any) -> np.ndarray:
    """Linear 0..1 -> sRGB-encoded 0..1 (values are clipped to 0..1 first)."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055)


# ---------------------------------------------------------------- widths and colours
@njit(**parallel.KERNEL)
def _taper_widths(lo, hi, points, offsets, root_width, tip_width, out):
    for s in range(lo, hi):
        a = offsets[s]
        b = offsets[s + 1]
        total = 0.0
        for i in range(a + 1, b):
            dx = points[i, 0] - points[i - 1, 0]
            dy = points[i, 1] - points[i - 1, 1]
            dz = points[i, 2] - points[i - 1, 2]
            total += math.sqrt(dx * dx + dy * dy + dz * dz)
        run = 0.0
        out[a] = root_width
        for i in range(a + 1, b):
            dx = points[i, 0] - points[i - 1, 0]
            dy = points[i, 1] - points[i - 1, 1]
            dz = points[i, 2] - points[i - 1, 2]
            run += math.sqrt(dx * dx + dy * dy + dz * dz)
            f = run / total if total > 0.0 else 0.0
            out[i] = root_width + (tip_width - root_width) * f


def strand_widths(strands: Strands, settings: ir.Render) -> np.ndarray:
    """float32 (V,): the strands' own widths, or root_width tapering linearly by arc length
    to tip_width."""
    if strands.width is not None:
        return np.ascontiguousarray(strands.width, dtype=np.float32)
    out = np.empty(strands.points.shape[0], dtype=np.float32)
    if out.shape[0]:
        parallel.over(
            strands.count,
            _taper_widths,
            np.ascontiguousarray(strands.points, dtype=np.float32),
            np.ascontiguousarray(strands.offsets, dtype=np.int64),
            float(settings.root_width),
            float(settings.tip_width),
            out,
            grain=64,
        )
    return out


def strand_colours(strands: Strands, settings: ir.Render, rng: np.random.Generator) -> np.ndarray:
    """float32 (N, 3) linear colour per strand: hair_colour (sRGB in the IR) varied per strand
    by a seeded relative brightness jitter of +-hair_colour_variation and a warmth jitter of
    half that (red up and blue down, or the reverse), as neighbouring real hairs differ in
    both lightness and tone."""
    base = srgb_to_linear(settings.hair_colour)
    jitter = rng.uniform(-1.0, 1.0, size=(strands.count, 2)) * settings.hair_colour_variation
    tone = np.array([1.0, 0.0, -1.0])
    factor = (1.0 + jitter[:, :1]) * (1.0 + 0.5 * jitter[:, 1:] * tone[None, :])
    return np.clip(base[None, :] * factor, 0.0, 1.0).astype(np.float32)


# ---------------------------------------------------------------- melanin (Chiang et al. 2016)
def hair_absorption(settings: ir.Render) -> np.ndarray:
    """float64 (3,): the hair's absorption sigma_a per unit fibre radius (`ir.melanin`): its
    melanin's where the style gives one, else the absorption that shows the (linear) hair
    colour, Chiang et al. 2016's Eq. 9; `absorption_colours` inverts it."""
    melanin = settings.hair_melanin
    if melanin is not None:
        return np.array(melanin_absorption(melanin.eumelanin, melanin.pheomelanin))
    return np.array(colour_absorption(tuple(srgb_to_linear(settings.hair_colour))))


def absorption_colours(sigma_a: Any) -> np.ndarray:
    """Linear colours (..., 3) of hair with absorptions sigma_a (..., 3): exp(-D sqrt(sigma_a)),
    `ir.melanin.absorption_colour` on arrays."""
    sigma = np.maximum(np.asarray(sigma_a, dtype=np.float64), 0.0)
    return np.exp(-colour_exponent() * np.sqrt(sigma))


def colour_absorptions(linear: Any) -> np.ndarray:
    """Absorptions (..., 3) that show the linear colours (..., 3): (ln c / D)^2, each channel
    clamped to [1e-6, 1] first; `ir.melanin.colour_absorption` on arrays."""
    c = np.clip(np.asarray(linear, dtype=np.float64), 1e-6, 1.0)
    return (np.log(c) / colour_exponent()) ** 2
