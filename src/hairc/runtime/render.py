"""§5 rendering: hair as one-pixel lines in a supersampled image, filtered down.

The paper renders every strand segment as a one-pixel-wide line in a super-resolution image
and filters it down "regarding the diameter of the strands"; each strand is shaded with
Kajiya-Kay [10] and self-shadowed with a shadow buffer [12], or better, with deep shadows [14].
This module does exactly that, on whole arrays with numba kernels:

1. widths and colours (from `ir.Render` when the strands carry none); the strands in the
   Morton order of their roots, so neighbouring strands share caches;
2. the head mesh z-buffered in the supersampled image (perspective-correct);
3. every vertex projected; a segment is dropped when it is off the picture or hidden behind
   the head in every 8 x 8 tile it touches (exact, conservative culling), else it gets a
   front-to-back depth bucket;
4. per light, a deep opacity map (the hair's coverage accumulated in depth layers that start
   at the first hair seen from the light: Yuksel & Keyser's deep opacity maps, a cheap form of
   the deep shadow maps of [14]) and a depth map of the head, read at every drawn segment;
5. Kajiya-Kay shading per segment and light, times its shadow;
6. segments binned to horizontal bands of the image (sorted front to back in each band, so
   bands rasterise in parallel without write races) and drawn with a DDA; each covered pixel
   gains the opacity w / pixel_size of the hair there, composited front to back;
7. the head (Lambert + ambient, shadowed by hair and head) or the background under the hair;
8. a box (or tent) filter down to the output size.

The result is linear RGBA float32 with premultiplied (associated) alpha. Every parallel loop
writes disjoint memory or reduces over a fixed number of chunks, so the same input gives the
same bytes whatever the number of threads.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numba import njit, prange

from hairc import ir
from hairc.errors import BudgetError
from hairc.runtime.camera import NEAR, camera_basis, focal_pixels
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.strands import Strands

BAND_ROWS = 32  # rows of the supersampled image per raster band
DEPTH_BUCKETS = 2048  # front-to-back ordering resolution within a band
OPACITY_LAYERS = 16  # deep opacity map layers per texel
BIN_CHUNKS = 4
SHADOW_CHUNKS = 2  # strand chunks splatting the deep opacity maps in parallel (fixed: determinism)
SHADOW_DENSITY = 1.0  # transmittance = exp(-density * accumulated coverage) (Beer-Lambert)
OPAQUE = 0.9995  # a pixel this opaque takes no more hair
HAIR_DEPTH_BIAS = 0.001  # metres: hair this close behind the head surface still shows
_TILE = 8  # supersampled pixels per side of the head-occlusion tiles
MAX_SUPERSAMPLED_PIXELS = 8192 * 8192
MEMORY_BUDGET = 12 * 1024**3  # bytes the renderer's buffers may take
MAX_SHADOW_RESOLUTION = 4096
MIN_SHADOW_RESOLUTION = 8
FILTERS = ("box", "tent")


# ---------------------------------------------------------------- colour
def srgb_to_linear(c: Any) -> np.ndarray:
    """The sRGB transfer function inverted (IEC 61966-2-1): encoded 0..1 -> linear."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: Any) -> np.ndarray:
    """Linear 0..1 -> sRGB-encoded 0..1 (values are clipped to 0..1 first)."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055)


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


# ---------------------------------------------------------------- widths and colours
@njit(parallel=True, cache=True)
def _taper_widths(points, offsets, root_width, tip_width, out):
    n = offsets.shape[0] - 1
    for s in prange(n):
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
        _taper_widths(
            np.ascontiguousarray(strands.points, dtype=np.float32),
            np.ascontiguousarray(strands.offsets, dtype=np.int64),
            float(settings.root_width),
            float(settings.tip_width),
            out,
        )
    return out


def strand_colours(strands: Strands, settings: ir.Render, rng: np.random.Generator) -> np.ndarray:
    """float32 (N, 3) linear colour per strand: hair_colour (sRGB in the IR) with a seeded
    per-strand relative brightness jitter of +-hair_colour_variation."""
    base = srgb_to_linear(settings.hair_colour)
    jitter = rng.uniform(-1.0, 1.0, size=strands.count) * settings.hair_colour_variation
    return np.clip(base[None, :] * (1.0 + jitter[:, None]), 0.0, 1.0).astype(np.float32)


# ---------------------------------------------------------------- deep opacity maps
# Each light's map is one float32 array (R, R, K + 3) per texel: [0] the depth of the first
# hair seen from the light (inf: none), [1] the head's depth (inf: none), [2 + k] the light
# left at the start of layer k (k = 0..K): exp(-density x the hair coverage in front of it)
# (Beer-Lambert, computed once per texel rather than per lookup). Layer k starts
# delta * k^2 behind the first hair: thin layers where shadows change fastest, at the lit
# surface of the hair.
_FIRST = 0
_HEAD = 1
_LAYERS = 2


@njit(cache=True)
def _bounds(points):
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(points.shape[0]):
        for k in range(3):
            v = points[i, k]
            if v < lo[k]:
                lo[k] = v
            if v > hi[k]:
                hi[k] = v
    return lo, hi


def bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float64 (3,) (lo, hi): the bounding box of (N, 3) points (N > 0)."""
    return _bounds(np.ascontiguousarray(points))


