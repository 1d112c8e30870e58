"""Vector-field primitives (§3.1, §3.3): orientation x strength x falloff(r) in a local frame.

Each `ir.Primitive` is evaluated in its local frame (the inverse of its 4x4 local -> world
transform) and rotated back to world. Local conventions (segments on the local z axis, centred):

- uniform:          orientation = `direction`; r = |p|.
- point_charge:     orientation = p / |p| (away from the charge for strength > 0); r = |p|.
- line_charge:      orientation = (p - q) / |p - q|, q the nearest point of the segment; r = |p - q|.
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

`field_at` is the numpy reference; `pack_field` builds flat arrays for the numba tracer, and
`strand_candidates` the per-strand candidate lists that make locality cheap (§6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from hairc.compiler import ir
from hairc.runtime.falloff import (
    evaluate_falloff,
    falloff_product,
    flatten_falloff,
    support_radius,
)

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
UNIFORM, POINT, LINE, ELLIPSOID, LINEAR_CURRENT, ARC_CURRENT, COMB, WAVE = range(8)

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
    """Four float64 parameters per kind, as the kernels read them."""
    p = np.zeros(4, dtype=np.float64)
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
        p[:] = float(prim.param("radius")), float(prim.param("sweep")), twist, 0.0
    elif kind == "wave":
        p[:] = (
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
        radius, sweep, twist = par[0], par[1], par[2]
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
        o = math.cos(twist) * circ + math.sin(twist) * tangent
        o[n == 0.0] = 0.0
        return o, np.linalg.norm(d, axis=1)
    if kind == "wave":
        wx, wy, period, phase = par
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

    kind int64 (M,), strength float64 (M,), params float64 (M, 4) (see `_kind_params`),
    frame float64 (M, 21): world -> local linear part (9, row-major), local origin (3),
    local -> world linear part (9); falloff factors as CSR: fo_start, fo_count int64 (M,),
    fo_code int64 (K,), fo_param float64 (K, 4); support spheres sphere_centre (M, 3) and
    sphere_radius (M,) (inf: unbounded); domain bool (M, R) over the style's regions, and per
    region the CSR list of live primitives (region_offsets (R+1,), region_index)."""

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
    params = np.zeros((m, 4), dtype=np.float64)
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
    region_offsets = np.zeros(len(names) + 1, dtype=np.int64)
    region_offsets[1:] = np.cumsum(domain.sum(axis=0))
    region_index = np.nonzero(domain.T)[1].astype(np.int64)  # region-major, primitive order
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
    )


# ---------------------------------------------------------------- numba kernels
@njit(cache=True, inline="always")
def _circulation(
    ux: float, uy: float, uz: float, tx: float, ty: float, tz: float, ct: float, st: float
) -> tuple[float, float, float]:
    """cos(twist) * unit(t x u) + sin(twist) * t; zero where t x u vanishes."""
    cx = ty * uz - tz * uy
    cy = tz * ux - tx * uz
    cz = tx * uy - ty * ux
    n = math.sqrt(cx * cx + cy * cy + cz * cz)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    return ct * cx / n + st * tx, ct * cy / n + st * ty, ct * cz / n + st * tz


@njit(cache=True)
def primitive_vector(
    m: int,
    px: float,
    py: float,
    pz: float,
    kind: np.ndarray,
    strength: np.ndarray,
    params: np.ndarray,
    frame: np.ndarray,
    fo_start: np.ndarray,
    fo_count: np.ndarray,
    fo_code: np.ndarray,
    fo_param: np.ndarray,
) -> tuple[float, float, float]:
    """Primitive m's world vector at world point p (the scalar twin of `primitive_field`)."""
    f = frame[m]
    dx = px - f[9]
    dy = py - f[10]
    dz = pz - f[11]
    x = f[0] * dx + f[1] * dy + f[2] * dz
    y = f[3] * dx + f[4] * dy + f[5] * dz
    z = f[6] * dx + f[7] * dy + f[8] * dz
    k = kind[m]
    par = params[m]
    ox = 0.0
    oy = 0.0
    oz = 0.0
    gain = 1.0
    if k == UNIFORM:
        ox, oy, oz = par[0], par[1], par[2]
        r = math.sqrt(x * x + y * y + z * z)
    elif k == POINT or k == WAVE:
        r = math.sqrt(x * x + y * y + z * z)
        if k == WAVE:
            theta_y = math.atan2(y, z)
            if z <= 0.0 or abs(math.atan2(x, z)) > par[0] or abs(theta_y) > par[1]:
                return 0.0, 0.0, 0.0
            gain = math.sin(2.0 * math.pi * theta_y / par[2] + par[3])
        if r == 0.0:
            return 0.0, 0.0, 0.0
        ox, oy, oz = x / r, y / r, z / r
    elif k == LINE or k == COMB or k == LINEAR_CURRENT:
        h = par[0]
        qz = z
        if qz > h:
            qz = h
        elif qz < -h:
            qz = -h
        ex = x
        ey = y
        ez = z - qz
        r = math.sqrt(ex * ex + ey * ey + ez * ez)
        if k == COMB:
            oz = 1.0
        elif k == LINE:
            if r == 0.0:
                return 0.0, 0.0, 0.0
            ox, oy, oz = ex / r, ey / r, ez / r
        else:
            ox, oy, oz = _circulation(x, y, 0.0, 0.0, 0.0, 1.0, par[1], par[2])
            if ox == 0.0 and oy == 0.0 and oz == 0.0:
                return 0.0, 0.0, 0.0
    elif k == ELLIPSOID:
        gx = x * par[0]
        gy = y * par[1]
        gz = z * par[2]
        s = x * gx + y * gy + z * gz
        r = math.sqrt(s) if s > 0.0 else 0.0
        n = math.sqrt(gx * gx + gy * gy + gz * gz)
        if n == 0.0:
            return 0.0, 0.0, 0.0
        ox, oy, oz = gx / n, gy / n, gz / n
    else:  # ARC_CURRENT
        radius = par[0]
        sweep = par[1]
        phi = math.atan2(y, x)
        if phi < 0.0:
            phi += 2.0 * math.pi
        if phi > sweep:
            c = math.cos(sweep)
            s = math.sin(sweep)
            d0 = (x - radius) ** 2 + y * y + z * z
            d1 = (x - radius * c) ** 2 + (y - radius * s) ** 2 + z * z
            phi = sweep if d1 < d0 else 0.0
        c = math.cos(phi)
        s = math.sin(phi)
        ex = x - radius * c
        ey = y - radius * s
        ez = z
        r = math.sqrt(ex * ex + ey * ey + ez * ez)
        ox, oy, oz = _circulation(ex, ey, ez, -s, c, 0.0, math.cos(par[2]), math.sin(par[2]))
        if ox == 0.0 and oy == 0.0 and oz == 0.0:
            return 0.0, 0.0, 0.0
    mag = strength[m] * gain * falloff_product(fo_start[m], fo_count[m], fo_code, fo_param, r)
    if mag == 0.0:
        return 0.0, 0.0, 0.0
    ox *= mag
    oy *= mag
    oz *= mag
    return (
        f[12] * ox + f[13] * oy + f[14] * oz,
        f[15] * ox + f[16] * oy + f[17] * oz,
        f[18] * ox + f[19] * oy + f[20] * oz,
    )


