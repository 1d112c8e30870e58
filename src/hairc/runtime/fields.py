"""The field of a style's primitives (§3.1, §3.3): their superposition, and the packed form the
numba tracer reads.

What each primitive kind is (its parameters, its local orientation and distance r, how far its
support reaches) is its registry entry in `ir.primitives`; the falloffs are `ir.falloffs`. Each
`ir.Primitive` is evaluated in its local frame (the inverse of its 4x4 local -> world transform)
and rotated back to world; a kind with `apex_at_centroid` (the volume wave) has its local origin
at the scalp centroid. The field a strand rooted in region k feels is the sum over the
primitives whose domain contains k (§3.1), and of the exclusive primitives of one name only the
one whose origin is nearest its root (`exclusive_owners`, §6).

`field_at` is the numpy reference (the entries' `local_field`); `pack_field` builds flat arrays
for the numba tracer (whose scalar twin of the entries' fields is trace._local_vector, with
trace.field_at_packed to evaluate it), including what makes locality cheap (§6): per region the
list of unbounded primitives in its domain, and a `SupportGrid` of the bounded ones, so each step
evaluates only the few primitives that can be non-zero there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from hairc import ir
from hairc.ir.falloffs import evaluate_falloff, factor_records, support_radius
from hairc.ir.primitives import N_PACKED
from hairc.runtime import csr, parallel

N_PARAMS = N_PACKED  # packed parameters per primitive


# ---------------------------------------------------------------- frames and support
def _local_frame(prim: ir.Primitive, centroid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, t): the local -> world linear part (3, 3) and origin (3,); a kind whose apex is the
    scalp centroid takes the centroid as its origin."""
    m = np.asarray(prim.transform, dtype=np.float64).reshape(4, 4)
    a = m[:3, :3].copy()
    t = m[:3, 3].copy()
    if prim.apex_at_centroid:
        t = np.asarray(centroid, dtype=np.float64).reshape(3).copy()
    return a, t


def _support_sphere(prim: ir.Primitive, a: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, float]:
    """World centre and radius of a sphere outside which the primitive is exactly 0."""
    radius = support_radius(prim.falloff)
    if prim.strength == 0.0:
        radius = 0.0
    if not math.isfinite(radius):
        return t, math.inf
    scale = float(np.linalg.norm(a, 2))  # 1 for a rigid transform
    return t, prim.support(radius) * scale


def primitive_support(prim: ir.Primitive, centroid: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius): a world sphere outside which the primitive is exactly 0 (radius
    inf: unbounded; 0: identically 0), for callers that evaluate only where it can act."""
    a, t = _local_frame(prim, np.asarray(centroid, dtype=np.float64))
    return _support_sphere(prim, a, t)


# ---------------------------------------------------------------- numpy reference
def primitive_field(prim: ir.Primitive, points: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """float64 (N, 3): one primitive's vector at world points (numpy reference)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    a, t = _local_frame(prim, np.asarray(centroid, dtype=np.float64))
    pl = (pts - t) @ np.linalg.inv(a).T
    orientation, r = prim.local_field(pl)
    magnitude = prim.strength * evaluate_falloff(prim.falloff, r)
    return (orientation * magnitude[:, None]) @ a.T


