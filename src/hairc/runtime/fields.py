"""Vector-field primitives (§3.1, §3.3): orientation x strength x falloff(r) in a local frame.

Each `ir.Primitive` is evaluated in its local frame (the inverse of its 4x4 local -> world
transform) and rotated back to world. Local conventions (segments on the local z axis, centred):

- uniform:          orientation = `direction`; r = |p|.
- point_charge:     orientation = p / |p| (away from the charge for strength > 0); r = |p|.
- line_charge:      orientation = (p - q) / |p - q|, q the segment's nearest point; r = |p - q|.
- ellipsoid_charge: orientation = the normal (x/a^2, y/b^2, z/c^2) of the Eq. (3) ellipsoid
                    through p; r = sqrt(x^2/a^2 + y^2/b^2 + z^2/c^2) (Eq. 3).
- linear_current:   circles about the local z axis (right-handed about +z for strength > 0),
                    tilted by `twist` towards the axis direction: cos(twist) e_phi + sin(twist) e_z,
                    which winds spirals along the roller; r = distance to the segment.
- arc_current:      the same about an arc of `radius` in the local xy plane from +x through
                    `sweep` radians: t x (p - q) normalised, t the arc's tangent at its nearest
                    point q, tilted by `twist` towards t; r = |p - q|.
- comb:             orientation = local +z; r = distance to the segment.
- wave:             a pyramid of infinite height with its apex at the scalp centroid, its axis the
                    transform's local +z (the transform's translation is not used: the apex is the
                    centroid, §3.3), half-angles width_x (in the local xz plane) and width_y (in the
                    local yz plane). Orientation = the unit vector from the centroid; strength gains
                    sin(2 pi theta_y / period + phase), theta_y = atan2(y, z) the angle across the
                    pyramid, so the spatial period shrinks towards the centroid; 0 outside; r = |p|.

Zero-length orientations (a point charge at its own centre, a point on a current's axis) give a
zero vector. The field a strand rooted in region k feels is the sum over the primitives whose
domain contains k (§3.1).

`field_at` is the numpy reference; `pack_field` builds flat arrays for the numba tracer (whose
scalar twin of these formulas is trace._local_vector, with trace.field_at_packed to evaluate
it), including what makes locality cheap (§6): per region the list of unbounded primitives in
its domain, and a `SupportGrid` of the bounded ones, so each step evaluates only the few
primitives that can be non-zero there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hairc.compiler import ir
from hairc.runtime.falloff import evaluate_falloff, flatten_falloff, support_radius

KIND_CODES: dict[str, int] = {
    "uniform": 0,
    "point_charge": 1,
    "line_charge": 2,
    "ellipsoid_charge": 3,
    "linear_current": 4,
    "arc_current": 5,
    "comb": 6,
    "wave": 7,
}

N_PARAMS = 6  # packed parameters per primitive
_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------- frames and parameters
def _local_frame(prim: ir.Primitive, centroid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, t): the local -> world linear part (3, 3) and origin (3,); the wave's origin is the
    scalp centroid."""
    m = np.asarray(prim.transform, dtype=np.float64).reshape(4, 4)
    a = m[:3, :3].copy()
    t = m[:3, 3].copy()
    if prim.kind == "wave":
        t = np.asarray(centroid, dtype=np.float64).reshape(3).copy()
    return a, t


def _kind_params(prim: ir.Primitive) -> np.ndarray:
    """N_PARAMS float64 parameters per kind, as the kernels read them."""
    p = np.zeros(N_PARAMS, dtype=np.float64)
    kind = prim.kind
    if kind == "uniform":
        d = np.asarray(prim.param("direction"), dtype=np.float64)
        n = float(np.linalg.norm(d))
        p[:3] = d / n if n > 0.0 else 0.0
    elif kind in ("line_charge", "comb"):
        p[0] = 0.5 * float(prim.param("length"))
    elif kind == "ellipsoid_charge":
        p[0] = 1.0 / float(prim.param("a")) ** 2
        p[1] = 1.0 / float(prim.param("b")) ** 2
        p[2] = 1.0 / float(prim.param("c")) ** 2
    elif kind == "linear_current":
        twist = float(prim.param("twist"))
        p[:3] = 0.5 * float(prim.param("length")), math.cos(twist), math.sin(twist)
    elif kind == "arc_current":
        twist = float(prim.param("twist"))
        sweep = float(prim.param("sweep"))
        p[:] = (
            float(prim.param("radius")),
            sweep,
            math.cos(twist),
            math.sin(twist),
            math.cos(sweep),
            math.sin(sweep),
        )
    elif kind == "wave":
        p[:4] = (
            float(prim.param("width_x")),
            float(prim.param("width_y")),
            float(prim.param("period")),
            float(prim.param("phase")),
        )
    elif kind != "point_charge":
        raise ValueError(f"unknown primitive kind {kind!r}")
    return p