@njit(cache=True, parallel=True)
def _field_at_packed(
    points: np.ndarray,
    regions: np.ndarray,
    region_offsets: np.ndarray,
    region_index: np.ndarray,
    kind: np.ndarray,
    strength: np.ndarray,
    params: np.ndarray,
    frame: np.ndarray,
    fo_start: np.ndarray,
    fo_count: np.ndarray,
    fo_code: np.ndarray,
    fo_param: np.ndarray,
) -> np.ndarray:
    n = points.shape[0]
    out = np.zeros((n, 3), dtype=np.float64)
    for i in prange(n):
        k = regions[i]
        for j in range(region_offsets[k], region_offsets[k + 1]):
            fx, fy, fz = primitive_vector(
                region_index[j], points[i, 0], points[i, 1], points[i, 2],
                kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
            )  # fmt: skip
            out[i, 0] += fx
            out[i, 1] += fy
            out[i, 2] += fz
    return out


def field_at_packed(
    packed: PackedField, points: np.ndarray, regions: np.ndarray | None = None
) -> np.ndarray:
    """float64 (N, 3): the packed field evaluated by the tracer's numba code (all live
    primitives of each point's region; region 0 when `regions` is None)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if regions is None:
        regions = np.zeros(len(pts), dtype=np.int64)
    p = packed
    return _field_at_packed(
        pts, np.ascontiguousarray(regions, dtype=np.int64), p.region_offsets, p.region_index,
        p.kind, p.strength, p.params, p.frame, p.fo_start, p.fo_count, p.fo_code, p.fo_param,
    )  # fmt: skip


@njit(cache=True, parallel=True)
def _candidates(
    roots: np.ndarray,
    reach: np.ndarray,
    regions: np.ndarray,
    region_offsets: np.ndarray,
    region_index: np.ndarray,
    sphere_centre: np.ndarray,
    sphere_radius: np.ndarray,
    offsets: np.ndarray,
    index: np.ndarray,
    fill: bool,
) -> None:
    for i in prange(roots.shape[0]):
        k = regions[i]
        out = offsets[i] if fill else 0
        for j in range(region_offsets[k], region_offsets[k + 1]):
            m = region_index[j]
            rad = sphere_radius[m]
            if not math.isinf(rad):
                dx = roots[i, 0] - sphere_centre[m, 0]
                dy = roots[i, 1] - sphere_centre[m, 1]
                dz = roots[i, 2] - sphere_centre[m, 2]
                lim = rad + reach[i]
                if dx * dx + dy * dy + dz * dz >= lim * lim:
                    continue
            if fill:
                index[out] = m
            out += 1
        if not fill:
            offsets[i + 1] = out


def strand_candidates(
    packed: PackedField, roots: np.ndarray, reach: np.ndarray, regions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CSR (offsets int64 (N+1,), index int64) of the primitives that can act on each strand:
    its region is in their domain and the ball of radius `reach` about its root meets their
    support sphere. Costs O(primitives per region) cheap tests per strand."""
    roots = np.ascontiguousarray(roots, dtype=np.float64)
    reach = np.ascontiguousarray(reach, dtype=np.float64) + 1e-9
    regions = np.ascontiguousarray(regions, dtype=np.int64)
    n = roots.shape[0]
    counts = np.zeros(n + 1, dtype=np.int64)
    p = packed
    args = (p.region_offsets, p.region_index, p.sphere_centre, p.sphere_radius)
    _candidates(roots, reach, regions, *args, counts, np.zeros(0, dtype=np.int64), False)
    offsets = np.cumsum(counts)
    index = np.empty(int(offsets[-1]), dtype=np.int64)
    _candidates(roots, reach, regions, *args, offsets, index, True)
    return offsets, index
