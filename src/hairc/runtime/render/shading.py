"""§5 shading: Kajiya-Kay [10] per strand segment and light, times the segment's shadow.

`kajiya_kay` is the model on arrays (the reference the tests hold the renderer to);
`_shade_segments` is the kernel the pipeline runs on every drawn segment; `_light_table`
turns the settings' lights into unit directions and linear radiances.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from hairc import ir
from hairc.runtime.colour import srgb_to_linear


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


# ---------------------------------------------------------------- per segment shading
@njit(parallel=True, cache=True)
def _shade_segments(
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
):
    """Kajiya-Kay [10] per drawn segment and light: base x (ambient + sum of sin(T, L) x
    light x shadow) + specular x (sin(T, L) sin(T, V) - T.L T.V)^shininess x light x shadow,
    T the segment's tangent, V towards the eye from its midpoint; shadow[i, light] with
    shadows (it may be seg_rgb itself: row i is read before it is written)."""
    ex, ey, ez = view[0, 0], view[0, 1], view[0, 2]
    ambient = shading[0]
    specular = shading[1]
    shininess = shading[2]
    n_lights = lights.shape[0]
    # below this the highlight is under 1e-5 of its peak: skip the pow
    spec_cutoff = math.exp(math.log(1e-5) / shininess) if shininess > 0.0 else -1.0
    for k in prange(order.shape[0]):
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
            sv = math.sqrt(max(0.0, 1.0 - tv * tv))
            if colour_per_vertex:
                br = 0.5 * (colours[i, 0] + colours[i + 1, 0])
                bg = 0.5 * (colours[i, 1] + colours[i + 1, 1])
                bb = 0.5 * (colours[i, 2] + colours[i + 1, 2])
            else:
                br = colours[s, 0]
                bg = colours[s, 1]
                bb = colours[s, 2]
            r = br * ambient
            g = bg * ambient
            bl = bb * ambient
            for li in range(n_lights):
                tl = tx * lights[li, 0] + ty * lights[li, 1] + tz * lights[li, 2]
                sl = math.sqrt(max(0.0, 1.0 - tl * tl))
                cone = sl * sv - tl * tv  # cos of the angle to the cone of mirror directions
                spec = cone**shininess if cone > spec_cutoff else 0.0
                t = shadow[i, li] if use_shadows else 1.0
                r += t * lights[li, 3] * (br * sl + specular * spec)
                g += t * lights[li, 4] * (bg * sl + specular * spec)
                bl += t * lights[li, 5] * (bb * sl + specular * spec)
            seg_rgb[i, 0] = r
            seg_rgb[i, 1] = g
            seg_rgb[i, 2] = bl
