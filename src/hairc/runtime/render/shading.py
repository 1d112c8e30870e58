"""§5 shading: Kajiya-Kay [10] per strand segment and light, times the segment's shadow, with
a second, hair-coloured highlight shifted towards the tips.

Kajiya-Kay's highlight is cos(theta_i + theta_o)^p (theta the angles of the light and the eye
with the plane normal to the tangent, positive towards the tip): a white highlight on the cone
of mirror directions, theta_h = (theta_i + theta_o) / 2 = 0. Real hair shows two (Marschner et
al. 2003): light reflected at the surface (R), white and shifted towards the root by the tilt
of the cuticle scales, and light that enters, reflects off the back of the fibre and leaves
again (TRT), coloured by the hair and shifted the other way. The paper's Kajiya-Kay lobe
stands for R; the tinted lobe cos(2 theta_h - 2 shift)^(p / 4) stands for TRT: `tinted_shift`
towards the tips, a quarter of the shininess (broader), coloured by the hair colour at full
brightness (the base colour over its largest channel), `tinted_specular` strong.

`kajiya_kay` and `tinted_lobe` are the models on arrays (the references the tests hold the
renderer to); `_shade_segments` is the kernel the pipeline runs on every drawn segment;
`_light_table` turns the settings' lights into unit directions and linear radiances.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc import ir
from hairc.runtime import parallel
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.kernel_ops import ENTRY, NO_NRT, as_int, max2


# ---------------------------------------------------------------- Kajiya-Kay [10]
def kajiya_kay(
    tangent: np.ndarray, light: np.ndarray, view: np.ndarray, shininess: float
) -> tuple[np.ndarray, np.ndarray]:
    """Kajiya-Kay's diffuse and specular terms for unit vectors (..., 3).

    `light` points from the hair towards the light, `view` from the hair towards the eye.
    diffuse = sin(T, L); specular = max(0, sin(T, L) sin(T, V) - (T.L)(T.V))^shininess, i.e.
    Kajiya-Kay's (T.L' T.V + sin sin)^p with L' = -L the direction the light travels: the
    highlight lies on the cone of mirror directions about the tangent."""
    t = np.asarray(tangent, dtype=np.float64)
    tl = np.sum(t * np.asarray(light, dtype=np.float64), axis=-1)
    tv = np.sum(t * np.asarray(view, dtype=np.float64), axis=-1)
    sl = np.sqrt(np.maximum(0.0, 1.0 - tl * tl))
    sv = np.sqrt(np.maximum(0.0, 1.0 - tv * tv))
    spec = np.maximum(0.0, sl * sv - tl * tv) ** shininess
    return sl, spec


def tinted_lobe(
    tangent: np.ndarray, light: np.ndarray, view: np.ndarray, shininess: float, shift: float
) -> np.ndarray:
    """The second highlight's strength for unit vectors (..., 3):
    max(0, cos(theta_i + theta_o - 2 shift))^(shininess / 4), theta = asin(T . direction)."""
    t = np.asarray(tangent, dtype=np.float64)
    tl = np.sum(t * np.asarray(light, dtype=np.float64), axis=-1)
    tv = np.sum(t * np.asarray(view, dtype=np.float64), axis=-1)
    sl = np.sqrt(np.maximum(0.0, 1.0 - tl * tl))
    sv = np.sqrt(np.maximum(0.0, 1.0 - tv * tv))
    cos_sum = sl * sv - tl * tv
    sin_sum = tl * sv + sl * tv
    cone = cos_sum * math.cos(2.0 * shift) + sin_sum * math.sin(2.0 * shift)
    return np.maximum(0.0, cone) ** max(1.0, shininess / 4.0)


def highlight_tint(colour: np.ndarray) -> np.ndarray:
    """The tinted highlight's colour: a linear base colour over its largest channel."""
    c = np.asarray(colour, dtype=np.float64)
    peak = np.max(c, axis=-1, keepdims=True)
    return np.where(peak > 0.0, c / np.maximum(peak, 1e-12), 1.0)


# ---------------------------------------------------------------- lights
def _light_table(settings: ir.Render) -> np.ndarray:
    """float64 (L, 6): unit direction towards the light, linear radiance (colour x intensity)."""
    rows = []
    for light in settings.lights:
        d = np.asarray(light.direction, dtype=np.float64)
        norm = np.linalg.norm(d)
        if norm <= 0.0:
            continue
        rows.append(np.concatenate([d / norm, srgb_to_linear(light.colour) * light.intensity]))
    return np.array(rows, dtype=np.float64).reshape(-1, 6)


# ---------------------------------------------------------------- highlight tables
POWER_TABLE = 2048  # intervals of each highlight's table of cone^p (`power_tables`)


def power_tables(shininess: float) -> tuple[np.ndarray, np.ndarray]:
    """(tables float64 (2, POWER_TABLE + 1), ranges float64 (2, 2)): x^p sampled evenly over
    [cutoff, 1] for the two highlights (p = shininess and max(1, shininess / 4)), cutoff where
    x^p falls under 1e-5 of its peak (below it `_shade_segments` takes 0), and per table its
    (cutoff, intervals / (1 - cutoff)). Two pow calls per segment and light were most of the
    shading's time; read linearly between samples, a table is off x^p by under 4e-6 of the
    peak for every p from 2 up (under a step of a 16-bit picture; tested). A shininess under
    2 (x^p steep at 0) gets range (cutoff, 0): `_power` then calls pow."""
    tables = np.ones((2, POWER_TABLE + 1))
    ranges = np.zeros((2, 2))
    for k, p in enumerate((shininess, max(1.0, shininess / 4.0))):
        cutoff = math.exp(math.log(1e-5) / p) if p > 0.0 else -1.0
        ranges[k, 0] = cutoff
        if p >= 2.0:
            x = cutoff + (1.0 - cutoff) * np.arange(POWER_TABLE + 1) / POWER_TABLE
            tables[k] = x**p
            tables[k, -1] = 1.0
            ranges[k, 1] = POWER_TABLE / (1.0 - cutoff)
    return tables, ranges


