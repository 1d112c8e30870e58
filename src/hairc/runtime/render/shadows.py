"""§5 self-shadowing: per light, a deep opacity map of the hair and a depth map of the head.

The paper shadows with a shadow buffer [12], or better, with deep shadows [14]; this is
Yuksel & Keyser's deep opacity maps, a cheap form of [14]: the hair's coverage accumulated in
depth layers that start at the first hair seen from the light, blurred, and turned into the
light left before each layer (Beer-Lambert). The head's shadow is a depth map of its own, over
the head alone (`head_shadow_planes`): it depends on the head and the lights, not on the hair,
so a process keeps it between frames. `_transmittance` reads both at a point: at the midpoint
of every drawn hair segment (`_segment_shadows`, before shading); every head pixel reads the
head's map filtered over a disc (`_head_soft_lit`) and the hair's (composite.py). A dense
groom is sampled: every other strand's coverage, every other segment's lookup
(SAMPLED_SHADOW_STRANDS).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc.runtime import memo, parallel
from hairc.runtime.bounds import bounds
from hairc.runtime.kernel_ops import ENTRY, HELPER, NO_NRT, as_int, empty, max2, min2
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.render.raster import _edge, spatial_order

OPACITY_LAYERS = 16  # deep opacity map layers per texel
SHADOW_CHUNKS = 2  # strand chunks splatting the deep opacity maps in parallel (fixed: determinism)
SHADOW_DENSITY = 1.0  # transmittance = exp(-density * accumulated coverage) (Beer-Lambert)
MAX_SHADOW_RESOLUTION = 4096
# The head's shadow on the head is filtered over a disc of HEAD_SHADOW_SOFTNESS metres
# (percentage-closer filtering, 16 taps, each bilinear): a soft edge a few millimetres wide, as
# a key light of some size casts, instead of the mesh's facets stepping along the edge of the
# nose's shadow. Each tap tests the depth of the receiver's tangent plane there, so a slope
# does not shadow itself.
HEAD_SHADOW_SOFTNESS = 0.0015
# a Fibonacci spiral: 16 points spread evenly over the unit disc
_DISC = np.array(
    [
        (math.sqrt((k + 0.5) / 16) * math.cos(k * 2.399963229728653),
         math.sqrt((k + 0.5) / 16) * math.sin(k * 2.399963229728653))
        for k in range(16)
    ]
)  # fmt: skip
MIN_SHADOW_RESOLUTION = 8
# A groom of at least SAMPLED_SHADOW_STRANDS strands is dense enough to be sampled: its deep
# opacity maps' coverage is deposited from every other strand of the spatial order at twice
# the cover (an unbiased estimate: tens of strands cross a texel, and the tent blurs over
# nine), and each strand reads the hair's shadow at every other segment, the ones between
# taking the mean of their neighbours (segments are a few texels long; the shadow changes
# over many). The first depths still come from every strand: a minimum over half of them
# lies deeper, so the layers would start behind the hair's lit surface (1 % darker on
# average in a test's hair volume). That halves two of the three passes over every segment
# per light (deposit, lookups) that bound a 50,000-hair frame; a sparser groom (a preview's
# widened strands, a test's few) keeps every strand and every lookup. docs/PERFORMANCE.md
# compares the pictures.
SAMPLED_SHADOW_STRANDS = 20_000


# ---------------------------------------------------------------- deep opacity maps
# Each light's map is one float32 array (R, R, K + 2) per texel: [0] the depth of the first
# hair seen from the light (inf: none), [1 + k] the light left at the start of layer k
# (k = 0..K): exp(-density x the hair coverage in front of it) (Beer-Lambert, computed once
# per texel rather than per lookup). Layer k starts delta * k^2 behind the first hair: thin
# layers where shadows change fastest, at the lit surface of the hair.
_FIRST = 0
_LAYERS = 1
MAP_CHANNELS = OPACITY_LAYERS + 2


@njit(**HELPER, forceinline=True)
def _light_coords(x, y, z, basis):
    u = x * basis[0, 0] + y * basis[0, 1] + z * basis[0, 2]
    v = x * basis[1, 0] + y * basis[1, 1] + z * basis[1, 2]
    d = x * basis[2, 0] + y * basis[2, 1] + z * basis[2, 2]
    return u, v, d


@njit(**parallel.KERNEL)
def _shadow_first_depth(lo, hi, points, offsets, order, basis, frame, out):
    """out[c]: the nearest hair depth per texel over chunk c of the strands (in `order`),
    sampled at most a texel apart along every segment; the chunks run in parallel."""
    nch = out.shape[0]
    res = out.shape[1]
    n = order.shape[0]
    u0 = frame[0]
    v0 = frame[1]
    inv_texel = frame[4]
    for c in range(lo, hi):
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
                pieces = as_int(math.sqrt((xb - xa) ** 2 + (yb - ya) ** 2)) + 1
                for p in range(pieces):
                    t = (p + 0.5) / pieces
                    tx = as_int(xa + t * (xb - xa))
                    ty = as_int(ya + t * (yb - ya))
                    if 0 <= tx < res and 0 <= ty < res:
                        d = da + t * (db - da)
                        if d < out[c, ty, tx]:
                            out[c, ty, tx] = d
                ua, va, da = ub, vb, db


@njit(**parallel.KERNEL)
def _shadow_dilate_first(lo, hi, src, out):
    """out[..., _FIRST] = the 3x3 minimum of src: the layers of a texel next to hair start
    at that hair, so the blurred coverage (`_shadow_blur_rows`, `_shadow_blur_cols_accumulate`)
    lands in a layer that exists."""
    res = src.shape[0]
    for y in range(lo, hi):
        for x in range(res):
            m = np.inf
            for j in range(max2(0, y - 1), min2(res, y + 2)):
                for i in range(max2(0, x - 1), min2(res, x + 2)):
                    m = min2(m, src[j, i])
            out[y, x, _FIRST] = m


@njit(**parallel.KERNEL)
def _shadow_deposit(lo, hi, points, offsets, order, widths, weight, basis, frame, first, out):
    """out[c, ..., k]: `weight` x the coverage (width x length across the light / texel area)
    of the segments of chunk c of the strands in layer k of each texel (layer k starts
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
    for c in range(lo, hi):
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
                pieces = as_int(length) + 1
                # a texel's coverage: width x length / texel^2, split over the pieces
                cover = weight * 0.5 * (widths[i - 1] + widths[i]) * inv_texel * length / pieces
                for p in range(pieces):
                    t = (p + 0.5) / pieces
                    tx = as_int(xa + t * (xb - xa))
                    ty = as_int(ya + t * (yb - ya))
                    if 0 <= tx < res and 0 <= ty < res:
                        rel = da + t * (db - da) - first[ty, tx]
                        layer = min2(as_int(math.sqrt(max2(rel, 0.0) * inv_delta)), layers - 1)
                        out[c, ty, tx, layer] += cover
                ua, va, da = ub, vb, db


@njit(**parallel.KERNEL)
def _segment_shadows(lo, hi, points, offsets, order, drawn, every, light,
                     sh_basis, sh_frame, sh_maps, head_frame, sh_head, out):  # fmt: skip
    """out[i, light]: the transmittance at the midpoint of segment i where drawn[i] >= 0 (one
    light per call, the strands in spatial order, so neighbouring lookups share the cache).
    With `every` = 2, only every other segment of a strand (its first, third, ..., and its
    last) is looked up, where it or a neighbour is drawn; a drawn segment between two of
    them takes their mean."""
    for k in range(lo, hi):
        s = order[k]
        first = offsets[s]
        last = offsets[s + 1] - 2
        for i in range(first, last + 1):
            if every == 2 and (i - first) % 2 == 1 and i < last:
                continue
            if drawn[i] < 0 and not (
                every == 2
                and ((i > first and drawn[i - 1] >= 0) or (i < last and drawn[i + 1] >= 0))
            ):
                continue
            out[i, light] = _transmittance(
                0.5 * (points[i, 0] + points[i + 1, 0]),
                0.5 * (points[i, 1] + points[i + 1, 1]),
                0.5 * (points[i, 2] + points[i + 1, 2]),
                light,
                sh_basis,
                sh_frame,
                sh_maps,
                head_frame,
                sh_head,
            )
        if every == 2:
            for i in range(first + 1, last, 2):
                if drawn[i] >= 0:
                    out[i, light] = 0.5 * (out[i - 1, light] + out[i + 1, light])


@njit(**parallel.KERNEL)
def _shadow_blur_rows(lo, hi, chunks, out):
    """The chunks summed (in order) and filtered by a [1 2 1] / 4 tent along x per layer; each
    row of the chunks is zeroed once read, ready for the next light's deposit (a row is read
    only by its own row's tent)."""
    nch = chunks.shape[0]
    res = chunks.shape[1]
    layers = chunks.shape[3]
    for y in range(lo, hi):
        for x in range(res):
            xl = max2(x - 1, 0)
            xr = min2(x + 1, res - 1)
            for k in range(layers):
                v = 0.0
                for c in range(nch):
                    v += 0.25 * chunks[c, y, xl, k] + 0.5 * chunks[c, y, x, k]
                    v += 0.25 * chunks[c, y, xr, k]
                out[y, x, _LAYERS + 1 + k] = v
        for c in range(nch):
            chunks[c, y] = 0.0


@njit(**parallel.KERNEL_NRT)
def _shadow_blur_cols_accumulate(lo, hi, maps):
    """In place: the tent along y, then prefix sums over the layers (the coverage in front
    of each layer) turned into the light left there; parallel over bands of columns, each
    walking down the rows with the previous row's original values carried (a band's part
    of a row lies together in memory, so the walk reads it in order)."""
    res = maps.shape[0]
    n = maps.shape[2]
    bands = min2(res, 16)
    for band in range(lo, hi):
        x0 = band * res // bands
        x1 = (band + 1) * res // bands
        prev = empty((x1 - x0, n), np.float64)
        for x in range(x0, x1):
            for k in range(n):
                prev[x - x0, k] = maps[0, x, k]
        for y in range(res):
            below = min2(y + 1, res - 1)
            for x in range(x0, x1):
                run = 0.0
                maps[y, x, _LAYERS] = 1.0
                for k in range(_LAYERS + 1, n):
                    cur = maps[y, x, k]
                    run += 0.25 * prev[x - x0, k] + 0.5 * cur + 0.25 * maps[below, x, k]
                    prev[x - x0, k] = cur
                    # no hair in front: exp(-0) is 1 exactly (most of a map: spare the exp)
                    maps[y, x, k] = math.exp(-SHADOW_DENSITY * run) if run != 0.0 else 1.0


@njit(**parallel.KERNEL)
def _zero(lo, hi, chunks):
    for y in range(lo, hi):
        chunks[:, y] = 0.0


@njit(**ENTRY)
def _head_shadow_depth(verts, faces, basis, u0, v0, texel, out):
    """out[y, x]: the head's nearest depth from the light per texel (orthographic z-buffer;
    `out` holds inf where nothing is drawn yet)."""
    res = out.shape[0]
    nv = verts.shape[0]
    tu = empty(nv, np.float64)
    tv = empty(nv, np.float64)
    td = empty(nv, np.float64)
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
        x_lo = max2(0, as_int(math.ceil(min2(min2(tu[a], tu[b]), tu[c]) - 0.5)))
        x_hi = min2(res - 1, as_int(math.floor(max2(max2(tu[a], tu[b]), tu[c]) - 0.5)))
        y_lo = max2(0, as_int(math.ceil(min2(min2(tv[a], tv[b]), tv[c]) - 0.5)))
        y_hi = min2(res - 1, as_int(math.floor(max2(max2(tv[a], tv[b]), tv[c]) - 0.5)))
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
                if d < out[y, x]:
                    out[y, x] = d


@njit(**HELPER, forceinline=True)
def _layer_light(rec, d, inv_delta, last_start, depth, layers):
    """The light the hair leaves at depth `d` in one texel of the deep opacity map,
    interpolated linearly inside its layer."""
    # layer k spans [k, k + 1) of sqrt(depth behind the first hair / delta); the last layer
    # takes everything deeper, interpolated linearly to the far side of the scene
    rel = max2(d - rec[_FIRST], 0.0)
    kf = math.sqrt(min2(rel * inv_delta, float(layers * layers)))
    layer = min2(as_int(kf), layers - 1)
    frac = kf - layer
    if layer == layers - 1:
        frac = min2((rel - last_start) / max2(depth - last_start, 1e-12), 1.0)
    t0 = rec[_LAYERS + layer]
    return t0 + frac * (rec[_LAYERS + 1 + layer] - t0)


@njit(**HELPER, forceinline=True)
def _bilinear_cell(u, v, light, sh_frame):
    """(ix, iy, wx, wy): the texel at or before light coordinates (u, v) in both axes, and the
    weights of the texels after it, for a bilinear read of `light`'s maps (the caller clamps
    the indices: the maps keep an empty margin)."""
    fx = (u - sh_frame[light, 0]) * sh_frame[light, 4] - 0.5
    fy = (v - sh_frame[light, 1]) * sh_frame[light, 4] - 0.5
    ix = as_int(math.floor(fx))
    iy = as_int(math.floor(fy))
    return ix, iy, fx - ix, fy - iy


@njit(**HELPER, forceinline=True)
def _transmittance(x, y, z, light, sh_basis, sh_frame, sh_maps, head_frame, sh_head):
    """The fraction of `light` reaching (x, y, z): the head's shadow (its depth map's test,
    filtered bilinearly over the four texels about the point: percentage-closer filtering, so
    shadow edges are smooth instead of stair-stepped texels) times exp(-density x the hair
    coverage in front of the point), read from the (pre-filtered) deep opacity map, bilinear.
    The maps keep an empty margin, so indices are clamped."""
    u, v, d = _light_coords(x, y, z, sh_basis[light])
    lit = _head_lit(u, v, d, head_frame[light, 2], light, head_frame, sh_head)
    if lit <= 0.0:
        return 0.0
    return lit * _hair_transmittance(u, v, d, light, sh_frame, sh_maps)


@njit(**ENTRY, **NO_NRT, forceinline=True)
def _head_lit(u, v, d, bias, light, sh_frame, sh_head):
    """The head's shadow test at light coordinates (u, v, d), bilinear over four texels:
    the fraction of them whose head (`ShadowMaps.head`) lies no nearer than d - bias."""
    res = sh_head.shape[1]
    ix, iy, wx, wy = _bilinear_cell(u, v, light, sh_frame)
    total = 0.0
    for dy in range(2):
        ty = min2(max2(iy + dy, 0), res - 1)
        wgt_y = wy if dy == 1 else 1.0 - wy
        for dx in range(2):
            tx = min2(max2(ix + dx, 0), res - 1)
            if d <= sh_head[light, ty, tx] + bias:
                total += wgt_y * (wx if dx == 1 else 1.0 - wx)
    return total


@njit(**HELPER, forceinline=True)
def _head_soft_lit(x, y, z, nx, ny, nz, light, sh_basis, head_frame, sh_head, disc, radius):
    """The head's own shadow at a point of it with unit normal n, filtered over `disc` taps
    `radius` metres about the point (`_head_lit` at each, against the depth the receiver's
    tangent plane has there, so a slope does not shadow itself; the plane's rise is capped at
    3 x the tap's distance, grazing light being dim anyway)."""
    texel = head_frame[light, 2]
    basis = sh_basis[light]
    u, v, d = _light_coords(x, y, z, basis)
    nu, nv, nw = _light_coords(nx, ny, nz, basis)
    lit = 0.0
    for k in range(disc.shape[0]):
        du = radius * disc[k, 0]
        dv = radius * disc[k, 1]
        cap = 3.0 * math.sqrt(du * du + dv * dv)
        rise = -(nu * du + nv * dv) / nw if nw < -1e-6 else cap
        rise = min2(max2(rise, -cap), cap)
        lit += _head_lit(u + du, v + dv, d + rise, texel, light, head_frame, sh_head)
    return lit / disc.shape[0]


@njit(**HELPER, forceinline=True)
def _hair_transmittance(u, v, d, light, sh_frame, sh_maps):
    """The hair's transmittance alone at light coordinates (u, v, d), bilinear."""
    inv_delta = sh_frame[light, 5]
    last_start = sh_frame[light, 3] * (sh_maps.shape[3] - 3) ** 2
    depth = sh_frame[light, 6]
    res = sh_maps.shape[1]
    layers = sh_maps.shape[3] - 2
    ix, iy, wx, wy = _bilinear_cell(u, v, light, sh_frame)
    total = 0.0
    for dy in range(2):
        ty = min2(max2(iy + dy, 0), res - 1)
        wgt_y = wy if dy == 1 else 1.0 - wy
        for dx in range(2):
            tx = min2(max2(ix + dx, 0), res - 1)
            rec = sh_maps[light, ty, tx]
            total += (
                wgt_y
                * (wx if dx == 1 else 1.0 - wx)
                * _layer_light(rec, d, inv_delta, last_start, depth, layers)
            )
    return total


@njit(**parallel.KERNEL)
def _transmittance_many(lo, hi, pts, light, sh_basis, sh_frame, sh_maps, head_frame, sh_head, out):
    for i in range(lo, hi):
        out[i] = _transmittance(pts[i, 0], pts[i, 1], pts[i, 2], light, sh_basis, sh_frame,
                                sh_maps, head_frame, sh_head)  # fmt: skip


class ShadowMaps:
    """Per light: an orthonormal light frame, a deep opacity map of the hair and a depth map of
    the head (in a frame of its own over the head)."""

    def __init__(
        self,
        basis: np.ndarray,
        frame: np.ndarray,
        maps: np.ndarray,
        head_frame: np.ndarray,
        head: np.ndarray,
    ):
        self.basis = basis  # float64 (L, 3, 3): rows u, v, w (w: the direction light travels)
        # float64 (L, 7): u0, v0, texel, delta (layer unit), 1/texel, 1/delta, scene depth
        self.frame = frame
        # float32 (L, R, R, K + 2): first hair depth, light left before each layer
        self.maps = maps
        # float64 (L, 7) as `frame`, over the head alone (delta unused), and float32 (L, R, R):
        # the head's nearest depth per texel (inf: none)
        self.head_frame = head_frame
        self.head = head

    @staticmethod
    def empty() -> ShadowMaps:
        """Maps that let all light through (no hair, no head)."""
        maps = np.ones((1, 2, 2, MAP_CHANNELS), dtype=np.float32)
        maps[..., _FIRST] = np.inf
        head = np.full((1, 2, 2), np.inf, dtype=np.float32)
        return ShadowMaps(np.eye(3)[None], np.ones((1, 7)), maps, np.ones((1, 7)), head)

    def transmittance(self, points: np.ndarray, light: int = 0) -> np.ndarray:
        """float64 (N,): the fraction of `light` reaching each point."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(pts.shape[0])
        parallel.over(len(pts), _transmittance_many, pts, light, self.basis, self.frame,
                      self.maps, self.head_frame, self.head, out, grain=256)  # fmt: skip
        return out


def _light_basis(direction: np.ndarray) -> np.ndarray:
    w = -direction / np.linalg.norm(direction)
    helper = np.array([0.0, 1.0, 0.0]) if abs(w[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, w)
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    return np.stack([u, v, w])


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])  # fmt: skip


def _light_frame(box: np.ndarray, b: np.ndarray, res: int) -> np.ndarray:
    """float64 (7,): a light frame (see ShadowMaps.frame) of `res` texels over the corners
    `box` seen along basis `b`: 2 % of margin and two empty texels on every side (lookups
    clamp to the border), layers of delta = 1/2000 of the larger extent (0.25 mm for a head:
    64 mm in 16)."""
    proj = box @ b.T
    pmin = proj.min(axis=0)
    pmax = proj.max(axis=0)
    extent = max(pmax[0] - pmin[0], pmax[1] - pmin[1], 1e-6) * 1.02 * res / (res - 4)
    texel = extent / res
    u0 = 0.5 * (pmin[0] + pmax[0]) - 0.5 * extent
    v0 = 0.5 * (pmin[1] + pmax[1]) - 0.5 * extent
    delta = max(extent, pmax[2] - pmin[2]) / 2000.0
    return np.array([u0, v0, texel, delta, 1.0 / texel, 1.0 / delta, pmax[2] - pmin[2]])


def head_shadow_planes(
    head: TriangleMesh | None, basis: np.ndarray, resolution: int
) -> tuple[np.ndarray, np.ndarray]:
    """(frame float64 (L, 7), depth float32 (L, R, R)): per light basis (L, 3, 3), a frame
    over the head alone and the head's nearest depth per texel (inf: none). They depend on
    the head, the lights' directions and the resolution only: the last few are kept in the
    process (by a digest of those). No kernel writes them (they stay writeable arrays all the
    same: a read-only array is another type to numba, and every kernel that reads them would
    compile once more for it)."""
    res = max(int(resolution), MIN_SHADOW_RESOLUTION)
    n = basis.shape[0]
    if head is None or head.faces.shape[0] == 0:
        return np.ones((n, 7)), np.full((n, 2, 2), np.inf, dtype=np.float32)
    verts = np.ascontiguousarray(head.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(head.faces, dtype=np.int64)
    key = memo.digest(verts, faces, np.ascontiguousarray(basis, dtype=np.float64), res)
    found = _HEAD_PLANES.fetch(key)
    if found is None:
        box = _box_corners(*bounds(verts))
        frame = np.stack([_light_frame(box, basis[k], res) for k in range(n)])
        depth = np.full((n, res, res), np.inf, dtype=np.float32)
        for k in range(n):
            u0, v0, texel = frame[k, :3]
            _head_shadow_depth(verts, faces, basis[k], u0, v0, texel, depth[k])
        found = _HEAD_PLANES.keep(key, (frame, depth))
    return found


_HEAD_PLANES = memo.Kept(4)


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
    """Deep opacity maps of the hair over the scene's extent and depth maps of the head over
    its own (`head_shadow_planes`), one per light direction (unit vectors towards the
    lights), `resolution` texels square.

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
    box = _box_corners(lo, hi)
    pts = np.ascontiguousarray(points, dtype=np.float32)
    offs = np.ascontiguousarray(offsets, dtype=np.int64)
    if order is None:
        order = spatial_order(pts, offs)
    n_lights = light_dirs.shape[0]
    basis = np.stack([_light_basis(np.asarray(d, dtype=np.float64)) for d in light_dirs])
    frame = np.stack([_light_frame(box, basis[k], res) for k in range(n_lights)])
    head_frame, head_depth = head_shadow_planes(head, basis, res)
    maps = np.empty((n_lights, res, res, MAP_CHANNELS), dtype=np.float32)
    if not pts.shape[0]:
        maps[..., _FIRST] = np.inf
        maps[..., _LAYERS:] = 1.0
        return ShadowMaps(basis, frame, maps, head_frame, head_depth)
    # a dense groom is sampled (SAMPLED_SHADOW_STRANDS): the coverage of every `stride`-th
    # strand at `stride` times the cover, the lookups at every `stride`-th segment
    stride = 2 if order.shape[0] >= SAMPLED_SHADOW_STRANDS else 1
    deposit_order = np.ascontiguousarray(order[::stride])
    if segment_shadows is not None and segment_drawn is None:
        segment_drawn = np.zeros(pts.shape[0], np.int32)
    chunks = np.empty((SHADOW_CHUNKS, res, res, OPACITY_LAYERS), dtype=np.float32)
    chunk_first = np.empty((SHADOW_CHUNKS, res, res), dtype=np.float32)
    parallel.over(res, _zero, chunks, grain=8)  # later lights': zeroed by _shadow_blur_rows
    for light in range(n_lights):
        b = basis[light]
        chunk_first.fill(np.inf)
        parallel.over(SHADOW_CHUNKS, _shadow_first_depth, pts, offs, order, b,
                      frame[light], chunk_first)  # fmt: skip
        parallel.over(res, _shadow_dilate_first, chunk_first.min(axis=0), maps[light], grain=8)
        first = np.ascontiguousarray(maps[light, ..., _FIRST])  # 4 MB, not strided over 75
        parallel.over(SHADOW_CHUNKS, _shadow_deposit, pts, offs, deposit_order, widths,
                      float(stride), b, frame[light], first, chunks)  # fmt: skip
        parallel.over(res, _shadow_blur_rows, chunks, maps[light], grain=8)
        parallel.over(min(res, 16), _shadow_blur_cols_accumulate, maps[light])
        if segment_shadows is not None:
            parallel.over(len(order), _segment_shadows, pts, offs, order, segment_drawn, stride,
                          light, basis, frame, maps, head_frame, head_depth, segment_shadows,
                          grain=16)  # fmt: skip
    return ShadowMaps(basis, frame, maps, head_frame, head_depth)