def spatial_order(points: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """int64 (N,): the strands sorted by the Morton code of their roots, so that kernels
    walking strands in this order touch neighbouring texels and pixels (cache locality)."""
    n = offsets.shape[0] - 1
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    roots = np.asarray(points[offsets[:-1]], dtype=np.float64)
    lo = roots.min(axis=0)
    span = np.maximum(roots.max(axis=0) - lo, 1e-12)
    cells = ((roots - lo) / span * 1023.0).astype(np.uint64)
    code = np.zeros(n, dtype=np.uint64)
    for bit in range(10):
        for axis in range(3):
            code |= ((cells[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
    return np.argsort(code, kind="stable").astype(np.int64)


@njit(cache=True)
def _light_coords(x, y, z, basis):
    u = x * basis[0, 0] + y * basis[0, 1] + z * basis[0, 2]
    v = x * basis[1, 0] + y * basis[1, 1] + z * basis[1, 2]
    d = x * basis[2, 0] + y * basis[2, 1] + z * basis[2, 2]
    return u, v, d


@njit(parallel=True, cache=True)
def _shadow_first_depth(points, offsets, order, basis, frame, out):
    """out[c]: the nearest hair depth per texel over chunk c of the strands (in `order`),
    sampled at most a texel apart along every segment; the chunks run in parallel."""
    nch = out.shape[0]
    res = out.shape[1]
    n = order.shape[0]
    u0 = frame[0]
    v0 = frame[1]
    inv_texel = frame[4]
    for c in prange(nch):
        for k in range(c * n // nch, (c + 1) * n // nch):
            s = order[k]
            i0 = offsets[s]
            ua, va, da = _light_coords(points[i0, 0], points[i0, 1], points[i0, 2], basis)
            for i in range(i0 + 1, offsets[s + 1]):
                ub, vb, db = _light_coords(points[i, 0], points[i, 1], points[i, 2], basis)
                xa = (ua - u0) * inv_texel
                ya = (va - v0) * inv_texel
                xb = (ub - u0) * inv_texel
                yb = (vb - v0) * inv_texel
                pieces = int(math.sqrt((xb - xa) ** 2 + (yb - ya) ** 2)) + 1
                for p in range(pieces):
                    t = (p + 0.5) / pieces
                    tx = int(xa + t * (xb - xa))
                    ty = int(ya + t * (yb - ya))
                    if 0 <= tx < res and 0 <= ty < res:
                        d = da + t * (db - da)
                        if d < out[c, ty, tx]:
                            out[c, ty, tx] = d
                ua, va, da = ub, vb, db


@njit(parallel=True, cache=True)
def _shadow_dilate_first(src, out):
    """out[..., _FIRST] = the 3x3 minimum of src: the layers of a texel next to hair start
    at that hair, so the blurred coverage (`_shadow_blur`) lands in a layer that exists."""
    res = src.shape[0]
    for y in prange(res):
        for x in range(res):
            m = np.inf
            for j in range(max(0, y - 1), min(res, y + 2)):
                for i in range(max(0, x - 1), min(res, x + 2)):
                    m = min(m, src[j, i])
            out[y, x, _FIRST] = m


@njit(parallel=True, cache=True)
def _shadow_deposit(points, offsets, order, widths, basis, frame, first, out):
    """out[c, ..., k]: the coverage (width x length across the light / texel area) of the
    segments of chunk c of the strands in layer k of each texel (layer k starts
    delta * k^2 behind `first`), in pieces at most a texel long; chunks run in parallel and
    each texel sums its chunk in strand order (deterministic: the chunks are fixed)."""
    nch = out.shape[0]
    res = out.shape[1]
    layers = out.shape[3]
    n = order.shape[0]
    u0 = frame[0]
    v0 = frame[1]
    inv_texel = frame[4]
    inv_delta = frame[5]
    for c in prange(nch):
        for k in range(c * n // nch, (c + 1) * n // nch):
            s = order[k]
            i0 = offsets[s]
            ua, va, da = _light_coords(points[i0, 0], points[i0, 1], points[i0, 2], basis)
            for i in range(i0 + 1, offsets[s + 1]):
                ub, vb, db = _light_coords(points[i, 0], points[i, 1], points[i, 2], basis)
                xa = (ua - u0) * inv_texel
                ya = (va - v0) * inv_texel
                xb = (ub - u0) * inv_texel
                yb = (vb - v0) * inv_texel
                length = math.sqrt((xb - xa) ** 2 + (yb - ya) ** 2)  # in texels
                pieces = int(length) + 1
                # a texel's coverage: width x length / texel^2, split over the pieces
                cover = 0.5 * (widths[i - 1] + widths[i]) * inv_texel * length / pieces
                for p in range(pieces):
                    t = (p + 0.5) / pieces
                    tx = int(xa + t * (xb - xa))
                    ty = int(ya + t * (yb - ya))
                    if 0 <= tx < res and 0 <= ty < res:
                        rel = da + t * (db - da) - first[ty, tx]
                        layer = min(int(math.sqrt(max(rel, 0.0) * inv_delta)), layers - 1)
                        out[c, ty, tx, layer] += cover
                ua, va, da = ub, vb, db


@njit(parallel=True, cache=True)
def _segment_shadows(points, offsets, order, drawn, light, sh_basis, sh_frame, sh_maps, out):
    """out[i, light]: the transmittance at the midpoint of segment i where drawn[i] >= 0 (one
    light per call, the strands in spatial order, so neighbouring lookups share the cache)."""
    for k in prange(order.shape[0]):
        s = order[k]
        for i in range(offsets[s], offsets[s + 1] - 1):
            if drawn[i] < 0:
                continue
            out[i, light] = _transmittance(
                0.5 * (points[i, 0] + points[i + 1, 0]),
                0.5 * (points[i, 1] + points[i + 1, 1]),
                0.5 * (points[i, 2] + points[i + 1, 2]),
                light,
                sh_basis,
                sh_frame,
                sh_maps,
            )


@njit(parallel=True, cache=True)
def _shadow_blur_rows(chunks, out):
    """The chunks summed (in order) and filtered by a [1 2 1] / 4 tent along x per layer."""
    nch = chunks.shape[0]
    res = chunks.shape[1]
    layers = chunks.shape[3]
    for y in prange(res):
        for x in range(res):
            xl = max(x - 1, 0)
            xr = min(x + 1, res - 1)
            for k in range(layers):
                v = 0.0
                for c in range(nch):
                    v += 0.25 * chunks[c, y, xl, k] + 0.5 * chunks[c, y, x, k]
                    v += 0.25 * chunks[c, y, xr, k]
                out[y, x, _LAYERS + 1 + k] = v


@njit(parallel=True, cache=True)
def _shadow_blur_cols_accumulate(maps):
    """In place: the tent along y, then prefix sums over the layers (the coverage in front
    of each layer) turned into the light left there; parallel over columns, each walking
    down its rows with the previous row's original values carried."""
    res = maps.shape[0]
    n = maps.shape[2]
    for x in prange(res):
        prev = np.empty(n)
        for k in range(n):
            prev[k] = maps[0, x, k]
        for y in range(res):
            below = min(y + 1, res - 1)
            run = 0.0
            maps[y, x, _LAYERS] = 1.0
            for k in range(_LAYERS + 1, n):
                cur = maps[y, x, k]
                run += 0.25 * prev[k] + 0.5 * cur + 0.25 * maps[below, x, k]
                prev[k] = cur
                maps[y, x, k] = math.exp(-SHADOW_DENSITY * run)


@njit(parallel=True, cache=True)
def _fill_slot(maps, slot, value):
    """maps[..., slot] = value for (L, R, R, C) maps, parallel over rows."""
    for y in prange(maps.shape[1]):
        for light in range(maps.shape[0]):
            for x in range(maps.shape[2]):
                maps[light, y, x, slot] = value


@njit(parallel=True, cache=True)
def _zero(chunks):
    for y in prange(chunks.shape[1]):
        chunks[:, y] = 0.0


@njit(cache=True)
def _edge(ax, ay, bx, by, px, py):
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@njit(cache=True)
def _head_shadow_depth(verts, faces, basis, u0, v0, texel, out):
    """The head's nearest depth from the light per texel (orthographic z-buffer)."""
    res = out.shape[0]
    nv = verts.shape[0]
    tu = np.empty(nv)
    tv = np.empty(nv)
    td = np.empty(nv)
    for i in range(nv):
        u, v, d = _light_coords(verts[i, 0], verts[i, 1], verts[i, 2], basis)
        tu[i] = (u - u0) / texel
        tv[i] = (v - v0) / texel
        td[i] = d
    for f in range(faces.shape[0]):
        a = faces[f, 0]
        b = faces[f, 1]
        c = faces[f, 2]
        area = _edge(tu[a], tv[a], tu[b], tv[b], tu[c], tv[c])
        if abs(area) < 1e-12:
            continue
        x_lo = max(0, int(math.ceil(min(tu[a], tu[b], tu[c]) - 0.5)))
        x_hi = min(res - 1, int(math.floor(max(tu[a], tu[b], tu[c]) - 0.5)))
        y_lo = max(0, int(math.ceil(min(tv[a], tv[b], tv[c]) - 0.5)))
        y_hi = min(res - 1, int(math.floor(max(tv[a], tv[b], tv[c]) - 0.5)))
        for y in range(y_lo, y_hi + 1):
            py = y + 0.5
            for x in range(x_lo, x_hi + 1):
                px = x + 0.5
                w0 = _edge(tu[b], tv[b], tu[c], tv[c], px, py) / area
                w1 = _edge(tu[c], tv[c], tu[a], tv[a], px, py) / area
                w2 = 1.0 - w0 - w1
                if w0 < 0.0 or w1 < 0.0 or w2 < 0.0:
                    continue
                d = w0 * td[a] + w1 * td[b] + w2 * td[c]
                if d < out[y, x, _HEAD]:
                    out[y, x, _HEAD] = d


@njit(cache=True)
def _transmittance(x, y, z, light, sh_basis, sh_frame, sh_maps):
    """The fraction of `light` reaching (x, y, z): the head's shadow times exp(-density x
    the hair coverage in front of the point), read from the (pre-filtered) deep opacity map
    at the point's texel, interpolated linearly inside its layer. The maps keep an empty
    margin, so indices are clamped."""
    basis = sh_basis[light]
    u0 = sh_frame[light, 0]
    v0 = sh_frame[light, 1]
    texel = sh_frame[light, 2]
    inv_texel = sh_frame[light, 4]
    inv_delta = sh_frame[light, 5]
    res = sh_maps.shape[1]
    layers = sh_maps.shape[3] - 3
    u, v, d = _light_coords(x, y, z, basis)
    tx = min(max(int((u - u0) * inv_texel), 0), res - 1)
    ty = min(max(int((v - v0) * inv_texel), 0), res - 1)
    rec = sh_maps[light, ty, tx]
    lit = 1.0 if d <= rec[_HEAD] + texel else 0.0
    # layer k spans [k, k + 1) of sqrt(depth behind the first hair / delta); the last layer
    # takes everything deeper, interpolated linearly to the far side of the scene
    rel = max(d - rec[_FIRST], 0.0)
    kf = math.sqrt(min(rel * inv_delta, float(layers * layers)))
    layer = min(int(kf), layers - 1)
    frac = kf - layer
    if layer == layers - 1:
        start = sh_frame[light, 3] * layer * layer
        frac = min((rel - start) / max(sh_frame[light, 6] - start, 1e-12), 1.0)
    t0 = rec[_LAYERS + layer]
    return lit * (t0 + frac * (rec[_LAYERS + 1 + layer] - t0))


@njit(parallel=True, cache=True)
def _transmittance_many(pts, light, sh_basis, sh_frame, sh_maps):
    out = np.empty(pts.shape[0])
    for i in prange(pts.shape[0]):
        out[i] = _transmittance(pts[i, 0], pts[i, 1], pts[i, 2], light, sh_basis, sh_frame, sh_maps)
    return out


class ShadowMaps:
    """Per light: an orthonormal light frame and a deep opacity + head depth map."""

    def __init__(self, basis: np.ndarray, frame: np.ndarray, maps: np.ndarray):
        self.basis = basis  # float64 (L, 3, 3): rows u, v, w (w: the direction light travels)
        # float64 (L, 7): u0, v0, texel, delta (layer unit), 1/texel, 1/delta, scene depth
        self.frame = frame
        # float32 (L, R, R, K + 3): first hair depth, head depth, light left before each layer
        self.maps = maps

    @staticmethod
    def empty() -> ShadowMaps:
        """Maps that let all light through (no hair, no head)."""
        maps = np.ones((1, 2, 2, OPACITY_LAYERS + 3), dtype=np.float32)
        maps[..., _FIRST] = np.inf
        maps[..., _HEAD] = np.inf
        return ShadowMaps(np.eye(3)[None], np.ones((1, 7)), maps)

    def transmittance(self, points: np.ndarray, light: int = 0) -> np.ndarray:
        """float64 (N,): the fraction of `light` reaching each point."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        return _transmittance_many(pts, light, self.basis, self.frame, self.maps)


def _light_basis(direction: np.ndarray) -> np.ndarray:
    w = -direction / np.linalg.norm(direction)
    helper = np.array([0.0, 1.0, 0.0]) if abs(w[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, w)
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    return np.stack([u, v, w])


def build_shadow_maps(
    points: np.ndarray,
    offsets: np.ndarray,
    widths: np.ndarray,
    head: TriangleMesh | None,
    light_dirs: np.ndarray,
    resolution: int,
    order: np.ndarray | None = None,
    segment_shadows: np.ndarray | None = None,
    segment_drawn: np.ndarray | None = None,
    hair_bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> ShadowMaps:
    """Deep opacity maps of the hair and depth maps of the head, one per light direction
    (unit vectors towards the lights), `resolution` texels square over the scene's extent.

    With `segment_shadows` (float32 (V, >= L)), entry [i, l] receives the transmittance of
    light l at the midpoint of segment i (vertices i, i + 1) wherever `segment_drawn[i]` >= 0
    (None: every segment); other rows are left as they are."""
    res = max(int(resolution), MIN_SHADOW_RESOLUTION)
    corners = []
    if points.shape[0]:
        corners += list(hair_bounds if hair_bounds is not None else bounds(points))
    if head is not None and head.vertices.shape[0]:
        corners += list(bounds(head.vertices))
    if light_dirs.shape[0] == 0 or not corners:
        return ShadowMaps.empty()
    lo = np.min(np.array(corners, dtype=np.float64), axis=0)
    hi = np.max(np.array(corners, dtype=np.float64), axis=0)
    box = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    pts = np.ascontiguousarray(points, dtype=np.float32)
    offs = np.ascontiguousarray(offsets, dtype=np.int64)
    if order is None:
        order = spatial_order(pts, offs)
    n_lights = light_dirs.shape[0]
    basis = np.zeros((n_lights, 3, 3))
    frame = np.zeros((n_lights, 7))
    maps = np.empty((n_lights, res, res, OPACITY_LAYERS + 3), dtype=np.float32)
    _fill_slot(maps, _HEAD, np.inf)  # the kernels below write every other entry
    chunks = np.empty((SHADOW_CHUNKS, res, res, OPACITY_LAYERS), dtype=np.float32)
    for light in range(n_lights):
        b = _light_basis(np.asarray(light_dirs[light], dtype=np.float64))
        proj = box @ b.T
        pmin = proj.min(axis=0)
        pmax = proj.max(axis=0)
        # 2% margin plus two empty texels on every side: lookups clamp to the border.
        extent = max(pmax[0] - pmin[0], pmax[1] - pmin[1], 1e-6) * 1.02 * res / (res - 4)
        texel = extent / res
        u0 = 0.5 * (pmin[0] + pmax[0]) - 0.5 * extent
        v0 = 0.5 * (pmin[1] + pmax[1]) - 0.5 * extent
        delta = max(extent, pmax[2] - pmin[2]) / 2000.0  # 0.25 mm for a head: 64 mm in 16
        basis[light] = b
        depth = pmax[2] - pmin[2]
        frame[light] = (u0, v0, texel, delta, 1.0 / texel, 1.0 / delta, depth)
        if head is not None and head.faces.shape[0]:
            _head_shadow_depth(
                np.ascontiguousarray(head.vertices, dtype=np.float64),
                np.ascontiguousarray(head.faces, dtype=np.int64),
                b,
                u0,
                v0,
                texel,
                maps[light],
            )
        if pts.shape[0]:
            chunk_first = np.full((SHADOW_CHUNKS, res, res), np.inf, dtype=np.float32)
            _shadow_first_depth(pts, offs, order, b, frame[light], chunk_first)
            _shadow_dilate_first(chunk_first.min(axis=0), maps[light])
            _zero(chunks)
            _shadow_deposit(pts, offs, order, widths, b, frame[light], maps[light, ..., _FIRST],
                            chunks)  # fmt: skip
            _shadow_blur_rows(chunks, maps[light])
            _shadow_blur_cols_accumulate(maps[light])
            if segment_shadows is not None:
                drawn = np.zeros(pts.shape[0], np.int32) if segment_drawn is None else segment_drawn
                _segment_shadows(pts, offs, order, drawn, light, basis, frame, maps,
                                 segment_shadows)  # fmt: skip
        else:
            maps[light, ..., _FIRST] = np.inf
            maps[light, ..., _LAYERS:] = 1.0
    return ShadowMaps(basis, frame, maps)


# ---------------------------------------------------------------- per segment shading
@njit(parallel=True, cache=True)
def _project_segments(points, offsets, order, widths, view, image, tiles, proj, seg_key):
    """Project every vertex to (x, y, depth, width in pixels) in the supersampled image and
    give every segment a front-to-back depth bucket, or -1 when it is not drawn: behind the
    eye, off the picture, of zero length, or hidden behind the head in every 8 x 8 tile of
    its bounding box (`tiles` holds the head's farthest depth per tile: exact culling)."""
    ex, ey, ez = view[0, 0], view[0, 1], view[0, 2]
    focal = image[0]
    cx = image[1]
    cy = image[2]
    width = image[3]
    height = image[4]
    zmin = image[5]
    zscale = image[6]
    nbuckets = int(image[7])
    tile_rows = tiles.shape[0]
    tile_cols = tiles.shape[1]
    for k in prange(order.shape[0]):
        s = order[k]
        a = offsets[s]
        b = offsets[s + 1]
        for i in range(a, b):
            dx = points[i, 0] - ex
            dy = points[i, 1] - ey
            dz = points[i, 2] - ez
            z = dx * view[3, 0] + dy * view[3, 1] + dz * view[3, 2]
            if z > NEAR:
                proj[i, 0] = cx + focal * (dx * view[1, 0] + dy * view[1, 1] + dz * view[1, 2]) / z
                proj[i, 1] = cy - focal * (dx * view[2, 0] + dy * view[2, 1] + dz * view[2, 2]) / z
                proj[i, 3] = widths[i] * focal / z
            else:
                proj[i, 0] = 0.0
                proj[i, 1] = 0.0
                proj[i, 3] = 0.0
            proj[i, 2] = z
        seg_key[b - 1] = -1
        for i in range(a, b - 1):
            seg_key[i] = -1
            z0 = proj[i, 2]
            z1 = proj[i + 1, 2]
            if z0 <= NEAR or z1 <= NEAR:
                continue
            x0 = proj[i, 0]
            x1 = proj[i + 1, 0]
            y0 = proj[i, 1]
            y1 = proj[i + 1, 1]
            if max(x0, x1) < 0.0 or min(x0, x1) >= width:
                continue
            if max(y0, y1) < 0.0 or min(y0, y1) >= height:
                continue
            same_x = points[i, 0] == points[i + 1, 0]
            if same_x and points[i, 1] == points[i + 1, 1] and points[i, 2] == points[i + 1, 2]:
                continue  # zero length: no tangent
            near = min(z0, z1) - HAIR_DEPTH_BIAS
            c_lo = max(int(min(x0, x1)) // _TILE, 0)
            c_hi = min(int(max(x0, x1)) // _TILE, tile_cols - 1)
            r_lo = max(int(min(y0, y1)) // _TILE, 0)
            r_hi = min(int(max(y0, y1)) // _TILE, tile_rows - 1)
            hidden = True
            for tr in range(r_lo, r_hi + 1):
                for tc in range(c_lo, c_hi + 1):
                    if tiles[tr, tc] >= near:
                        hidden = False
            if hidden:
                continue
            bucket = int((0.5 * (z0 + z1) - zmin) * zscale)
            seg_key[i] = min(max(bucket, 0), nbuckets - 1)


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


@njit(parallel=True, cache=True)
def _head_tiles(depth, tile, out):
    """out[tr, tc]: the farthest head depth in each tile x tile block (inf where any pixel
    shows no head): hair behind that depth in a whole tile is hidden."""
    height = depth.shape[0]
    width = depth.shape[1]
    for tr in prange(out.shape[0]):
        for tc in range(out.shape[1]):
            m = 0.0
            for y in range(tr * tile, min((tr + 1) * tile, height)):
                for x in range(tc * tile, min((tc + 1) * tile, width)):
                    m = max(m, depth[y, x])
            out[tr, tc] = m


# ---------------------------------------------------------------- binning to bands
@njit(cache=True)
def _band_range(y0, y1, height, band_rows):
    r_lo = int(math.floor(min(y0, y1)))
    r_hi = int(math.floor(max(y0, y1)))
    r_lo = max(r_lo, 0)
    r_hi = min(r_hi, height - 1)
    return r_lo // band_rows, r_hi // band_rows


@njit(parallel=True, cache=True)
def _bin_count(proj, seg_key, height, band_rows, nbuckets, counts):
    nch = counts.shape[0]
    nseg = seg_key.shape[0]
    for c in prange(nch):
        for i in range(c * nseg // nch, (c + 1) * nseg // nch):
            key = seg_key[i]
            if key < 0:
                continue
            b0, b1 = _band_range(proj[i, 1], proj[i + 1, 1], height, band_rows)
            for band in range(b0, b1 + 1):
                counts[c, band * nbuckets + key] += 1


@njit(parallel=True, cache=True)
def _bin_fill(proj, seg_key, height, band_rows, nbuckets, cursor, entries):
    nch = cursor.shape[0]
    nseg = seg_key.shape[0]
    for c in prange(nch):
        for i in range(c * nseg // nch, (c + 1) * nseg // nch):
            key = seg_key[i]
            if key < 0:
                continue
            b0, b1 = _band_range(proj[i, 1], proj[i + 1, 1], height, band_rows)
            for band in range(b0, b1 + 1):
                slot = band * nbuckets + key
                entries[cursor[c, slot]] = i
                cursor[c, slot] += 1


def bin_segments(
    proj: np.ndarray, seg_key: np.ndarray, height: int, band_rows: int
) -> tuple[np.ndarray, np.ndarray]:
    """A stable counting sort of the drawn segments by (band, depth bucket), a segment listed
    in every band its rows touch: (entries int32, band_start int64 (bands + 1,))."""
    nbands = (height + band_rows - 1) // band_rows
    counts = np.zeros((BIN_CHUNKS, nbands * DEPTH_BUCKETS), dtype=np.int64)
    _bin_count(proj, seg_key, height, band_rows, DEPTH_BUCKETS, counts)
    per_slot = counts.sum(axis=0)
    start = np.zeros(per_slot.shape[0] + 1, dtype=np.int64)
    np.cumsum(per_slot, out=start[1:])
    cursor = start[None, :-1] + np.cumsum(counts, axis=0) - counts  # chunks in order
    entries = np.empty(int(start[-1]), dtype=np.int32)
    _bin_fill(
        proj, seg_key, height, band_rows, DEPTH_BUCKETS, np.ascontiguousarray(cursor), entries
    )
    band_start = start[::DEPTH_BUCKETS].copy()
    return entries, band_start


def _band_order(nbands: int) -> np.ndarray:
    """Even bands then odd ones: prange's contiguous split gives each thread every other band,
    which balances hair that crowds the middle of the picture."""
    return np.concatenate([np.arange(0, nbands, 2), np.arange(1, nbands, 2)]).astype(np.int64)


# ---------------------------------------------------------------- hair rasteriser
@njit(cache=True)
def _fragment(acc, head_depth, r, c, z, alpha, cr, cg, cb):
    """Front-to-back `under` of one hair fragment: skipped where the head is in front (depth
    test; this rejects the hair behind the head first) or the pixel is already opaque."""
    if z > head_depth[r, c] + HAIR_DEPTH_BIAS:
        return
    a_old = acc[r, c, 3]
    if a_old >= OPAQUE:
        return
    w = (1.0 - a_old) * alpha
    acc[r, c, 0] += w * cr
    acc[r, c, 1] += w * cg
    acc[r, c, 2] += w * cb
    acc[r, c, 3] = a_old + w


@njit(cache=True)
def _draw_segment(acc, head_depth, r0, r1, x0, y0, z0, w0, x1, y1, z1, w1, cr, cg, cb):
    """DDA over the pixel centres the segment crosses along its major axis, half-open
    (t in [0, 1)) so consecutive segments of a strand never cover a pixel twice; only rows
    r0 <= row < r1 (one band) are written."""
    width = acc.shape[1]
    dx = x1 - x0
    dy = y1 - y0
    if abs(dx) >= abs(dy):
        if dx == 0.0:
            return
        step = math.sqrt(1.0 + (dy / dx) * (dy / dx))  # hair length per column
        if dx > 0.0:
            c_lo = int(math.ceil(x0 - 0.5))
            c_hi = int(math.ceil(x1 - 0.5)) - 1
        else:
            c_lo = int(math.floor(x1 - 0.5)) + 1
            c_hi = int(math.floor(x0 - 0.5))
        c_lo = max(c_lo, 0)
        c_hi = min(c_hi, width - 1)
        inv = 1.0 / dx
        for c in range(c_lo, c_hi + 1):
            t = (c + 0.5 - x0) * inv
            r = int(math.floor(y0 + t * dy))
            if r < r0 or r >= r1:
                continue
            alpha = min(1.0, (w0 + t * (w1 - w0)) * step)
            _fragment(acc, head_depth, r, c, z0 + t * (z1 - z0), alpha, cr, cg, cb)
    else:
        step = math.sqrt(1.0 + (dx / dy) * (dx / dy))
        if dy > 0.0:
            r_lo = int(math.ceil(y0 - 0.5))
            r_hi = int(math.ceil(y1 - 0.5)) - 1
        else:
            r_lo = int(math.floor(y1 - 0.5)) + 1
            r_hi = int(math.floor(y0 - 0.5))
        r_lo = max(r_lo, r0)
        r_hi = min(r_hi, r1 - 1)
        inv = 1.0 / dy
        for r in range(r_lo, r_hi + 1):
            t = (r + 0.5 - y0) * inv
            c = int(math.floor(x0 + t * dx))
            if c < 0 or c >= width:
                continue
            alpha = min(1.0, (w0 + t * (w1 - w0)) * step)
            _fragment(acc, head_depth, r, c, z0 + t * (z1 - z0), alpha, cr, cg, cb)


@njit(cache=True)
def _draw_polyline(acc, head_depth, px, width_px, rgb):
    for i in range(px.shape[0] - 1):
        _draw_segment(
            acc,
            head_depth,
            0,
            acc.shape[0],
            px[i, 0],
            px[i, 1],
            1.0,
            width_px,
            px[i + 1, 0],
            px[i + 1, 1],
            1.0,
            width_px,
            rgb[0],
            rgb[1],
            rgb[2],
        )


def line_coverage(
    points_px: np.ndarray, shape: tuple[int, int], width_px: float = 1.0
) -> np.ndarray:
    """float32 (H, W): the opacity the hair rasteriser gives a polyline of pixel coordinates
    (K, 2) (x right, y down) of constant width `width_px` pixels, with no depth test."""
    acc = np.zeros((shape[0], shape[1], 4), dtype=np.float32)
    depth = np.full(shape, np.inf, dtype=np.float32)
    pts = np.ascontiguousarray(points_px, dtype=np.float64).reshape(-1, 2)
    _draw_polyline(acc, depth, pts, float(width_px), np.ones(3))
    return acc[..., 3].copy()


@njit(parallel=True, cache=True)
def _raster_hair(proj, seg_rgb, entries, band_start, order, band_rows, head_depth, acc):
    height = acc.shape[0]
    for k in prange(order.shape[0]):
        band = order[k]
        r0 = band * band_rows
        r1 = min(height, r0 + band_rows)
        for e in range(band_start[band], band_start[band + 1]):
            i = entries[e]
            _draw_segment(
                acc,
                head_depth,
                r0,
                r1,
                proj[i, 0],
                proj[i, 1],
                proj[i, 2],
                proj[i, 3],
                proj[i + 1, 0],
                proj[i + 1, 1],
                proj[i + 1, 2],
                proj[i + 1, 3],
                seg_rgb[i, 0],
                seg_rgb[i, 1],
                seg_rgb[i, 2],
            )


# ---------------------------------------------------------------- head rasteriser
@njit(parallel=True, cache=True)
def _raster_head(sx, sy, sz, faces, order, band_rows, depth, tri, bary):
    """Perspective-correct z-buffered triangles, parallel over bands of rows."""
    height = depth.shape[0]
    width = depth.shape[1]
    for k in prange(order.shape[0]):
        band = order[k]
        r0 = band * band_rows
        r1 = min(height, r0 + band_rows)
        for f in range(faces.shape[0]):
            a = faces[f, 0]
            b = faces[f, 1]
            c = faces[f, 2]
            if sz[a] <= NEAR or sz[b] <= NEAR or sz[c] <= NEAR:
                continue
            y_lo = max(r0, int(math.ceil(min(sy[a], sy[b], sy[c]) - 0.5)))
            y_hi = min(r1 - 1, int(math.floor(max(sy[a], sy[b], sy[c]) - 0.5)))
            if y_lo > y_hi:
                continue
            x_lo = max(0, int(math.ceil(min(sx[a], sx[b], sx[c]) - 0.5)))
            x_hi = min(width - 1, int(math.floor(max(sx[a], sx[b], sx[c]) - 0.5)))
            if x_lo > x_hi:
                continue
            area = _edge(sx[a], sy[a], sx[b], sy[b], sx[c], sy[c])
            if abs(area) < 1e-12:
                continue
            for y in range(y_lo, y_hi + 1):
                py = y + 0.5
                for x in range(x_lo, x_hi + 1):
                    px = x + 0.5
                    l0 = _edge(sx[b], sy[b], sx[c], sy[c], px, py) / area
                    l1 = _edge(sx[c], sy[c], sx[a], sy[a], px, py) / area
                    l2 = 1.0 - l0 - l1
                    if l0 < 0.0 or l1 < 0.0 or l2 < 0.0:
                        continue
                    iz = l0 / sz[a] + l1 / sz[b] + l2 / sz[c]
                    z = 1.0 / iz
                    if z < depth[y, x]:
                        depth[y, x] = z
                        tri[y, x] = f
                        bary[y, x, 0] = l1 / sz[b] * z
                        bary[y, x, 1] = l2 / sz[c] * z


# ---------------------------------------------------------------- head shading + composite
@njit(parallel=True, cache=True)
def _composite(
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
    background,
):
    """Put the head (Lambert + ambient, shadowed by hair and head) or the background under the
    hair (premultiplied `over`)."""
    height = acc.shape[0]
    width = acc.shape[1]
    n_lights = lights.shape[0]
    for y in prange(height):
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
                    off = 1.5 * sh_frame[li, 2]  # normal offset against self-shadow acne
                    t = _transmittance(
                        px + off * nx,
                        py + off * ny,
                        pz + off * nz,
                        li,
                        sh_basis,
                        sh_frame,
                        sh_maps,
                    )
                r += t * ndl * lights[li, 3]
                g += t * ndl * lights[li, 4]
                b += t * ndl * lights[li, 5]
            acc[y, x, 0] += keep * r * face_rgb[f, 0]
            acc[y, x, 1] += keep * g * face_rgb[f, 1]
            acc[y, x, 2] += keep * b * face_rgb[f, 2]
            acc[y, x, 3] += keep


# ---------------------------------------------------------------- filters
@njit(parallel=True, cache=True)
def _downsample_box(src, factor, out):
    h = out.shape[0]
    w = out.shape[1]
    nc = out.shape[2]
    scale = 1.0 / (factor * factor)
    for y in prange(h):
        for x in range(w):
            for ch in range(nc):
                s = 0.0
                for j in range(factor):
                    for i in range(factor):
                        s += src[y * factor + j, x * factor + i, ch]
                out[y, x, ch] = s * scale


@njit(parallel=True, cache=True)
def _tent_rows(src, factor, out):
    """Filter along axis 1: a tent of radius `factor` input pixels about each output centre."""
    h = src.shape[0]
    n_in = src.shape[1]
    n_out = out.shape[1]
    nc = src.shape[2]
    for y in prange(h):
        for x in range(n_out):
            centre = (x + 0.5) * factor
            lo = max(0, int(math.floor(centre - factor)))
            hi = min(n_in - 1, int(math.ceil(centre + factor)))
            for ch in range(nc):
                s = 0.0
                wsum = 0.0
                for i in range(lo, hi + 1):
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
        _downsample_box(src, factor, out)
        return out
    tmp = np.empty((src.shape[0], w, nc), dtype=np.float32)
    _tent_rows(src, factor, tmp)
    tmp_t = np.ascontiguousarray(tmp.transpose(1, 0, 2))
    out_t = np.empty((w, h, nc), dtype=np.float32)
    _tent_rows(tmp_t, factor, out_t)
    return np.ascontiguousarray(out_t.transpose(1, 0, 2))


# ---------------------------------------------------------------- the pipeline
def render_memory(settings: ir.Render, vertices: int) -> int:
    """Bytes the renderer's buffers take for `vertices` hair vertices (an estimate that
    `render` checks against MEMORY_BUDGET before allocating)."""
    ss = int(settings.supersample)
    pixels = int(settings.width) * int(settings.height) * ss * ss
    lights = len(settings.lights)
    res = int(settings.shadow_resolution) if settings.shadows else 0
    shadow = lights * res * res * (OPACITY_LAYERS + 3) * 4 + SHADOW_CHUNKS * res * res * 68
    per_vertex = 4 + 16 + 12 + 4 + 5 + 4 * lights  # width, proj, colour, key, entries, shadow
    return pixels * 32 + shadow + vertices * per_vertex


def check_render_settings(settings: ir.Render) -> tuple[int, int, int]:
    ss = int(settings.supersample)
    w = int(settings.width) * ss
    h = int(settings.height) * ss
    if ss < 1 or settings.width < 1 or settings.height < 1:
        raise BudgetError(
            f"image size {settings.width}x{settings.height} x{ss} is empty",
            hint="width, height and supersample must be at least 1",
        )
    if w * h > MAX_SUPERSAMPLED_PIXELS:
        raise BudgetError(
            f"the supersampled image would have {w}x{h} pixels, over the limit of "
            f"{MAX_SUPERSAMPLED_PIXELS} pixels",
            hint="lower width, height or supersample",
        )
    lo, hi = MIN_SHADOW_RESOLUTION, MAX_SHADOW_RESOLUTION
    if settings.shadows and not lo <= settings.shadow_resolution <= hi:
        raise BudgetError(
            f"shadow_resolution {settings.shadow_resolution} is outside {lo}..{hi}",
            hint=f"use a shadow resolution between {lo} and {hi}",
        )
    return ss, w, h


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


class _Frame:
    """The supersampled frame: camera, head buffers and the hair accumulation buffer."""

    def __init__(self, settings: ir.Render, head: TriangleMesh | None):
        self.ss, self.w, self.h = check_render_settings(settings)
        eye, right, up, forward = camera_basis(settings.camera)
        self.eye = eye
        self.view = np.stack([eye, right, up, forward])
        self.focal = focal_pixels(settings.camera, self.h)
        self.band_rows = BAND_ROWS
        self.order = _band_order((self.h + self.band_rows - 1) // self.band_rows)
        self.head = head
        self.depth = np.full((self.h, self.w), np.inf, dtype=np.float32)
        self.tri = np.full((self.h, self.w), -1, dtype=np.int32)
        self.bary = np.zeros((self.h, self.w, 2), dtype=np.float32)
        self.acc = np.zeros((self.h, self.w, 4), dtype=np.float32)
        if head is not None and head.faces.shape[0]:
            d = np.asarray(head.vertices, dtype=np.float64) - eye
            z = d @ forward
            safe = np.where(z > NEAR, z, 1.0)
            sx = 0.5 * self.w + self.focal * (d @ right) / safe
            sy = 0.5 * self.h - self.focal * (d @ up) / safe
            _raster_head(
                np.ascontiguousarray(sx),
                np.ascontiguousarray(sy),
                np.ascontiguousarray(z),
                np.ascontiguousarray(head.faces, dtype=np.int64),
                self.order,
                self.band_rows,
                self.depth,
                self.tri,
                self.bary,
            )
        self.tiles = np.empty(((self.h + _TILE - 1) // _TILE, (self.w + _TILE - 1) // _TILE),
                              dtype=np.float32)  # fmt: skip
        _head_tiles(self.depth, _TILE, self.tiles)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = np.asarray(points, dtype=np.float64) - self.eye
        z = d @ self.view[3]
        safe = np.where(z > NEAR, z, 1.0)
        sx = 0.5 * self.w + self.focal * (d @ self.view[1]) / safe
        sy = 0.5 * self.h - self.focal * (d @ self.view[2]) / safe
        return sx, sy, z

    def finish(
        self,
        settings: ir.Render,
        lights: np.ndarray,
        shadows: ShadowMaps,
        use_shadows: bool,
        filter_kind: str,
        face_colours: np.ndarray | None = None,
    ) -> np.ndarray:
        head = self.head
        if head is not None and head.faces.shape[0]:
            verts = np.ascontiguousarray(head.vertices, dtype=np.float64)
            faces = np.ascontiguousarray(head.faces, dtype=np.int64)
            normals = np.ascontiguousarray(head.vertex_normals(), dtype=np.float64)
        else:
            verts = np.zeros((1, 3))
            faces = np.zeros((1, 3), dtype=np.int64)
            normals = np.zeros((1, 3))
        if face_colours is None:
            face_rgb = np.tile(srgb_to_linear(settings.head_colour), (faces.shape[0], 1))
        else:
            face_rgb = np.asarray(face_colours, dtype=np.float64).reshape(faces.shape[0], 3)
        if settings.transparent:
            background = np.zeros(4)
        else:
            background = np.concatenate([srgb_to_linear(settings.background), [1.0]])
        _composite(
            self.acc,
            self.tri,
            self.bary,
            verts,
            faces,
            normals,
            self.eye,
            np.ascontiguousarray(face_rgb),
            lights,
            float(settings.ambient),
            use_shadows,
            shadows.basis,
            shadows.frame,
            shadows.maps,
            background,
        )
        return downsample(self.acc, self.ss, filter_kind)


def render(
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render,
    seed: int | np.random.SeedSequence | np.random.Generator = 0,
    *,
    filter: str = "box",
    stats: dict[str, float] | None = None,
    face_colours: np.ndarray | None = None,
) -> np.ndarray:
    """Render the groom and the head (§5): linear RGBA float32 (height, width, 4), alpha
    premultiplied; alpha 0 where nothing is drawn on a transparent background.

    `seed` drives the per-strand colour jitter only. When `stats` is a dict it receives the
    seconds spent in each stage. `face_colours` (F, 3), linear, colours the head per triangle
    (default: settings.head_colour everywhere)."""
    if filter not in FILTERS:
        raise ValueError(f"unknown filter {filter!r}; expected one of {', '.join(FILTERS)}")
    clock = _Clock(stats)
    check_render_settings(settings)
    need = render_memory(settings, 0 if strands is None else int(strands.points.shape[0]))
    if need > MEMORY_BUDGET:
        raise BudgetError(
            f"rendering would take about {need / 1024**3:.1f} GiB, over the memory limit of "
            f"{MEMORY_BUDGET / 1024**3:.0f} GiB",
            hint="use fewer hairs, longer steps, a smaller picture or less supersampling",
        )
    frame = _Frame(settings, head)
    clock.lap("head")
    lights = _light_table(settings)
    use_shadows = bool(settings.shadows) and lights.shape[0] > 0
    shadows = ShadowMaps.empty()
    if strands is not None and strands.count > 0:
        points = np.ascontiguousarray(strands.points, dtype=np.float32)
        offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)
        widths = strand_widths(strands, settings)
        if strands.colour is not None:
            colours = np.ascontiguousarray(strands.colour, dtype=np.float32)
            per_vertex = True
        else:
            colours = strand_colours(strands, settings, np.random.default_rng(seed))
            per_vertex = False
        order = spatial_order(points, offsets)
        box = bounds(points)
        clock.lap("attributes")
        proj, seg_key = _project(frame, points, offsets, order, widths, box)
        clock.lap("projection")
        # per segment: first each light's transmittance, then (in place) the shaded colour
        columns = max(3, lights.shape[0]) if use_shadows else 3
        seg_buf = np.empty((points.shape[0], columns), dtype=np.float32)
        if use_shadows:
            shadows = build_shadow_maps(
                points,
                offsets,
                widths,
                head,
                lights[:, :3],
                settings.shadow_resolution,
                order,
                seg_buf,
                seg_key,
                box,
            )
        clock.lap("shadows")
        shading = np.array([settings.ambient, settings.specular, settings.shininess])
        _shade_segments(points, offsets, order, colours, per_vertex, frame.view, lights,
                        shading, use_shadows, seg_buf, seg_key, seg_buf)  # fmt: skip
        clock.lap("shading")
        entries, band_start = bin_segments(proj, seg_key, frame.h, frame.band_rows)
        clock.lap("binning")
        _raster_hair(proj, seg_buf, entries, band_start, frame.order, frame.band_rows,
                     frame.depth, frame.acc)  # fmt: skip
        clock.lap("raster")
    elif use_shadows and head is not None:
        shadows = build_shadow_maps(
            np.zeros((0, 3), np.float32),
            np.zeros(1, np.int64),
            np.zeros(0, np.float32),
            head,
            lights[:, :3],
            settings.shadow_resolution,
        )
        clock.lap("shadows")
    image = frame.finish(settings, lights, shadows, use_shadows, filter, face_colours)
    clock.lap("composite + filter")
    return image


def _project(
    frame: _Frame,
    points: np.ndarray,
    offsets: np.ndarray,
    order: np.ndarray,
    widths: np.ndarray,
    box: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """(proj float32 (V, 4), seg_key int32 (V,)): see `_project_segments`; `box` is the
    points' bounding box."""
    lo, hi = box
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    depths = (corners - frame.eye) @ frame.view[3]
    zmin = max(float(depths.min()), NEAR)
    zmax = max(float(depths.max()), zmin + 1e-6)
    scale = DEPTH_BUCKETS / (zmax - zmin)
    image = np.array(
        [frame.focal, 0.5 * frame.w, 0.5 * frame.h, frame.w, frame.h, zmin, scale, DEPTH_BUCKETS]
    )
    proj = np.empty((points.shape[0], 4), dtype=np.float32)
    seg_key = np.empty(points.shape[0], dtype=np.int32)
    _project_segments(points, offsets, order, widths, frame.view, image, frame.tiles, proj,
                      seg_key)  # fmt: skip
    return proj, seg_key


def render_points(
    head: TriangleMesh | None,
    points: np.ndarray,
    colours: np.ndarray,
    settings: ir.Render,
    radius: float = 2.0,
    *,
    depth_tolerance: float = 0.004,
) -> np.ndarray:
    """The head (as in `render`, without hair) with opaque dots of `radius` output pixels at
    `points` (N, 3) coloured `colours` (N, 3) linear; a dot hidden by the head more than
    `depth_tolerance` metres is not drawn. Linear premultiplied RGBA float32 (for figures)."""
    frame = _Frame(settings, head)
    lights = _light_table(settings)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0]:
        sx, sy, z = frame.project(pts)
        order = np.argsort(-z, kind="stable")  # far first: nearer dots paint over
        _splat_dots(
            sx[order],
            sy[order],
            z[order],
            np.ascontiguousarray(np.asarray(colours, dtype=np.float64)[order]),
            radius * frame.ss,
            depth_tolerance,
            frame.depth,
            frame.acc,
        )
    return frame.finish(settings, lights, ShadowMaps.empty(), False, "box")


@njit(cache=True)
def _splat_dots(sx, sy, z, colours, radius, tolerance, depth, acc):
    height = acc.shape[0]
    width = acc.shape[1]
    for i in range(sx.shape[0]):
        if z[i] <= NEAR:
            continue
        y_lo = max(0, int(math.floor(sy[i] - radius)))
        y_hi = min(height - 1, int(math.ceil(sy[i] + radius)))
        x_lo = max(0, int(math.floor(sx[i] - radius)))
        x_hi = min(width - 1, int(math.ceil(sx[i] + radius)))
        for y in range(y_lo, y_hi + 1):
            for x in range(x_lo, x_hi + 1):
                dx = x + 0.5 - sx[i]
                dy = y + 0.5 - sy[i]
                if dx * dx + dy * dy > radius * radius:
                    continue
                if z[i] > depth[y, x] + tolerance:
                    continue
                acc[y, x, 0] = colours[i, 0]
                acc[y, x, 1] = colours[i, 1]
                acc[y, x, 2] = colours[i, 2]
                acc[y, x, 3] = 1.0


class _Clock:
    def __init__(self, stats: dict[str, float] | None):
        self.stats = stats
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        if self.stats is not None:
            self.stats[name] = self.stats.get(name, 0.0) + now - self.t
        self.t = now


__all__ = [
    "BAND_ROWS",
    "ShadowMaps",
    "bin_segments",
    "bounds",
    "build_shadow_maps",
    "downsample",
    "kajiya_kay",
    "line_coverage",
    "linear_to_srgb",
    "render",
    "render_memory",
    "render_points",
    "check_render_settings",
    "spatial_order",
    "srgb_to_linear",
    "strand_colours",
    "strand_widths",
]