@njit(**ENTRY, **NO_NRT, forceinline=True)  # the tests call it too
def _power(x, p, k, tables, ranges):
    """x^p for x over table k's cutoff (linear in its table, or pow where it has none)."""
    if ranges[k, 1] == 0.0:
        return x**p
    f = (x - ranges[k, 0]) * ranges[k, 1]
    i = as_int(f)
    if i >= tables.shape[1] - 1:
        return 1.0
    return tables[k, i] + (f - i) * (tables[k, i + 1] - tables[k, i])


# ---------------------------------------------------------------- per segment shading
@njit(**parallel.KERNEL)
def _shade_segments(
    lo,
    hi,
    points,
    offsets,
    order,
    colours,
    colour_per_vertex,
    view,
    lights,
    shading,
    use_shadows,
    shadow,
    seg_key,
    seg_rgb,
    tables,
    ranges,
):
    """The strands order[lo:hi] (parallel.over): per drawn segment and light: base x (ambient
    + sum of sin(T, L) x light x shadow) + (specular x KK + tinted_specular x tint x TRT) x
    light x shadow, KK = cos(theta_i + theta_o)^shininess (Kajiya-Kay [10]) and TRT =
    cos(theta_i + theta_o - 2 shift)^(shininess / 4), T the segment's tangent (root to tip), V
    towards the eye from its midpoint; shading = (ambient, specular, shininess,
    tinted_specular, tinted_shift); shadow[i, light] with shadows (it may be seg_rgb itself:
    row i is read before it is written); the two powers from `power_tables(shininess)`'s
    `tables` and `ranges`."""
    ex, ey, ez = view[0, 0], view[0, 1], view[0, 2]
    ambient = shading[0]
    specular = shading[1]
    shininess = shading[2]
    tinted = shading[3]
    cos2 = math.cos(2.0 * shading[4])
    sin2 = math.sin(2.0 * shading[4])
    shininess2 = max2(1.0, shininess / 4.0)
    n_lights = lights.shape[0]
    # below these a highlight is under 1e-5 of its peak: 0
    spec_cutoff = ranges[0, 0]
    spec_cutoff2 = ranges[1, 0]
    for k in range(lo, hi):
        s = order[k]
        for i in range(offsets[s], offsets[s + 1] - 1):
            if seg_key[i] < 0:
                continue
            tx = points[i + 1, 0] - points[i, 0]
            ty = points[i + 1, 1] - points[i, 1]
            tz = points[i + 1, 2] - points[i, 2]
            length = math.sqrt(tx * tx + ty * ty + tz * tz)
            tx /= length
            ty /= length
            tz /= length
            vx = ex - 0.5 * (points[i, 0] + points[i + 1, 0])
            vy = ey - 0.5 * (points[i, 1] + points[i + 1, 1])
            vz = ez - 0.5 * (points[i, 2] + points[i + 1, 2])
            vn = math.sqrt(vx * vx + vy * vy + vz * vz)
            tv = (tx * vx + ty * vy + tz * vz) / vn
            sv = math.sqrt(max2(0.0, 1.0 - tv * tv))
            if colour_per_vertex:
                br = 0.5 * (colours[i, 0] + colours[i + 1, 0])
                bg = 0.5 * (colours[i, 1] + colours[i + 1, 1])
                bb = 0.5 * (colours[i, 2] + colours[i + 1, 2])
            else:
                br = colours[s, 0]
                bg = colours[s, 1]
                bb = colours[s, 2]
            peak = max2(max2(br, bg), bb)
            if peak > 0.0:
                hr = tinted * br / peak
                hg = tinted * bg / peak
                hb = tinted * bb / peak
            else:
                hr = tinted
                hg = tinted
                hb = tinted
            r = br * ambient
            g = bg * ambient
            bl = bb * ambient
            for li in range(n_lights):
                tl = tx * lights[li, 0] + ty * lights[li, 1] + tz * lights[li, 2]
                sl = math.sqrt(max2(0.0, 1.0 - tl * tl))
                cone = sl * sv - tl * tv  # cos of the angle to the cone of mirror directions
                spec = 0.0
                if cone > spec_cutoff:
                    spec = _power(cone, shininess, 0, tables, ranges)
                cone2 = cone * cos2 + (tl * sv + sl * tv) * sin2  # the cone turned by 2 shift
                spec2 = 0.0
                if cone2 > spec_cutoff2:
                    spec2 = _power(cone2, shininess2, 1, tables, ranges)
                t = shadow[i, li] if use_shadows else 1.0
                r += t * lights[li, 3] * (br * sl + specular * spec + hr * spec2)
                g += t * lights[li, 4] * (bg * sl + specular * spec + hg * spec2)
                bl += t * lights[li, 5] * (bb * sl + specular * spec + hb * spec2)
            seg_rgb[i, 0] = r
            seg_rgb[i, 1] = g
            seg_rgb[i, 2] = bl
