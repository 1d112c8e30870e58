"""Hair-head collision (§3.2): "we generate a spherical depth map centered at the centroid of the
scalp from the set of polygons representing the scalp and face. At each step of vector-tracing,
the depth value of the currently considered hair vertex is compared with the corresponding one in
the spherical depth map. In case it is smaller, we increase the depth of the vertex until it moves
outside the scalp."

The map is conservative: a cell holds at least the largest distance of the mesh from the centre
anywhere near the cell, so that a bilinear lookup never under-estimates the true outermost surface
and a pushed-out point is truly outside the mesh (see `build_depth_map`).

The module also casts exact rays from a centre to the outermost triangle (`RayGrid`), which the
scalp stage uses to keep only roots on the outermost surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hairc.runtime import csr, parallel
from hairc.runtime.kernel_ops import ENTRY, HELPER, NO_NRT, as_int, empty, max2, min2
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.pages import same_rows

_SAMPLE_SPACING = 0.3  # cells: the angular spacing of surface samples when rasterizing
_MAX_SUBDIVISION = 1024  # samples per triangle edge, at most (triangles very near the centre)


@dataclass(frozen=True, eq=False)
class SphericalDepthMap:
    """Distance from `centre` to the outermost surface, per direction (§3.2).

    depth: float32 (res, 2 res); row i is the polar angle (i + 0.5) pi / res from +Y, column j
    the azimuth -pi + (j + 0.5) pi / res, azimuth = atan2(x, z). 0 where no surface."""

    centre: np.ndarray
    depth: np.ndarray

    @property
    def resolution(self) -> int:
        return int(self.depth.shape[0])


# ---------------------------------------------------------------- building the map
@njit(**ENTRY, **NO_NRT)
def _cell(px, py, pz, res):
    """(row, col, r) of the direction of p (relative to the centre)."""
    r = math.sqrt(px * px + py * py + pz * pz)
    delta = math.pi / res
    cos_t = min2(max2(py / r, -1.0), 1.0) if r > 0.0 else 1.0
    row = min2(as_int(math.acos(cos_t) / delta), res - 1)
    col = min2(max2(as_int((math.atan2(px, pz) + math.pi) / delta), 0), 2 * res - 1)
    return row, col, r


@njit(**HELPER)
def _lower_bound_distance(ax, ay, az, bx, by, bz, cx, cy, cz):
    """A lower bound on the distance from the origin to triangle abc, and its longest edge."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - ax, cy - ay, cz - az
    wx, wy, wz = cx - bx, cy - by, cz - bz
    longest = math.sqrt(max2(ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz))
    longest = max2(longest, math.sqrt(wx * wx + wy * wy + wz * wz))
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    plane = abs(nx * ax + ny * ay + nz * az) / nn if nn > 0.0 else 0.0
    ra = math.sqrt(ax * ax + ay * ay + az * az)
    rb = math.sqrt(bx * bx + by * by + bz * bz)
    rc = math.sqrt(cx * cx + cy * cy + cz * cz)
    return max2(plane, min2(min2(ra, rb), rc) - longest), longest, max2(max2(ra, rb), rc)