def _support_sphere(prim: ir.Primitive, a: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, float]:
    """World centre and radius of a sphere outside which the primitive is exactly 0."""
    radius = support_radius(prim.falloff)
    if prim.strength == 0.0:
        radius = 0.0
    if not math.isfinite(radius):
        return t, math.inf
    kind = prim.kind
    if kind == "ellipsoid_charge":
        radius *= max(float(prim.param(k)) for k in ("a", "b", "c"))
    elif kind in ("line_charge", "comb", "linear_current"):
        radius += 0.5 * float(prim.param("length"))
    elif kind == "arc_current":
        radius += float(prim.param("radius"))
    scale = float(np.linalg.norm(a, 2))  # 1 for a rigid transform
    return t, radius * scale


# ---------------------------------------------------------------- numpy reference
def _segment_offset(pl: np.ndarray, half: float) -> np.ndarray:
    q = np.zeros_like(pl)
    q[:, 2] = np.clip(pl[:, 2], -half, half)
    return pl - q


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=1)
    safe = np.where(n > 0.0, n, 1.0)
    return np.where((n > 0.0)[:, None], v / safe[:, None], 0.0), n


def _local_field(kind: str, par: np.ndarray, pl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(orientation times any angular gain, r) in the local frame, vectorised over points."""
    if kind == "uniform":
        return np.broadcast_to(par[:3], pl.shape).copy(), np.linalg.norm(pl, axis=1)
    if kind == "point_charge":
        return _unit(pl)
    if kind == "line_charge":
        return _unit(_segment_offset(pl, par[0]))
    if kind == "comb":
        d = _segment_offset(pl, par[0])
        o = np.zeros_like(pl)
        o[:, 2] = 1.0
        return o, np.linalg.norm(d, axis=1)
    if kind == "ellipsoid_charge":
        g = pl * par[:3]
        r = np.sqrt(np.maximum(np.sum(pl * g, axis=1), 0.0))
        return _unit(g)[0], r
    if kind == "linear_current":
        d = _segment_offset(pl, par[0])
        circ, rho = _unit(np.stack([-pl[:, 1], pl[:, 0], np.zeros(len(pl))], axis=1))
        o = par[1] * circ
        o[:, 2] += par[2]
        o[rho == 0.0] = 0.0
        return o, np.linalg.norm(d, axis=1)
    if kind == "arc_current":
        radius, sweep, cos_twist, sin_twist = par[:4]
        phi = np.mod(np.arctan2(pl[:, 1], pl[:, 0]), _TWO_PI)
        on_arc = phi <= sweep
        e0 = np.array([radius, 0.0, 0.0])
        e1 = radius * np.array([math.cos(sweep), math.sin(sweep), 0.0])
        d0 = np.sum((pl - e0) ** 2, axis=1)
        d1 = np.sum((pl - e1) ** 2, axis=1)
        phi_q = np.where(on_arc, phi, np.where(d1 < d0, sweep, 0.0))
        q = radius * np.stack([np.cos(phi_q), np.sin(phi_q), np.zeros(len(pl))], axis=1)
        tangent = np.stack([-np.sin(phi_q), np.cos(phi_q), np.zeros(len(pl))], axis=1)
        d = pl - q
        circ, n = _unit(np.cross(tangent, d))
        o = cos_twist * circ + sin_twist * tangent
        o[n == 0.0] = 0.0
        return o, np.linalg.norm(d, axis=1)
    if kind == "wave":
        wx, wy, period, phase = par[:4]
        x, y, z = pl[:, 0], pl[:, 1], pl[:, 2]
        theta_y = np.arctan2(y, z)
        inside = (z > 0.0) & (np.abs(np.arctan2(x, z)) <= wx) & (np.abs(theta_y) <= wy)
        o, r = _unit(pl)
        gain = np.where(inside, np.sin(_TWO_PI * theta_y / period + phase), 0.0)
        return o * gain[:, None], r
    raise ValueError(f"unknown primitive kind {kind!r}")


def primitive_field(prim: ir.Primitive, points: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """float64 (N, 3): one primitive's vector at world points (numpy reference)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    a, t = _local_frame(prim, np.asarray(centroid, dtype=np.float64))
    pl = (pts - t) @ np.linalg.inv(a).T
    orientation, r = _local_field(prim.kind, _kind_params(prim), pl)
    magnitude = prim.strength * evaluate_falloff(prim.falloff, r)
    return (orientation * magnitude[:, None]) @ a.T


def field_at(
    primitives: Sequence[ir.Primitive],
    points: np.ndarray,
    centroid: np.ndarray,
    strand_regions: np.ndarray | None = None,
    region_names: Sequence[str] = (),
) -> np.ndarray:
    """float64 (N, 3): the superimposed field (§3) at world points.

    With `strand_regions` (N,) indices into `region_names`, point i feels only the primitives
    whose domain contains its region (§3.1); without, every primitive applies everywhere."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    total = np.zeros_like(pts)
    names = list(region_names)
    for prim in primitives:
        vec = primitive_field(prim, pts, centroid)
        if strand_regions is not None:
            member = np.array([name in prim.domain for name in names], dtype=bool)
            vec = vec * member[np.asarray(strand_regions, dtype=np.int64)][:, None]
        total += vec
    return total


# ---------------------------------------------------------------- packed form
@dataclass(frozen=True, eq=False)
class PackedField:
    """The primitives of a style as flat arrays for the numba kernels.

    kind int64 (M,), strength float64 (M,), params float64 (M, 6) (see `_kind_params`),
    frame float64 (M, 21): world -> local linear part (9, row-major), local origin (3),
    local -> world linear part (9); falloff factors as CSR: fo_start, fo_count int64 (M,),
    fo_code int64 (K,), fo_param float64 (K, 4); support spheres sphere_centre (M, 3) and
    sphere_radius (M,) (inf: unbounded); domain bool (M, R) over the style's regions; per
    region the CSR lists of its live primitives (region_offsets (R+1,), region_index) and of
    its live unbounded ones (global_offsets, global_index); and `grid`, the bounded ones by
    space."""

    kind: np.ndarray
    strength: np.ndarray
    params: np.ndarray
    frame: np.ndarray
    fo_start: np.ndarray
    fo_count: np.ndarray
    fo_code: np.ndarray
    fo_param: np.ndarray
    sphere_centre: np.ndarray
    sphere_radius: np.ndarray
    domain: np.ndarray
    region_offsets: np.ndarray
    region_index: np.ndarray
    global_offsets: np.ndarray
    global_index: np.ndarray
    grid: SupportGrid

    @property
    def count(self) -> int:
        return int(self.kind.shape[0])


def pack_field(
    primitives: Sequence[ir.Primitive], centroid: np.ndarray, region_names: Sequence[str]
) -> PackedField:
    """Flatten primitives for the tracer; primitives that are identically 0 (strength 0 or
    a zero falloff) are listed in no region. With no region names, one implicit region 0
    holds every primitive (domains ignored)."""
    m = len(primitives)
    names = list(region_names)
    implicit = not names
    if implicit:
        names = [""]
    kind = np.zeros(m, dtype=np.int64)
    strength = np.zeros(m, dtype=np.float64)
    params = np.zeros((m, N_PARAMS), dtype=np.float64)
    frame = np.zeros((m, 21), dtype=np.float64)
    fo_start = np.zeros(m, dtype=np.int64)
    fo_count = np.zeros(m, dtype=np.int64)
    codes: list[int] = []
    fparams: list[tuple[float, float, float, float]] = []
    sphere_centre = np.zeros((m, 3), dtype=np.float64)
    sphere_radius = np.zeros(m, dtype=np.float64)
    domain = np.zeros((m, len(names)), dtype=bool)
    centroid = np.asarray(centroid, dtype=np.float64).reshape(3)
    for i, prim in enumerate(primitives):
        if prim.kind not in KIND_CODES:
            raise ValueError(f"unknown primitive kind {prim.kind!r}")
        kind[i] = KIND_CODES[prim.kind]
        strength[i] = float(prim.strength)
        params[i] = _kind_params(prim)
        a, t = _local_frame(prim, centroid)
        frame[i, :9] = np.linalg.inv(a).reshape(9)
        frame[i, 9:12] = t
        frame[i, 12:] = a.reshape(9)
        factors = flatten_falloff(prim.falloff)
        fo_start[i] = len(codes)
        fo_count[i] = len(factors)
        for code, fp in factors:
            codes.append(code)
            fparams.append(fp)
        sphere_centre[i], sphere_radius[i] = _support_sphere(prim, a, t)
        if sphere_radius[i] > 0.0:
            domain[i] = True if implicit else [name in prim.domain for name in names]
    region_offsets, region_index = _per_region(domain)
    global_offsets, global_index = _per_region(domain & np.isinf(sphere_radius)[:, None])
    bounded = domain.any(axis=1) & np.isfinite(sphere_radius)
    return PackedField(
        kind=kind,
        strength=strength,
        params=params,
        frame=frame,
        fo_start=fo_start,
        fo_count=fo_count,
        fo_code=np.asarray(codes, dtype=np.int64),
        fo_param=np.asarray(fparams, dtype=np.float64).reshape(-1, 4),
        sphere_centre=sphere_centre,
        sphere_radius=sphere_radius,
        domain=domain,
        region_offsets=region_offsets,
        region_index=region_index,
        global_offsets=global_offsets,
        global_index=global_index,
        grid=support_grid(sphere_centre, sphere_radius, bounded),
    )


def _per_region(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of a (primitives, regions) mask: region g's primitives, in primitive order,
    are index[offsets[g]:offsets[g + 1]]."""
    offsets = np.zeros(mask.shape[1] + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(mask.sum(axis=0))
    return offsets, np.nonzero(mask.T)[1].astype(np.int64)


# ---------------------------------------------------------------- locality (§6)
@dataclass(frozen=True, eq=False)
class SupportGrid:
    """A uniform grid over the support spheres of the bounded primitives (§6's "space
    partitioning scheme"): cell (i, j, k) covers lo + cell * [i, i+1) x [j, j+1) x [k, k+1),
    its id is i + dims[0] * (j + dims[1] * k), and start/index (CSR) list the primitives whose
    support sphere meets it. A point outside the grid or in an empty cell feels no bounded
    primitive, so the tracer pays only for the few near each vertex."""

    lo: np.ndarray
    cell: float
    dims: np.ndarray
    start: np.ndarray
    index: np.ndarray

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """int64 (N,): the cell id of each point, -1 outside the grid."""
        ijk = np.floor((np.asarray(points, dtype=np.float64) - self.lo) / self.cell)
        inside = np.all((ijk >= 0) & (ijk < self.dims), axis=1)
        ijk = np.where(inside[:, None], ijk, 0).astype(np.int64)
        ids = ijk[:, 0] + self.dims[0] * (ijk[:, 1] + self.dims[1] * ijk[:, 2])
        return np.where(inside, ids, -1)


MAX_CELLS_PER_AXIS = 64
CELL_PER_RADIUS = 0.5  # cell size over the median support radius
MAX_GRID_ENTRIES = 4_000_000


def support_grid(centre: np.ndarray, radius: np.ndarray, use: np.ndarray) -> SupportGrid:
    """The SupportGrid of the spheres (centre[m], radius[m]) with use[m] (finite radii only).
    The cell is half the median radius, at most MAX_CELLS_PER_AXIS cells per axis, and
    coarser if the lists would exceed MAX_GRID_ENTRIES entries."""
    chosen = np.nonzero(np.asarray(use, dtype=bool) & np.isfinite(radius) & (radius > 0))[0]
    if len(chosen) == 0:
        return SupportGrid(
            lo=np.zeros(3), cell=1.0, dims=np.ones(3, dtype=np.int64),
            start=np.zeros(2, dtype=np.int64), index=np.zeros(0, dtype=np.int64),
        )  # fmt: skip
    c = np.asarray(centre, dtype=np.float64)[chosen]
    r = np.asarray(radius, dtype=np.float64)[chosen]
    lo = (c - r[:, None]).min(axis=0)
    hi = (c + r[:, None]).max(axis=0)
    ext = float((hi - lo).max())
    cell = max(CELL_PER_RADIUS * float(np.median(r)), ext / MAX_CELLS_PER_AXIS, 1e-9)
    while True:
        dims = (np.floor((hi - lo) / cell) + 1).astype(np.int64)
        ids_list = []
        prim_list = []
        total = 0
        for m, cm, rm in zip(chosen, c, r, strict=True):
            i0 = np.floor((cm - rm - lo) / cell).astype(np.int64).clip(0, dims - 1)
            i1 = np.floor((cm + rm - lo) / cell).astype(np.int64).clip(0, dims - 1)
            gx, gy, gz = np.meshgrid(
                *(np.arange(i0[a], i1[a] + 1) for a in range(3)), indexing="ij"
            )
            ijk = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
            box_lo = lo + ijk * cell
            nearest = np.clip(cm, box_lo, box_lo + cell)  # closest point of each cell box
            keep = np.sum((nearest - cm) ** 2, axis=1) <= rm * rm
            ijk = ijk[keep]
            ids_list.append(ijk[:, 0] + dims[0] * (ijk[:, 1] + dims[1] * ijk[:, 2]))
            prim_list.append(np.full(len(ijk), m, dtype=np.int64))
            total += len(ijk)
        if total <= MAX_GRID_ENTRIES:
            break
        cell *= 2.0
    ids = np.concatenate(ids_list)
    prims = np.concatenate(prim_list)
    order = np.lexsort((prims, ids))
    ncell = int(dims.prod())
    start = np.zeros(ncell + 1, dtype=np.int64)
    np.cumsum(np.bincount(ids, minlength=ncell), out=start[1:])
    return SupportGrid(lo=lo, cell=cell, dims=dims, start=start, index=prims[order])