def field_at(
    primitives: Sequence[ir.Primitive],
    points: np.ndarray,
    centroid: np.ndarray,
    strand_regions: np.ndarray | None = None,
    region_names: Sequence[str] = (),
    owners: np.ndarray | None = None,
) -> np.ndarray:
    """float64 (N, 3): the superimposed field (§3) at world points.

    With `strand_regions` (N,) indices into `region_names`, point i feels only the primitives
    whose domain contains its region (§3.1); without, every primitive applies everywhere.
    With `owners` (N,) primitive indices, point i feels an exclusive primitive only when it
    is owners[i] (one exclusive group: `exclusive_owners`' column)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    total = np.zeros_like(pts)
    names = list(region_names)
    for m, prim in enumerate(primitives):
        vec = primitive_field(prim, pts, centroid)
        if strand_regions is not None:
            member = np.array([name in prim.domain for name in names], dtype=bool)
            vec = vec * member[np.asarray(strand_regions, dtype=np.int64)][:, None]
        if owners is not None and prim.exclusive:
            vec = vec * (np.asarray(owners) == m)[:, None]
        total += vec
    return total


# ---------------------------------------------------------------- packed form
@dataclass(frozen=True, eq=False)
class PackedField:
    """The primitives of a style as flat arrays for the numba kernels.

    kind int64 (M,) (the entries' `code`), strength float64 (M,), params float64 (M, 6) (the
    entries' `packed()`),
    frame float64 (M, 21): world -> local linear part (9, row-major), local origin (3),
    local -> world linear part (9); falloff factors as CSR: fo_start, fo_count int64 (M,),
    fo_code int64 (K,), fo_param float64 (K, 4); support spheres sphere_centre (M, 3) and
    sphere_radius (M,) (inf: unbounded); domain bool (M, R) over the style's regions; per
    region the CSR lists of its live primitives (region_offsets (R+1,), region_index) and of
    its live unbounded ones that are not exclusive (global_offsets, global_index: the tracer
    adds a strand's exclusive owners on their own); `grid`, the bounded ones by
    space; and group int64 (M,), the exclusive group of each primitive (one per name of
    exclusive primitives, in order of first appearance; -1: not exclusive)."""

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
    group: np.ndarray

    @property
    def count(self) -> int:
        return int(self.kind.shape[0])

    @property
    def groups(self) -> int:
        return int(self.group.max()) + 1 if self.group.size else 0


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
    group = np.full(m, -1, dtype=np.int64)
    group_of: dict[str, int] = {}
    centroid = np.asarray(centroid, dtype=np.float64).reshape(3)
    for i, prim in enumerate(primitives):
        if prim.exclusive:  # one group per field name: roller.0, roller.1, ... are "roller"
            group[i] = group_of.setdefault(exclusive_group(prim.name), len(group_of))
        kind[i] = prim.code
        strength[i] = float(prim.strength)
        params[i] = prim.packed_row()
        a, t = _local_frame(prim, centroid)
        frame[i, :9] = np.linalg.inv(a).reshape(9)
        frame[i, 9:12] = t
        frame[i, 12:] = a.reshape(9)
        factors = factor_records(prim.falloff)
        fo_start[i] = len(codes)
        fo_count[i] = len(factors)
        for code, fp in factors:
            codes.append(code)
            fparams.append(fp)
        sphere_centre[i], sphere_radius[i] = _support_sphere(prim, a, t)
        if sphere_radius[i] > 0.0:
            domain[i] = True if implicit else [name in prim.domain for name in names]
    region_offsets, region_index = _per_region(domain)
    # the tracer's per-region lists of unbounded primitives leave the exclusive ones out: it
    # adds each strand's owner of each exclusive group on its own (`exclusive_owners`)
    free = np.isinf(sphere_radius) & (group < 0)
    global_offsets, global_index = _per_region(domain & free[:, None])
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
        group=group,
    )


# ---------------------------------------------------------------- exclusive primitives (§6)
@njit(**parallel.KERNEL)
def _nearest_members(lo, hi, roots, regions, origins, domain, member_start, members, out):
    for i in range(lo, hi):
        g = regions[i]
        for k in range(member_start.shape[0] - 1):
            best = -1
            best_d = np.inf
            for q in range(member_start[k], member_start[k + 1]):
                m = members[q]
                if not domain[m, g]:
                    continue
                dx = roots[i, 0] - origins[m, 0]
                dy = roots[i, 1] - origins[m, 1]
                dz = roots[i, 2] - origins[m, 2]
                d = dx * dx + dy * dy + dz * dz
                if d < best_d:  # ties: the first in primitive order
                    best_d = d
                    best = m
            out[i, k] = best


def exclusive_group(name: str) -> str:
    """The exclusive group of a primitive: its name without the repeat indices, so the copies
    of one field declaration compete (`roller.3` is `roller`; a component used in a repeat,
    `set.4.coil`, is `set.coil`; `ponytail.pull` is itself)."""
    return ".".join(part for part in name.split(".") if not part.isdigit())


def exclusive_owners(packed: PackedField, roots: np.ndarray, regions: np.ndarray) -> np.ndarray:
    """int64 (N, max(G, 1)): for each root and exclusive group, the one primitive of the group
    the strand feels: the nearest by its local origin among those whose domain holds the
    strand's region (-1: none does). Exact, O(N x members)."""
    pts = np.ascontiguousarray(roots, dtype=np.float64).reshape(-1, 3)
    g = packed.groups
    out = np.full((pts.shape[0], max(g, 1)), -1, dtype=np.int64)
    if g == 0 or pts.shape[0] == 0:
        return out
    order = np.argsort(packed.group, kind="stable")
    order = order[packed.group[order] >= 0]
    start = csr.starts(packed.group[order], g)
    origins = np.ascontiguousarray(packed.frame[:, 9:12])
    parallel.over(
        len(pts), _nearest_members, pts, np.ascontiguousarray(regions, dtype=np.int64), origins,
        packed.domain, start, order.astype(np.int64), out, grain=256,
    )  # fmt: skip
    return out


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
    start = csr.starts(ids, int(dims.prod()))
    return SupportGrid(lo=lo, cell=cell, dims=dims, start=start, index=prims[order])
