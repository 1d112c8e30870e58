"""§5 the last stages: the head (Lambert + ambient, shadowed by hair and head) or the
background composited under the hair, then the supersampled image filtered down to the
output size ("regarding the diameter of the strands": a box or tent filter).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc.runtime import parallel
from hairc.runtime.kernel_ops import as_int, max2, min2
from hairc.runtime.render.shadows import _hair_transmittance, _head_soft_lit, _light_coords

FILTERS = ("box", "tent")


# ---------------------------------------------------------------- head shading + composite
@njit(**parallel.KERNEL)
def _composite(
    lo,
    hi,
    acc,
    tri,
    bary,
    verts,
    faces,
    normals,
    eye,
    face_rgb,
    lights,
    ambient,
    use_shadows,
    sh_basis,
    sh_frame,
    sh_maps,
    head_frame,
    sh_head,
    head_lit,
    keep_lit,
    background,
    disc,
    softness,
):
    """Put the head (Lambert + ambient, shadowed by hair and head) or the background under
    the hair (premultiplied `over`). The head's own shadow, filtered over `disc` taps
    `softness` metres wide (`_head_soft_lit`), is rounded to float32; with `keep_lit` it is
    head_lit[light, y, x]: a sample's is computed where that is NaN and stored there, so a
    frame given the planes an earlier frame of the same head, camera and lights filled
    computes only the samples that one did not need, and makes the same picture."""
    width = acc.shape[1]
    n_lights = lights.shape[0]
    for y in range(lo, hi):
        for x in range(width):
            keep = 1.0 - acc[y, x, 3]
            if keep <= 0.0:
                continue
            f = tri[y, x]
            if f < 0:
                acc[y, x, 0] += keep * background[0]
                acc[y, x, 1] += keep * background[1]
                acc[y, x, 2] += keep * background[2]
                acc[y, x, 3] += keep * background[3]
                continue
            b1 = bary[y, x, 0]
            b2 = bary[y, x, 1]
            b0 = 1.0 - b1 - b2
            ia = faces[f, 0]
            ib = faces[f, 1]
            ic = faces[f, 2]
            px = b0 * verts[ia, 0] + b1 * verts[ib, 0] + b2 * verts[ic, 0]
            py = b0 * verts[ia, 1] + b1 * verts[ib, 1] + b2 * verts[ic, 1]
            pz = b0 * verts[ia, 2] + b1 * verts[ib, 2] + b2 * verts[ic, 2]
            nx = b0 * normals[ia, 0] + b1 * normals[ib, 0] + b2 * normals[ic, 0]
            ny = b0 * normals[ia, 1] + b1 * normals[ib, 1] + b2 * normals[ic, 1]
            nz = b0 * normals[ia, 2] + b1 * normals[ib, 2] + b2 * normals[ic, 2]
            nn = math.sqrt(nx * nx + ny * ny + nz * nz)
            if nn > 0.0:
                nx /= nn
                ny /= nn
                nz /= nn
            if (eye[0] - px) * nx + (eye[1] - py) * ny + (eye[2] - pz) * nz < 0.0:
                nx = -nx  # an open mesh seen from inside
                ny = -ny
                nz = -nz
            r = ambient
            g = ambient
            b = ambient
            for li in range(n_lights):
                ndl = nx * lights[li, 0] + ny * lights[li, 1] + nz * lights[li, 2]
                if ndl <= 0.0:
                    continue
                t = 1.0
                if use_shadows:
                    off = 1.5 * head_frame[li, 2]  # normal offset against self-shadow acne
                    qx = px + off * nx
                    qy = py + off * ny
                    qz = pz + off * nz
                    t = head_lit[li, y, x] if keep_lit else np.nan
                    if not t >= 0.0:  # NaN: not computed yet
                        t = np.float32(_head_soft_lit(qx, qy, qz, nx, ny, nz, li, sh_basis,
                                                      head_frame, sh_head, disc,
                                                      softness))  # fmt: skip
                        if keep_lit:
                            head_lit[li, y, x] = t
                    if t > 0.0:
                        u, v, d = _light_coords(qx, qy, qz, sh_basis[li])
                        t *= _hair_transmittance(u, v, d, li, sh_frame, sh_maps)
                r += t * ndl * lights[li, 3]
                g += t * ndl * lights[li, 4]
                b += t * ndl * lights[li, 5]
            acc[y, x, 0] += keep * r * face_rgb[f, 0]
            acc[y, x, 1] += keep * g * face_rgb[f, 1]
            acc[y, x, 2] += keep * b * face_rgb[f, 2]
            acc[y, x, 3] += keep


# ---------------------------------------------------------------- filters
@njit(**parallel.KERNEL)
def _downsample_box(lo, hi, src, factor, out):
    w = out.shape[1]
    nc = out.shape[2]
    scale = 1.0 / (factor * factor)
    for y in range(lo, hi):
        for x in range(w):
            for ch in range(nc):
                s = 0.0
                for j in range(factor):
                    for i in range(factor):
                        s += src[y * factor + j, x * factor + i, ch]
                out[y, x, ch] = s * scale


@njit(**parallel.KERNEL)
def _tent_rows(lo, hi, src, factor, out):
    """Filter along axis 1: a tent of radius `factor` input pixels about each output centre."""
    n_in = src.shape[1]
    n_out = out.shape[1]
    nc = src.shape[2]
    for y in range(lo, hi):
        for x in range(n_out):
            centre = (x + 0.5) * factor
            i_lo = max2(0, as_int(math.floor(centre - factor)))
            i_hi = min2(n_in - 1, as_int(math.ceil(centre + factor)))
            for ch in range(nc):
                s = 0.0
                wsum = 0.0
                for i in range(i_lo, i_hi + 1):
                    w = 1.0 - abs(i + 0.5 - centre) / factor
                    if w > 0.0:
                        s += w * src[y, i, ch]
                        wsum += w
                out[y, x, ch] = s / wsum


def downsample(image: np.ndarray, factor: int, kind: str = "box") -> np.ndarray:
    """Filter a supersampled (H*f, W*f, C) image down to (H, W, C) float32.

    "box" averages each f x f block (it preserves the mean exactly); "tent" is a separable
    triangle filter of radius f supersampled pixels (smoother, normalised at the borders)."""
    if kind not in FILTERS:
        raise ValueError(f"unknown filter {kind!r}; expected one of {', '.join(FILTERS)}")
    src = np.ascontiguousarray(image, dtype=np.float32)
    h, w, nc = src.shape[0] // factor, src.shape[1] // factor, src.shape[2]
    if factor == 1:
        return src[:h, :w].copy()
    if kind == "box":
        out = np.empty((h, w, nc), dtype=np.float32)
        parallel.over(h, _downsample_box, src, factor, out, grain=4)
        return out
    tmp = np.empty((src.shape[0], w, nc), dtype=np.float32)
    parallel.over(src.shape[0], _tent_rows, src, factor, tmp, grain=4)
    tmp_t = np.ascontiguousarray(tmp.transpose(1, 0, 2))
    out_t = np.empty((w, h, nc), dtype=np.float32)
    parallel.over(tmp_t.shape[0], _tent_rows, tmp_t, factor, out_t, grain=4)
    return np.ascontiguousarray(out_t.transpose(1, 0, 2))