@njit(**parallel.KERNEL)
def _rasterize(lo, hi, vertices, faces, centre, res, maps):
    """Per cell, the largest distance of any surface sample in it. Samples lie on a barycentric
    grid fine enough that any surface point is within _SAMPLE_SPACING cells (in angle) and
    within _SAMPLE_SPACING * delta * r of a sample. The faces in chunks lo..hi-1 of
    len(maps), each chunk into its own map (the caller takes their maximum)."""
    delta = math.pi / res
    chunks = maps.shape[0]
    n_faces = faces.shape[0]
    for chunk in range(lo, hi):
        out = maps[chunk]
        for t in range(chunk * n_faces // chunks, (chunk + 1) * n_faces // chunks):
            i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
            ax = vertices[i0, 0] - centre[0]
            ay = vertices[i0, 1] - centre[1]
            az = vertices[i0, 2] - centre[2]
            bx = vertices[i1, 0] - centre[0]
            by = vertices[i1, 1] - centre[1]
            bz = vertices[i1, 2] - centre[2]
            cx = vertices[i2, 0] - centre[0]
            cy = vertices[i2, 1] - centre[1]
            cz = vertices[i2, 2] - centre[2]
            r_lb, longest, r_max = _lower_bound_distance(ax, ay, az, bx, by, bz, cx, cy, cz)
            r_lb = max2(max2(r_lb, 1e-6 * r_max), 1e-12)
            n = as_int(math.ceil(longest / (_SAMPLE_SPACING * delta * r_lb)))
            n = min2(max2(n, 1), _MAX_SUBDIVISION)
            for i in range(n + 1):
                s = i / n
                for j in range(n + 1 - i):
                    u = j / n
                    px = ax + s * (bx - ax) + u * (cx - ax)
                    py = ay + s * (by - ay) + u * (cy - ay)
                    pz = az + s * (bz - az) + u * (cz - az)
                    row, col, r = _cell(px, py, pz, res)
                    if r > out[row, col]:
                        out[row, col] = r


@njit(**parallel.KERNEL)
def _dilate(lo, hi, raw, spacing, row_max, out):
    """Node (i, j) takes the max of the raw cells that can hold a sample within `spacing` cells
    (in angle) of its bilinear neighbourhood: polar in theta_i +- delta, azimuth in
    phi_j +- delta. That is rows i-1..i+1 and columns j +- floor(1.5 + e / delta), e the
    largest azimuth change over an angle of `spacing` cells there; whole rows at the poles.
    Rows lo..hi-1 of `out` (zeros), `row_max` each raw row's maximum."""
    res = raw.shape[0]
    cols = 2 * res
    delta = math.pi / res
    for i in range(lo, hi):
        theta = (i + 0.5) * delta
        t_lo = theta - (1.0 + spacing) * delta
        t_hi = theta + (1.0 + spacing) * delta
        half = cols
        if t_lo > 0.0 and t_hi < math.pi:
            arg = math.sin(0.5 * spacing * delta) / min2(math.sin(t_lo), math.sin(t_hi))
            if arg < 1.0:
                half = as_int(math.floor(1.5 + 2.0 * math.asin(arg) / delta))
        for ii in range(max2(0, i - 1), min2(res, i + 2)):
            if 2 * half + 1 >= cols:
                for j in range(cols):
                    out[i, j] = max2(out[i, j], row_max[ii])
                continue
            for j in range(cols):
                best = out[i, j]
                for k in range(-half, half + 1):
                    v = raw[ii, (j + k + cols) % cols]
                    if v > best:
                        best = v
                out[i, j] = best


def build_depth_map(mesh: TriangleMesh, centre: np.ndarray, resolution: int) -> SphericalDepthMap:
    """The spherical depth map of `mesh` about `centre` (§3.2), `resolution` rows of polar angle.

    Conservative by construction (delta = pi / res): every surface point x in direction q has
    a surface sample s within 0.3 delta of q (in angle) with |x - s| <= 0.3 delta |s - c|. A
    bilinear lookup at q blends four nodes whose +-1 cell neighbourhoods all contain q; each
    node holds (1 + 0.3 delta) times the largest sample distance of every cell that can hold a
    sample within 0.3 delta of its neighbourhood. So `depth_at` never under-estimates the
    outermost distance; it over-estimates by the surface's rise over about one cell (more at
    silhouettes such as the ears and the nose, and near the poles)."""
    from hairc.runtime import memo

    if resolution < 2:
        raise ValueError("the depth map needs a resolution of at least 2")
    c = np.ascontiguousarray(centre, dtype=np.float64).reshape(3)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    key = (vertices, faces, c, int(resolution))  # the same head gives the same map (memo.py)
    build = lambda: {"depth": _depth_map(vertices, faces, c, resolution).depth}  # noqa: E731
    return SphericalDepthMap(centre=c, depth=memo.arrays("depth", key, build, __file__)["depth"])


def _depth_map(
    vertices: np.ndarray, faces: np.ndarray, c: np.ndarray, resolution: int
) -> SphericalDepthMap:
    if faces.shape[0] == 0:
        return SphericalDepthMap(centre=c, depth=np.zeros((resolution, 2 * resolution), np.float32))
    maps = np.zeros((max(1, min(4 * parallel.threads(), 16)), resolution, 2 * resolution))
    parallel.over(len(maps), _rasterize, vertices, faces, c, resolution, maps)
    raw = maps.max(axis=0)
    dilated = np.zeros_like(raw)
    parallel.over(resolution, _dilate, raw, _SAMPLE_SPACING, raw.max(axis=1), dilated)
    dilated *= 1.0 + _SAMPLE_SPACING * math.pi / resolution
    depth = dilated.astype(np.float32)
    low = depth < dilated  # round up, never down
    depth[low] = np.nextafter(depth[low], np.float32(np.inf))
    return SphericalDepthMap(centre=c, depth=depth)


# ---------------------------------------------------------------- lookups
# One bilinear lookup and one push-out, inlined into the tracer's kernels and the array
# functions below alike (jit.KernelCacheLocator recompiles the tracer when they change).
@njit(**ENTRY, **NO_NRT, forceinline=True)
def depth_lookup(dx: float, dy: float, dz: float, rad: float, depth: np.ndarray) -> float:
    """The bilinear depth in direction d (|d| = rad > 0) from the centre: wraps in azimuth,
    clamps to the first and last rows at the poles."""
    res = depth.shape[0]
    cols = depth.shape[1]
    c = dy / rad
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    u = math.acos(c) * res / math.pi - 0.5
    v = (math.atan2(dx, dz) + math.pi) * res / math.pi - 0.5
    i0f = math.floor(u)
    fu = u - i0f
    i0 = as_int(i0f)
    i1 = i0 + 1
    if i0 < 0:
        i0 = 0
    if i1 > res - 1:
        i1 = res - 1
    if i1 < 0:
        i1 = 0
    if i0 > res - 1:
        i0 = res - 1
    j0f = math.floor(v)
    fv = v - j0f
    j0 = as_int(j0f) % cols
    j1 = (j0 + 1) % cols
    return (1.0 - fu) * ((1.0 - fv) * depth[i0, j0] + fv * depth[i0, j1]) + fu * (
        (1.0 - fv) * depth[i1, j0] + fv * depth[i1, j1]
    )


# A coarse bound over the depth map, so that most points need no lookup: the largest depth
# any direction of a cell may read, the cells binning cos(polar) over [-1, 1] (BOUND_ROWS) and
# the azimuth's pseudo-angle (`_pseudo_angle`, no trigonometry) over [-2, 2] (BOUND_COLS). A
# point at least its cell's bound + margin from the centre is outside whatever the lookup
# would say, and stays where it is.
BOUND_ROWS = 64
BOUND_COLS = 128
_BOUND_SLACK = 1e-9  # relative: a bilinear blend's rounding never exceeds its largest value by it


@njit(**HELPER, forceinline=True)
def _pseudo_angle(dx: float, dz: float) -> float:
    """A number in [-2, 2] increasing with atan2(dx, dz) (|dx| + |dz| > 0): dx / (|dx| + |dz|)
    in front (dz >= 0), folded past +-1 behind."""
    q = dx / (abs(dx) + abs(dz))
    if dz >= 0.0:
        return q
    return 2.0 - q if dx >= 0.0 else -2.0 - q


def _pseudo_angle_inverse(p: np.ndarray) -> np.ndarray:
    """The azimuth atan2(dx, dz) of pseudo-angles p in [-2, 2] (`_pseudo_angle`)."""
    q = np.where(p > 1.0, 2.0 - p, np.where(p < -1.0, -2.0 - p, p))
    dz = np.where(np.abs(p) > 1.0, -(1.0 - np.abs(q)), 1.0 - np.abs(q))
    theta = np.arctan2(q, dz)
    return np.where(p < -1.0, -np.abs(theta), theta)  # -2 is -pi (q = +0 there)


def depth_bound(depth: np.ndarray) -> np.ndarray:
    """float64 (BOUND_ROWS, BOUND_COLS): per cell of directions, at least the largest value
    `depth_lookup` can return for a direction in it: the maximum over every texel its
    bilinear reads can touch (the rows and columns the cell's corners map to, one more on
    each side for the rounding of the bins), raised by _BOUND_SLACK."""
    depth = np.asarray(depth, dtype=np.float64)
    res, cols = depth.shape
    if depth.size == 0:
        return np.zeros((BOUND_ROWS, BOUND_COLS))
    c_edges = np.linspace(-1.0, 1.0, BOUND_ROWS + 1)
    u = np.arccos(c_edges) * res / math.pi - 0.5  # decreasing in c
    row_lo = np.clip(np.floor(u[1:]).astype(np.int64) - 1, 0, res - 1)
    row_hi = np.clip(np.floor(u[:-1]).astype(np.int64) + 2, 0, res - 1)
    by_rows = np.stack([depth[a : b + 1].max(axis=0) for a, b in zip(row_lo, row_hi, strict=True)])
    v = (_pseudo_angle_inverse(np.linspace(-2.0, 2.0, BOUND_COLS + 1)) + math.pi) * res / math.pi
    v -= 0.5
    col_lo = np.floor(v[:-1]).astype(np.int64) - 1
    col_hi = np.floor(v[1:]).astype(np.int64) + 2
    bound = np.empty((BOUND_ROWS, BOUND_COLS))
    for m in range(BOUND_COLS):
        columns = np.arange(col_lo[m], col_hi[m] + 1) % cols
        bound[:, m] = by_rows[:, columns].max(axis=1)
    return bound * (1.0 + _BOUND_SLACK)


@njit(**HELPER, forceinline=True)
def _cell_bound(dx: float, dy: float, dz: float, rad: float, bound: np.ndarray) -> float:
    """The bound of the cell of direction d (|d| = rad > 0); inf at the poles' axis itself."""
    s = abs(dx) + abs(dz)
    if s == 0.0:
        return np.inf
    c = dy / rad
    c = min2(max2(c, -1.0), 1.0)
    rows = bound.shape[0]
    cols = bound.shape[1]
    i = min2(as_int((c + 1.0) * 0.5 * rows), rows - 1)
    j = min2(max2(as_int((_pseudo_angle(dx, dz) + 2.0) * 0.25 * cols), 0), cols - 1)
    return bound[i, j]


@njit(**HELPER, forceinline=True)
def push_out_point(
    px: float,
    py: float,
    pz: float,
    centre: np.ndarray,
    depth: np.ndarray,
    bound: np.ndarray,
    margin: float,
    outside: float,
) -> tuple[float, float, float]:
    """§3.2: a point closer to the centre than the depth map plus `margin` moves out along its
    ray from the centre to depth + margin; the centre itself leaves along +Y (the top of the
    scalp). `outside` is max(depth) + margin and `bound` the map's `depth_bound`: a point
    beyond either needs no lookup."""
    dx = px - centre[0]
    dy = py - centre[1]
    dz = pz - centre[2]
    rad = math.sqrt(dx * dx + dy * dy + dz * dz)
    if rad >= outside:
        return px, py, pz
    if rad == 0.0:
        target = depth_lookup(0.0, 1.0, 0.0, 1.0, depth) + margin
        return centre[0], centre[1] + target, centre[2]
    if rad >= _cell_bound(dx, dy, dz, rad, bound) + margin:
        return px, py, pz
    target = depth_lookup(dx, dy, dz, rad, depth) + margin
    if rad >= target:
        return px, py, pz
    k = target / rad
    return centre[0] + dx * k, centre[1] + dy * k, centre[2] + dz * k


@njit(**parallel.KERNEL)
def _depth_many(lo, hi, depth, centre, points, out):
    for k in range(lo, hi):
        dx = points[k, 0] - centre[0]
        dy = points[k, 1] - centre[1]
        dz = points[k, 2] - centre[2]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r == 0.0:
            dx, dy, dz, r = 0.0, 1.0, 0.0, 1.0
        out[k] = depth_lookup(dx, dy, dz, r, depth)


@njit(**parallel.KERNEL)
def _push_many(lo, hi, depth, bound, centre, points, margin, outside, out):
    for k in range(lo, hi):
        x, y, z = push_out_point(
            points[k, 0], points[k, 1], points[k, 2], centre, depth, bound, margin, outside
        )
        out[k, 0] = x
        out[k, 1] = y
        out[k, 2] = z


@njit(**parallel.KERNEL)
def _push_strands(lo, hi, depth, bound, centre, points, offsets, margin, outside, out, same):
    """`_push_many` over float32 strands, their roots kept, written as float32 into `out`: the
    arithmetic is push_out's (float64 per point), without its float64 copies of the groom.
    `same`: `out` is `points` (each point read before it is written; rows beyond the head's
    reach are not copied)."""
    outside2 = outside * outside
    for s in range(lo, hi):
        a = offsets[s]
        out[a, 0] = points[a, 0]
        out[a, 1] = points[a, 1]
        out[a, 2] = points[a, 2]
        for k in range(a + 1, offsets[s + 1]):
            px = np.float64(points[k, 0])
            py = np.float64(points[k, 1])
            pz = np.float64(points[k, 2])
            dx = px - centre[0]
            dy = py - centre[1]
            dz = pz - centre[2]
            if dx * dx + dy * dy + dz * dz > outside2:
                if same:
                    continue
                out[k, 0] = points[k, 0]
                out[k, 1] = points[k, 1]
                out[k, 2] = points[k, 2]
                continue
            x, y, z = push_out_point(px, py, pz, centre, depth, bound, margin, outside)
            out[k, 0] = np.float32(x)
            out[k, 1] = np.float32(y)
            out[k, 2] = np.float32(z)


def push_out_strands(
    depth_map: SphericalDepthMap,
    points: np.ndarray,
    offsets: np.ndarray,
    margin: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """float32 (V, 3): `push_out` of every vertex but each strand's root (offsets: int64
    (N + 1,)), equal to it rounded to float32 (the points are float32 strands); into `out`
    where given (`points` itself for in place), else a new array."""
    p = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    out = np.empty_like(p) if out is None else out
    depth = _depth64(depth_map)
    outside = float(depth.max()) + float(margin) if depth.size else 0.0
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    parallel.over(
        len(offsets) - 1, _push_strands, depth, depth_bound(depth), _centre(depth_map), p,
        offsets, float(margin), outside, out, same_rows(out, p), grain=16,
    )  # fmt: skip
    return out


def depth_at(depth_map: SphericalDepthMap, points: np.ndarray) -> np.ndarray:
    """float32 (N,): the bilinearly interpolated depth in each point's direction from the
    centre (the point at the centre itself looks up +Y)."""
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty(p.shape[0], dtype=np.float64)
    parallel.over(len(p), _depth_many, _depth64(depth_map), _centre(depth_map), p, out, grain=1024)
    return out.astype(np.float32)


def push_out(depth_map: SphericalDepthMap, points: np.ndarray, margin: float) -> np.ndarray:
    """float64 (N, 3): every point p with |p - c| < depth + margin moved out along its ray from
    the centre to depth + margin (§3.2); the others unchanged."""
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty_like(p)
    depth = _depth64(depth_map)
    outside = float(depth.max()) + float(margin) if depth.size else 0.0
    parallel.over(
        len(p), _push_many, depth, depth_bound(depth), _centre(depth_map), p, float(margin),
        outside, out, grain=1024,
    )  # fmt: skip
    return out


def _depth64(depth_map: SphericalDepthMap) -> np.ndarray:
    """The map's depths as the kernels read them (float64, C order)."""
    return np.ascontiguousarray(depth_map.depth, dtype=np.float64)


def _centre(depth_map: SphericalDepthMap) -> np.ndarray:
    return np.ascontiguousarray(depth_map.centre, dtype=np.float64).reshape(3)


# ---------------------------------------------------------------- exact outermost ray hits
@dataclass(frozen=True, eq=False)
class RayGrid:
    """Triangles binned by the (polar, azimuth) cells their central projection from `centre`
    can touch (same cell layout as SphericalDepthMap), for exact rays from the centre.

    cell_start: int64 (res * 2 res + 1,), CSR offsets; cell_faces: int32, triangle ids."""

    centre: np.ndarray
    resolution: int
    vertices: np.ndarray
    faces: np.ndarray
    cell_start: np.ndarray
    cell_faces: np.ndarray


@njit(**HELPER)
def _ray_triangle(ox, oy, oz, dx, dy, dz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Möller-Trumbore: the ray parameter t of the hit (or -1 when none), both sides."""
    e1x, e1y, e1z = bx - ax, by - ay, bz - az
    e2x, e2y, e2z = cx - ax, cy - ay, cz - az
    hx = dy * e2z - dz * e2y
    hy = dz * e2x - dx * e2z
    hz = dx * e2y - dy * e2x
    det = e1x * hx + e1y * hy + e1z * hz
    if det == 0.0:
        return -1.0
    inv = 1.0 / det
    sx, sy, sz = ox - ax, oy - ay, oz - az
    u = (sx * hx + sy * hy + sz * hz) * inv
    if u < -1e-12 or u > 1.0 + 1e-12:
        return -1.0
    qx = sy * e1z - sz * e1y
    qy = sz * e1x - sx * e1z
    qz = sx * e1y - sy * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < -1e-12 or u + v > 1.0 + 1e-12:
        return -1.0
    return (e2x * qx + e2y * qy + e2z * qz) * inv


@njit(**parallel.KERNEL_NRT)
def _face_boxes_range(lo, hi, vertices, faces, centre, res, box):
    """Per triangle lo..hi-1: first row, last row, first column and column count of the cells
    its projection can touch (edges sampled at half a cell; one cell of margin)."""
    delta = math.pi / res
    cols = 2 * res
    for t in range(lo, hi):
        p = empty((3, 3), np.float64)
        for k in range(3):
            for a in range(3):
                p[k, a] = vertices[faces[t, k], a] - centre[a]
        r_lb, longest, r_max = _lower_bound_distance(
            p[0, 0], p[0, 1], p[0, 2], p[1, 0], p[1, 1], p[1, 2], p[2, 0], p[2, 1], p[2, 2]
        )
        r_lb = max2(max2(r_lb, 1e-6 * r_max), 1e-12)
        full = False
        theta_lo = math.pi
        theta_hi = 0.0
        for sign in (1.0, -1.0):  # does the projection contain a pole?
            hit = _ray_triangle(
                0.0, 0.0, 0.0, 0.0, sign, 0.0,
                p[0, 0], p[0, 1], p[0, 2], p[1, 0], p[1, 1], p[1, 2], p[2, 0], p[2, 1], p[2, 2],
            )  # fmt: skip
            if hit >= 0.0:
                full = True
                if sign > 0.0:
                    theta_lo = 0.0
                else:
                    theta_hi = math.pi
        phi_prev = 0.0
        unwrapped = 0.0
        phi_lo = 1e300
        phi_hi = -1e300
        first = True
        for e in range(3):
            a = e
            b = (e + 1) % 3
            ex = p[b, 0] - p[a, 0]
            ey = p[b, 1] - p[a, 1]
            ez = p[b, 2] - p[a, 2]
            length = math.sqrt(ex * ex + ey * ey + ez * ez)
            m = as_int(math.ceil(length / (0.5 * delta * r_lb)))
            m = min2(max2(m, 8), 4096)
            for k in range(m):
                s = k / m
                x = p[a, 0] + s * ex
                y = p[a, 1] + s * ey
                z = p[a, 2] + s * ez
                r = math.sqrt(x * x + y * y + z * z)
                if r == 0.0:
                    full = True
                    theta_lo = 0.0
                    theta_hi = math.pi
                    continue
                theta = math.acos(min2(max2(y / r, -1.0), 1.0))
                theta_lo = min2(theta_lo, theta)
                theta_hi = max2(theta_hi, theta)
                phi = math.atan2(x, z)
                if first:
                    unwrapped = phi
                    first = False
                else:
                    step = phi - phi_prev
                    step -= 2.0 * math.pi * math.floor((step + math.pi) / (2.0 * math.pi))
                    unwrapped += step
                phi_prev = phi
                phi_lo = min2(phi_lo, unwrapped)
                phi_hi = max2(phi_hi, unwrapped)
        if theta_lo < 4.0 * delta or theta_hi > math.pi - 4.0 * delta:
            full = True
        if phi_hi - phi_lo > math.pi:
            full = True
        row0 = max2(as_int(theta_lo / delta) - 1, 0)
        row1 = min2(as_int(theta_hi / delta) + 1, res - 1)
        if full:
            col0 = 0
            ncol = cols
        else:
            col0 = as_int(math.floor((phi_lo + math.pi) / delta)) - 1
            ncol = min2(as_int(math.floor((phi_hi + math.pi) / delta)) + 1 - col0 + 1, cols)
        box[t, 0] = row0
        box[t, 1] = row1
        box[t, 2] = col0
        box[t, 3] = ncol


def _face_boxes(vertices, faces, centre, res) -> np.ndarray:
    """int64 (F, 4): `_face_boxes_range` of every triangle."""
    box = np.empty((faces.shape[0], 4), dtype=np.int64)
    parallel.over(faces.shape[0], _face_boxes_range, vertices, faces, centre, res, box, grain=64)
    return box


def _bin(box: np.ndarray, res: int) -> tuple[np.ndarray, np.ndarray]:
    """(start int64 (cells + 1,), items int32): the triangles of each cell of the ray grid, in
    the cells' order, each cell's in the triangles' order. numpy, not a kernel: a first run
    would spend a second compiling one (numba's own cumsum and allocations with it) for what
    numpy does in milliseconds."""
    cols = 2 * res
    box = np.asarray(box, dtype=np.int64)
    width = np.maximum(box[:, 3], 0)
    per = np.maximum(box[:, 1] - box[:, 0] + 1, 0) * width  # the cells a triangle touches
    tri, k = csr.spread(per, np.int32)  # k: the entry in the triangle's box
    width = np.maximum(width, 1)[tri]
    row = box[tri, 0] + k // width
    cell = row * cols + (box[tri, 2] + cols + k % width) % cols
    start, order = csr.group(cell, res * cols)  # stable: a cell's in ascending order
    return start, tri[order]


def build_ray_grid(mesh: TriangleMesh, centre: np.ndarray, resolution: int = 256) -> RayGrid:
    """Bin the mesh's triangles for exact rays from `centre` (see `outermost_distance`)."""
    from hairc.runtime import memo

    c = np.ascontiguousarray(centre, dtype=np.float64).reshape(3)
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)

    def build() -> dict[str, np.ndarray]:
        start, items = _bin(_face_boxes(vertices, faces, c, resolution), resolution)
        return {"start": start, "items": items}

    found = memo.arrays("raygrid", (vertices, faces, c, int(resolution)), build, __file__)
    return RayGrid(c, resolution, vertices, faces, found["start"], found["items"])


@njit(**parallel.KERNEL)
def _outermost(lo, hi, vertices, faces, centre, res, start, items, directions, out_t, out_face):
    cols = 2 * res
    for k in range(lo, hi):
        dx, dy, dz = directions[k, 0], directions[k, 1], directions[k, 2]
        row, col, _ = _cell(dx, dy, dz, res)
        cell = row * cols + col
        best = 0.0
        best_face = -1
        for q in range(start[cell], start[cell + 1]):
            t = items[q]
            i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
            hit = _ray_triangle(
                centre[0], centre[1], centre[2], dx, dy, dz,
                vertices[i0, 0], vertices[i0, 1], vertices[i0, 2],
                vertices[i1, 0], vertices[i1, 1], vertices[i1, 2],
                vertices[i2, 0], vertices[i2, 1], vertices[i2, 2],
            )  # fmt: skip
            if hit > best:
                best = hit
                best_face = t
        out_t[k] = best
        out_face[k] = best_face


def outermost_hits(grid: RayGrid, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For unit `directions` (N, 3) from the grid's centre: the distance to the outermost
    triangle hit (float64, 0 where none) and that triangle's id (int64, -1 where none)."""
    d = np.ascontiguousarray(directions, dtype=np.float64).reshape(-1, 3)
    out_t = np.empty(d.shape[0])
    out_face = np.empty(d.shape[0], dtype=np.int64)
    parallel.over(
        d.shape[0], _outermost, grid.vertices, grid.faces, grid.centre, grid.resolution,
        grid.cell_start, grid.cell_faces, d, out_t, out_face, grain=256,
    )  # fmt: skip
    return out_t, out_face
