"""§5 rasterisation: hair as one-pixel lines in the supersampled image, and the head mesh.

The head mesh is z-buffered (perspective-correct) and summarised in 8 x 8 occlusion tiles;
every hair vertex is projected, and a segment is dropped when it is off the picture or hidden
behind the head in every tile it touches, else it gets a front-to-back depth bucket. The
drawn segments are binned to horizontal bands of rows (front to back in each band, so bands
rasterise in parallel without write races) and drawn with a DDA: each covered pixel gains the
opacity w / pixel_size of the hair there, composited front to back. `spatial_order` walks the
strands in the Morton order of their roots, for cache locality here and in the shadow maps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc.runtime import parallel
from hairc.runtime.camera import NEAR
from hairc.runtime.kernel_ops import ENTRY, HELPER, as_int, max2, min2, prefetch

BAND_ROWS = 32  # rows of the supersampled image per raster band
DEPTH_BUCKETS = 2048  # front-to-back ordering resolution within a band
BIN_CHUNKS = 4
OPAQUE = 0.9995  # a pixel this opaque takes no more hair
HAIR_DEPTH_BIAS = 0.001  # metres: hair this close behind the head surface still shows
_TILE = 8  # supersampled pixels per side of the head-occlusion tiles
_AHEAD = 16  # entries: how far ahead the hair raster prefetches a segment's vertices


# ---------------------------------------------------------------- strand order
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


# ---------------------------------------------------------------- head rasteriser
@njit(**HELPER, forceinline=True)
def _edge(ax, ay, bx, by, px, py):
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@njit(**parallel.KERNEL)
def _raster_head(lo, hi, sx, sy, sz, faces, order, band_rows, depth, tri, bary):
    """Perspective-correct z-buffered triangles, parallel over bands of rows."""
    height = depth.shape[0]
    width = depth.shape[1]
    for k in range(lo, hi):
        band = order[k]
        r0 = band * band_rows
        r1 = min2(height, r0 + band_rows)
        for f in range(faces.shape[0]):
            a = faces[f, 0]
            b = faces[f, 1]
            c = faces[f, 2]
            if sz[a] <= NEAR or sz[b] <= NEAR or sz[c] <= NEAR:
                continue
            y_lo = max2(r0, as_int(math.ceil(min2(min2(sy[a], sy[b]), sy[c]) - 0.5)))
            y_hi = min2(r1 - 1, as_int(math.floor(max2(max2(sy[a], sy[b]), sy[c]) - 0.5)))
            if y_lo > y_hi:
                continue
            x_lo = max2(0, as_int(math.ceil(min2(min2(sx[a], sx[b]), sx[c]) - 0.5)))
            x_hi = min2(width - 1, as_int(math.floor(max2(max2(sx[a], sx[b]), sx[c]) - 0.5)))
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


@njit(**parallel.KERNEL)
def _head_tiles(lo, hi, depth, tile, out):
    """out[tr, tc]: the farthest head depth in each tile x tile block (inf where any pixel
    shows no head): hair behind that depth in a whole tile is hidden."""
    height = depth.shape[0]
    width = depth.shape[1]
    for tr in range(lo, hi):
        for tc in range(out.shape[1]):
            m = 0.0
            for y in range(tr * tile, min2((tr + 1) * tile, height)):
                for x in range(tc * tile, min2((tc + 1) * tile, width)):
                    m = max2(m, depth[y, x])
            out[tr, tc] = m


# ---------------------------------------------------------------- projection and culling
@njit(**parallel.KERNEL)
def _project_segments(lo, hi, points, offsets, order, widths, view, image, tiles, proj, seg_key):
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
    nbuckets = as_int(image[7])
    tile_rows = tiles.shape[0]
    tile_cols = tiles.shape[1]
    for k in range(lo, hi):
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
            pad = _pad(proj, i)
            if max2(x0, x1) + pad < 0.0 or min2(x0, x1) - pad >= width:
                continue
            if max2(y0, y1) + pad < 0.0 or min2(y0, y1) - pad >= height:
                continue
            same_x = points[i, 0] == points[i + 1, 0]
            if same_x and points[i, 1] == points[i + 1, 1] and points[i, 2] == points[i + 1, 2]:
                continue  # zero length: no tangent
            near = min2(z0, z1) - HAIR_DEPTH_BIAS
            c_lo = max2(as_int(min2(x0, x1) - pad) // _TILE, 0)
            c_hi = min2(as_int(max2(x0, x1) + pad) // _TILE, tile_cols - 1)
            r_lo = max2(as_int(min2(y0, y1) - pad) // _TILE, 0)
            r_hi = min2(as_int(max2(y0, y1) + pad) // _TILE, tile_rows - 1)
            hidden = True
            for tr in range(r_lo, r_hi + 1):
                for tc in range(c_lo, c_hi + 1):
                    if tiles[tr, tc] >= near:
                        hidden = False
            if hidden:
                continue
            bucket = as_int((0.5 * (z0 + z1) - zmin) * zscale)
            seg_key[i] = min2(max2(bucket, 0), nbuckets - 1)


# ---------------------------------------------------------------- binning to bands
@njit(**HELPER, forceinline=True)
def _band_range(y0, y1, pad, height, band_rows):
    """The bands a segment's rows touch, `pad` rows beyond its ends (a wide hair)."""
    r_lo = as_int(math.floor(min2(y0, y1) - pad))
    r_hi = as_int(math.floor(max2(y0, y1) + pad))
    r_lo = max2(r_lo, 0)
    r_hi = min2(r_hi, height - 1)
    return r_lo // band_rows, r_hi // band_rows


@njit(**HELPER, forceinline=True)
def _pad(proj, i):
    """Pixels a segment may cover beyond its centre line: half its widest coverage across the
    line (at most sqrt(2) x its width) plus one; 0 for the paper's one-pixel lines."""
    w = max2(proj[i, 3], proj[i + 1, 3]) * 1.4142136
    return 0.0 if w <= 1.0 else 0.5 * w + 1.0


@njit(**parallel.KERNEL)
def _bin_count(lo, hi, proj, seg_key, height, band_rows, nbuckets, counts):
    nch = counts.shape[0]
    nseg = seg_key.shape[0]
    for c in range(lo, hi):
        for i in range(c * nseg // nch, (c + 1) * nseg // nch):
            key = seg_key[i]
            if key < 0:
                continue
            b0, b1 = _band_range(proj[i, 1], proj[i + 1, 1], _pad(proj, i), height, band_rows)
            for band in range(b0, b1 + 1):
                counts[c, band * nbuckets + key] += 1


@njit(**parallel.KERNEL)
def _bin_fill(lo, hi, proj, seg_key, height, band_rows, nbuckets, cursor, entries):
    nch = cursor.shape[0]
    nseg = seg_key.shape[0]
    for c in range(lo, hi):
        for i in range(c * nseg // nch, (c + 1) * nseg // nch):
            key = seg_key[i]
            if key < 0:
                continue
            b0, b1 = _band_range(proj[i, 1], proj[i + 1, 1], _pad(proj, i), height, band_rows)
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
    parallel.over(BIN_CHUNKS, _bin_count, proj, seg_key, height, band_rows, DEPTH_BUCKETS, counts)
    per_slot = counts.sum(axis=0)
    start = np.zeros(per_slot.shape[0] + 1, dtype=np.int64)
    np.cumsum(per_slot, out=start[1:])
    cursor = start[None, :-1] + np.cumsum(counts, axis=0) - counts  # chunks in order
    entries = np.empty(int(start[-1]), dtype=np.int32)
    parallel.over(
        BIN_CHUNKS, _bin_fill, proj, seg_key, height, band_rows, DEPTH_BUCKETS,
        np.ascontiguousarray(cursor), entries,
    )  # fmt: skip
    band_start = start[::DEPTH_BUCKETS].copy()
    return entries, band_start


def _band_order(nbands: int) -> np.ndarray:
    """Even bands then odd ones: a contiguous chunk of this order holds every other band, which
    balances hair that crowds the middle of the picture."""
    return np.concatenate([np.arange(0, nbands, 2), np.arange(1, nbands, 2)]).astype(np.int64)


# ---------------------------------------------------------------- hair rasteriser
@njit(**HELPER, forceinline=True)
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


@njit(**HELPER, forceinline=True)
def _draw_segment(acc, head_depth, r0, r1, x0, y0, z0, w0, x1, y1, z1, w1, cr, cg, cb):
    """DDA over the pixel centres the segment crosses along its major axis, half-open
    (t in [0, 1)) so consecutive segments of a strand never cover a pixel twice; only rows
    r0 <= row < r1 (one band) are written.

    At each step the hair's opacity is its width times its length per step (w sqrt(1 +
    slope^2), pixels): the paper's one-pixel line while that is at most 1; a hair wider
    than a pixel (a close-up, or widths scaled up for coverage) is a band of that many
    pixels across the line, centred on it, each pixel as opaque as the part of it the band
    covers (so its coverage stays its width, and its inside is opaque)."""
    width = acc.shape[1]
    dx = x1 - x0
    dy = y1 - y0
    if abs(dx) >= abs(dy):
        if dx == 0.0:
            return
        step = math.sqrt(1.0 + (dy / dx) * (dy / dx))  # hair length per column
        if dx > 0.0:
            c_lo = as_int(math.ceil(x0 - 0.5))
            c_hi = as_int(math.ceil(x1 - 0.5)) - 1
        else:
            c_lo = as_int(math.floor(x1 - 0.5)) + 1
            c_hi = as_int(math.floor(x0 - 0.5))
        c_lo = max2(c_lo, 0)
        c_hi = min2(c_hi, width - 1)
        inv = 1.0 / dx
        for c in range(c_lo, c_hi + 1):
            t = (c + 0.5 - x0) * inv
            y = y0 + t * dy
            cover = (w0 + t * (w1 - w0)) * step
            z = z0 + t * (z1 - z0)
            if cover <= 1.0:
                r = as_int(math.floor(y))
                if r0 <= r < r1:
                    _fragment(acc, head_depth, r, c, z, cover, cr, cg, cb)
                continue
            lo = y - 0.5 * cover
            hi = y + 0.5 * cover
            for r in range(max2(as_int(math.floor(lo)), r0), min2(as_int(math.floor(hi)) + 1, r1)):
                alpha = min2(hi, r + 1.0) - max2(lo, float(r))
                if alpha > 0.0:
                    _fragment(acc, head_depth, r, c, z, alpha, cr, cg, cb)
    else:
        step = math.sqrt(1.0 + (dx / dy) * (dx / dy))
        if dy > 0.0:
            r_lo = as_int(math.ceil(y0 - 0.5))
            r_hi = as_int(math.ceil(y1 - 0.5)) - 1
        else:
            r_lo = as_int(math.floor(y1 - 0.5)) + 1
            r_hi = as_int(math.floor(y0 - 0.5))
        r_lo = max2(r_lo, r0)
        r_hi = min2(r_hi, r1 - 1)
        inv = 1.0 / dy
        for r in range(r_lo, r_hi + 1):
            t = (r + 0.5 - y0) * inv
            x = x0 + t * dx
            cover = (w0 + t * (w1 - w0)) * step
            z = z0 + t * (z1 - z0)
            if cover <= 1.0:
                c = as_int(math.floor(x))
                if 0 <= c < width:
                    _fragment(acc, head_depth, r, c, z, cover, cr, cg, cb)
                continue
            lo = x - 0.5 * cover
            hi = x + 0.5 * cover
            for c in range(
                max2(as_int(math.floor(lo)), 0), min2(as_int(math.floor(hi)) + 1, width)
            ):
                alpha = min2(hi, c + 1.0) - max2(lo, float(c))
                if alpha > 0.0:
                    _fragment(acc, head_depth, r, c, z, alpha, cr, cg, cb)


@njit(**ENTRY)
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


@njit(**parallel.KERNEL)
def _raster_hair(lo, hi, proj, seg_rgb, entries, band_start, order, band_rows, head_depth, acc):
    height = acc.shape[0]
    for k in range(lo, hi):
        band = order[k]
        r0 = band * band_rows
        r1 = min2(height, r0 + band_rows)
        e_end = band_start[band + 1]
        for e in range(band_start[band], e_end):
            if e + _AHEAD < e_end:  # the segment drawn _AHEAD entries on: its rows' lines
                j = entries[e + _AHEAD]
                prefetch(proj, 4 * j)
                prefetch(proj, 4 * j + 7)
                prefetch(seg_rgb, seg_rgb.shape[1] * j)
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


# ---------------------------------------------------------------- dots (figures)
@njit(**ENTRY)
def _splat_dots(sx, sy, z, colours, radius, tolerance, depth, acc):
    height = acc.shape[0]
    width = acc.shape[1]
    for i in range(sx.shape[0]):
        if z[i] <= NEAR:
            continue
        y_lo = max2(0, as_int(math.floor(sy[i] - radius)))
        y_hi = min2(height - 1, as_int(math.ceil(sy[i] + radius)))
        x_lo = max2(0, as_int(math.floor(sx[i] - radius)))
        x_hi = min2(width - 1, as_int(math.ceil(sx[i] + radius)))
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
