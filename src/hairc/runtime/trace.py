"""Vector tracing (§3.2) with pliability (§3.4) and hair-scalp collision.

From each root the strand steps along its growth direction until it reaches its length:

    dir = normalise(pliability * F + (1 - pliability) * T)

F the summed field of the primitives whose domain holds the strand's region, of the exclusive
primitives of one name only the strand's own (the nearest to its root,
fields.exclusive_owners) (not normalised: a weak field bends less), T the unit tangent of the
strand's original sweep at the current arc length (the root normal for the default straight
sweep). A zero `dir` keeps the previous one.

Steps are fixed, or adaptive: a trial step of size h is evaluated and h shrinks until the
direction turns by at most `tolerance` radians across it (and grows again after easy steps),
within [min_size, max_size]; the direction at the accepted end point is reused for the next step.
The integrator is the style's: `euler` steps along the direction at the step's start, as in
§3.4; `midpoint` evaluates the direction half a step ahead and takes the whole step along it
(second order: a tight curl keeps its radius instead of spiralling outwards by about pi h / r
per turn, at two field evaluations a step). The last step is shortened so that the arc length
equals the target. After each step a vertex inside the head is pushed out along its ray in the
spherical depth map (§3.2), then slid along the chord from the previous vertex so that the
segment keeps its step length (a strand pressed onto the scalp lies along it instead of piling up
on one spot); on a concave part of the head the second push may still shorten the segment, and
past a silhouette (an ear) it may lengthen it: a pushed segment counts its true length. No
segment is shorter than _MIN_SEGMENT: a strand pressed onto the head so that it cannot move on
ends there.

Locality (§6): a step evaluates the unbounded primitives in the domain of the strand's region,
and of the bounded ones (finite support, see ir.falloffs.support_radius) only those in the
`SupportGrid` cell of the current vertex whose domain holds the region and whose support sphere
contains the vertex. The test is exact (a skipped primitive is exactly 0 there), and a strand
pays for the primitives near it only: 273 exclusive rollers cost about what one does.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np
from numba import njit

from hairc import ir
from hairc.errors import BudgetError
from hairc.ir.falloffs import IP_MAX_VALUE, IP_MIN_DISTANCE
from hairc.runtime import parallel
from hairc.runtime.collision import depth_bound, push_out_point
from hairc.runtime.fields import PackedField, exclusive_owners, pack_field
from hairc.runtime.kernel_ops import ENTRY, HELPER, NO_NRT, as_int, max2, min2
from hairc.runtime.pages import fresh_array
from hairc.runtime.strands import Strands
from hairc.runtime.sweeps import PackedSweep

_TRIALS = 12  # adaptive: most step-size reductions per step
_SLIDES = 6  # collision: most slide-and-push passes that restore a pushed step's length
# No segment is shorter: a strand whose next step would be (a sliver left over from its length,
# or a step pressed back onto its last vertex by the collision) ends where it is, instead of
# writing zero-length segments up to max_steps.
_MIN_SEGMENT = 1e-7  # metres


# The kernel branches are selected by the registry entries' codes (ir.primitives, ir.falloffs),
# read here as compile-time constants. The kernels inline collision.push_out_point; the cache
# (jit.KernelCacheLocator) recompiles them when that module, or any other they import, changes.
_UNIFORM = ir.PRIMITIVES["uniform_field"].code
_POINT = ir.PRIMITIVES["point_charge"].code
_LINE = ir.PRIMITIVES["line_charge"].code
_ELLIPSOID = ir.PRIMITIVES["ellipsoid_charge"].code
_LINEAR_CURRENT = ir.PRIMITIVES["linear_current"].code
_ARC_CURRENT = ir.PRIMITIVES["arc_current"].code
_COMB = ir.PRIMITIVES["comb"].code
_WAVE = ir.PRIMITIVES["volume_wave"].code
_GATHER = ir.PRIMITIVES["gather"].code
_PLAIT = ir.PRIMITIVES["plait"].code
_FO_CONSTANT = ir.FALLOFFS["constant"].code
_FO_INVERSE_POWER = ir.FALLOFFS["inverse_power"].code
_FO_SMOOTH = ir.FALLOFFS["smooth"].code
_FO_EXPONENTIAL = ir.FALLOFFS["exponential"].code
_IP_MIN_DISTANCE = IP_MIN_DISTANCE
_IP_MAX_VALUE = IP_MAX_VALUE


class DepthMapLike(Protocol):
    """What the tracer reads of runtime.collision.SphericalDepthMap: `centre` (3,) and
    `depth` float32 (res, 2 res): row i at polar (i + 0.5) pi / res, column j at azimuth
    -pi + (j + 0.5) pi / res (azimuth = atan2(d.x, d.z), polar = acos(d.y / |d|))."""

    centre: np.ndarray
    depth: np.ndarray


class TraceResult(NamedTuple):
    """The traced strands and `kept` int64 (N',): the input root indices they come from
    (roots with length <= 0 are dropped, and roots pressed onto the head so that not one step
    grows), so strands.region == region[kept]."""

    strands: Strands
    kept: np.ndarray


# ---------------------------------------------------------------- falloffs and primitives (scalar)
# The tracer's helpers are kernels of their own that LLVM inlines into their callers
# (`forceinline`: LLVM's alwaysinline), not numba (`inline="always"` types and lowers the
# helper's body again inside every caller: the tracer then compiled in 12.7 s, now 7.2 s, on
# a first run). As ordinary calls, left to LLVM's judgement, they traced 1.4-1.7x slower.
@njit(**ENTRY, **NO_NRT, forceinline=True)
def falloff_factor(code: int, p0: float, p1: float, p2: float, p3: float, r: float) -> float:
    """One factor record at r (the scalar twin of `evaluate_falloff`)."""
    if code == _FO_CONSTANT:
        return p0
    if code == _FO_INVERSE_POWER:
        d = r - p1
        if d < _IP_MIN_DISTANCE:
            d = _IP_MIN_DISTANCE
        power = d ** (-p2)
        if power > _IP_MAX_VALUE:
            power = _IP_MAX_VALUE
        return p0 * power
    if code == _FO_SMOOTH:
        if r <= p2:
            return p0
        if r >= p3:
            return p1
        return 0.5 * (p0 + p1) + 0.5 * (p0 - p1) * math.cos((r - p2) / (p3 - p2) * math.pi)
    scale = p1 if p1 > 1e-300 else 1e-300
    return p0 * math.exp(-r / scale)


@njit(**HELPER, forceinline=True)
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


@njit(**HELPER, forceinline=True)
def _local_vector(
    k: int,
    x: float,
    y: float,
    z: float,
    p0: float,
    p1: float,
    p2: float,
    p3: float,
    p4: float,
    p5: float,
) -> tuple[float, float, float, float]:
    """(orientation times any angular gain, r) of kind k at local point (x, y, z) with its six
    packed parameters: the scalar twin of fields._local_field. Scalars only: array arguments
    to inlined helpers cost reference counting on every call."""
    if k == _UNIFORM:
        return p0, p1, p2, math.sqrt(x * x + y * y + z * z)
    if k in (_POINT, _WAVE):
        r = math.sqrt(x * x + y * y + z * z)
        if r == 0.0:
            return 0.0, 0.0, 0.0, r
        gain = 1.0 / r
        if k == _WAVE:
            theta_y = math.atan2(y, z)
            if z <= 0.0 or abs(math.atan2(x, z)) > p0 or abs(theta_y) > p1:
                return 0.0, 0.0, 0.0, r
            gain *= math.sin(2.0 * math.pi * theta_y / p2 + p3)
        return x * gain, y * gain, z * gain, r
    if k in (_LINE, _COMB, _LINEAR_CURRENT):
        ez = z - min2(max2(z, -p0), p0)  # offset from the nearest point of the segment
        r = math.sqrt(x * x + y * y + ez * ez)
        if k == _COMB:
            return 0.0, 0.0, 1.0, r
        if k == _LINE:
            if r == 0.0:
                return 0.0, 0.0, 0.0, r
            return x / r, y / r, ez / r, r
        ox, oy, oz = _circulation(x, y, 0.0, 0.0, 0.0, 1.0, p1, p2)
        return ox, oy, oz, r
    if k == _PLAIT:  # width p0, reach p1, amplitude p2, angular frequency p3, phase p4
        if z < 0.0:  # on the way to the tie: towards the point `reach` past it
            ox, oy, oz = -x, -y, p1 - z
            n = math.sqrt(ox * ox + oy * oy + oz * oz)
            return ox / n, oy / n, oz / n, math.sqrt(x * x + y * y + z * z)
        ramp = math.pi / p3
        s = min2(max2(z / ramp, 0.0), 1.0)
        ds = 1.0 / ramp if 0.0 < z < ramp else 0.0
        t = p3 * z + p4
        st, ct, s2, c2 = math.sin(t), math.cos(t), math.sin(2.0 * t), math.cos(2.0 * t)
        dx = x - p2 * s * st
        dy = y - 0.5 * p2 * s * s2
        tx = p2 * (ds * st + s * p3 * ct)
        ty = 0.5 * p2 * (ds * s2 + 2.0 * s * p3 * c2)
        d = math.sqrt(dx * dx + dy * dy)
        pull = (d - p0) / d if d > p0 else 0.0
        ox, oy, oz = -dx * pull + p1 * tx, -dy * pull + p1 * ty, p1
        n = math.sqrt(ox * ox + oy * oy + oz * oz)
        return ox / n, oy / n, oz / n, math.sqrt(x * x + y * y + z * z)
    if k == _GATHER:  # radius p0, reach p1
        rho = math.sqrt(x * x + y * y)
        pull = (rho - p0) / rho if rho > p0 else 0.0
        ox, oy, oz = -x * pull, -y * pull, p1
        n = math.sqrt(ox * ox + oy * oy + oz * oz)
        return ox / n, oy / n, oz / n, math.sqrt(x * x + y * y + z * z)
    if k == _ELLIPSOID:
        gx = x * p0
        gy = y * p1
        gz = z * p2
        s = x * gx + y * gy + z * gz
        r = math.sqrt(s) if s > 0.0 else 0.0
        n = math.sqrt(gx * gx + gy * gy + gz * gz)
        if n == 0.0:
            return 0.0, 0.0, 0.0, r
        return gx / n, gy / n, gz / n, r
    # _ARC_CURRENT: radius p0, sweep p1, cos/sin of the twist p2, p3, cos/sin of the sweep p4, p5
    phi = math.atan2(y, x)
    if phi < 0.0:
        phi += 2.0 * math.pi
    if phi > p1:  # beyond the arc: its nearer end
        d0 = (x - p0) ** 2 + y * y
        d1 = (x - p0 * p4) ** 2 + (y - p0 * p5) ** 2
        if d1 < d0:
            c, s = p4, p5
        else:
            c, s = 1.0, 0.0
    else:
        rho = math.sqrt(x * x + y * y)
        if rho > 0.0:
            c, s = x / rho, y / rho
        else:
            c, s = 1.0, 0.0
    ex = x - p0 * c
    ey = y - p0 * s
    r = math.sqrt(ex * ex + ey * ey + z * z)
    ox, oy, oz = _circulation(ex, ey, z, -s, c, 0.0, p2, p3)
    return ox, oy, oz, r


@njit(**HELPER, forceinline=True)
def _primitive_at(
    m, qx, qy, qz, kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param
):  # fmt: skip
    """World vector of primitive m at q: its local orientation (in the frame's inverse)
    times strength times its falloff factors, rotated back to world (§3.1)."""
    dx = qx - frame[m, 9]
    dy = qy - frame[m, 10]
    dz = qz - frame[m, 11]
    x = frame[m, 0] * dx + frame[m, 1] * dy + frame[m, 2] * dz
    y = frame[m, 3] * dx + frame[m, 4] * dy + frame[m, 5] * dz
    z = frame[m, 6] * dx + frame[m, 7] * dy + frame[m, 8] * dz
    ox, oy, oz, r = _local_vector(
        kind[m], x, y, z,
        params[m, 0], params[m, 1], params[m, 2], params[m, 3], params[m, 4], params[m, 5],
    )  # fmt: skip
    if ox == 0.0 and oy == 0.0 and oz == 0.0:
        return 0.0, 0.0, 0.0
    mag = strength[m]
    for f in range(fo_start[m], fo_start[m] + fo_count[m]):
        mag *= falloff_factor(
            fo_code[f], fo_param[f, 0], fo_param[f, 1], fo_param[f, 2], fo_param[f, 3], r
        )
    return (
        mag * (frame[m, 12] * ox + frame[m, 13] * oy + frame[m, 14] * oz),
        mag * (frame[m, 15] * ox + frame[m, 16] * oy + frame[m, 17] * oz),
        mag * (frame[m, 18] * ox + frame[m, 19] * oy + frame[m, 20] * oz),
    )


@njit(**parallel.KERNEL)
def _field_at_packed(
    lo: int,
    hi: int,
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
    out: np.ndarray,
) -> None:
    for i in range(lo, hi):
        g = regions[i]
        qx, qy, qz = points[i, 0], points[i, 1], points[i, 2]
        for j in range(region_offsets[g], region_offsets[g + 1]):
            m = region_index[j]
            vx, vy, vz = _primitive_at(
                m, qx, qy, qz, kind, strength, params, frame, fo_start, fo_count, fo_code,
                fo_param,
            )  # fmt: skip
            out[i, 0] += vx
            out[i, 1] += vy
            out[i, 2] += vz


def field_at_packed(
    packed: PackedField, points: np.ndarray, regions: np.ndarray | None = None
) -> np.ndarray:
    """float64 (N, 3): the packed field evaluated by the tracer's numba code (all live
    primitives of each point's region; region 0 when `regions` is None)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if regions is None:
        regions = np.zeros(len(pts), dtype=np.int64)
    p = packed
    out = np.zeros((pts.shape[0], 3), dtype=np.float64)
    parallel.over(
        pts.shape[0], _field_at_packed, pts, np.ascontiguousarray(regions, dtype=np.int64),
        p.region_offsets, p.region_index, p.kind, p.strength, p.params, p.frame, p.fo_start,
        p.fo_count, p.fo_code, p.fo_param, out, grain=256,
    )  # fmt: skip
    return out


# ---------------------------------------------------------------- kernel helpers
@njit(**HELPER)
def _slide(
    px: float,
    py: float,
    pz: float,
    ox: float,
    oy: float,
    oz: float,
    dx: float,
    dy: float,
    dz: float,
    h: float,
    centre: np.ndarray,
    depth: np.ndarray,
    bound: np.ndarray,
    margin: float,
    outside: float,
) -> tuple[float, float, float]:
    """A step from p was pushed out to o: slide o along the surface, in the plane of the centre,
    p and o, to the point at distance h from p (circle-circle intersection with the local
    surface radius, refined by pushing again where the depth varies)."""
    ax, ay, az = px - centre[0], py - centre[1], pz - centre[2]
    ra = math.sqrt(ax * ax + ay * ay + az * az)
    if ra <= 0.0:
        return ox, oy, oz
    ax, ay, az = ax / ra, ay / ra, az / ra
    for _ in range(_SLIDES):
        bx, by, bz = ox - centre[0], oy - centre[1], oz - centre[2]
        rs = math.sqrt(bx * bx + by * by + bz * bz)
        dot = bx * ax + by * ay + bz * az
        wx, wy, wz = bx - dot * ax, by - dot * ay, bz - dot * az
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        if wn <= 1e-9 * rs:  # pushed straight back: slide where the growth direction leans
            dot = dx * ax + dy * ay + dz * az
            wx, wy, wz = dx - dot * ax, dy - dot * ay, dz - dot * az
            wn = math.sqrt(wx * wx + wy * wy + wz * wz)
            if wn <= 1e-12:
                return ox, oy, oz
        c = (ra * ra + rs * rs - h * h) / (2.0 * ra * rs)
        if c > 1.0:
            c = 1.0
        elif c < -1.0:
            c = -1.0
        sn = math.sqrt(1.0 - c * c)
        qx = centre[0] + rs * (c * ax + sn * wx / wn)
        qy = centre[1] + rs * (c * ay + sn * wy / wn)
        qz = centre[2] + rs * (c * az + sn * wz / wn)
        nx, ny, nz = push_out_point(qx, qy, qz, centre, depth, bound, margin, outside)
        if nx == qx and ny == qy and nz == qz:
            return qx, qy, qz
        ox, oy, oz = nx, ny, nz
    return ox, oy, oz


@njit(**HELPER, forceinline=True)
def _sweep_tangent(
    s: float, a: int, b: int, k: int, arc: np.ndarray, tan: np.ndarray, pts: np.ndarray
) -> tuple[float, float, float, int]:
    """§3.4: the control tangents of curve points[a:b] linearly interpolated at arc length s;
    k is the segment cursor (returned updated)."""
    while k < b - 2 and arc[k + 1] <= s:
        k += 1
    while k > a and arc[k] > s:
        k -= 1
    w = (s - arc[k]) / (arc[k + 1] - arc[k])
    if w < 0.0:
        w = 0.0
    elif w > 1.0:
        w = 1.0
    tx = (1.0 - w) * tan[k, 0] + w * tan[k + 1, 0]
    ty = (1.0 - w) * tan[k, 1] + w * tan[k + 1, 1]
    tz = (1.0 - w) * tan[k, 2] + w * tan[k + 1, 2]
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    if n > 1e-12:
        return tx / n, ty / n, tz / n, k
    tx = pts[k + 1, 0] - pts[k, 0]
    ty = pts[k + 1, 1] - pts[k, 1]
    tz = pts[k + 1, 2] - pts[k, 2]
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    return tx / n, ty / n, tz / n, k


@njit(**HELPER, forceinline=True)
def _trial(px, py, pz, dx, dy, dz, s, h, midpoint):
    """Where a step of h from p along d is evaluated next: (q, its arc length, the phase): its
    middle (phase 3) with the midpoint integrator, else its end (phase 1)."""
    if midpoint:
        return px + 0.5 * h * dx, py + 0.5 * h * dy, pz + 0.5 * h * dz, s + 0.5 * h, 3
    return px + h * dx, py + h * dy, pz + h * dz, s + h, 1


@njit(**HELPER)
def _trace_one(
    i, write, base, points, roots, normals, lengths, regions,
    adaptive, h_fixed, tol, h_min, h_max, max_steps, pliability, midpoint,
    kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param, constant, constant_vec,
    sphere_centre, sphere_radius, domain, glo_off, glo_idx, g_lo, g_cell, g_dims, g_start, g_idx,
    group, owner,
    collide, centre, depth, bound, margin, outside,
    sweep_on, strand_curve, c_off, c_arc, c_tan, c_pts,
):  # fmt: skip
    """Trace strand i; write its vertices from points[base] when `write`; return the number
    of steps taken. The growth direction is evaluated at one place in the loop; `phase` says
    what for: 0 the root, 1 a trial end point, 2 a vertex pushed out of the head, 3 the middle
    of a step (`midpoint`: the step then follows the direction there, second-order); 4 marks an
    adaptive step's end point its step control took, tested against the head next."""
    rx, ry, rz = roots[i, 0], roots[i, 1], roots[i, 2]
    nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
    length = lengths[i]
    g = regions[i]
    n_global = glo_off[g + 1] - glo_off[g]  # the region's unbounded, non-exclusive ones
    n_groups = owner.shape[1]
    ca = 0
    cb = 0
    if sweep_on:
        c = strand_curve[i]
        ca = c_off[c]
        cb = c_off[c + 1]
    ck = ca
    if write:
        points[base, 0] = rx
        points[base, 1] = ry
        points[base, 2] = rz
    n_fixed = 0
    if not adaptive:
        n_fixed = max2(as_int(math.ceil(length / h_fixed - 1e-9)), 1)
    px, py, pz = rx, ry, rz
    dx, dy, dz = nx, ny, nz
    qx, qy, qz = rx, ry, rz
    s = 0.0
    s_q = 0.0
    h = 0.0
    h_next = h_max
    steps = 0
    trial = 0
    phase = 0
    ex, ey, ez = nx, ny, nz
    while True:
        evaluate = True
        if collide and (phase == 4 or (phase == 1 and not adaptive)):
            # a step's end point tested against the head: a fixed step's before its direction
            # is evaluated, an adaptive one's once its step control took it (phase 4, the
            # direction there evaluated). One pushed out slides on and takes the direction
            # where it lands: the direction where it was pushed from is never used
            ox, oy, oz = push_out_point(qx, qy, qz, centre, depth, bound, margin, outside)
            if ox != qx or oy != qy or oz != qz:
                qx, qy, qz = _slide(
                    px, py, pz, ox, oy, oz, dx, dy, dz, h, centre, depth, bound, margin, outside
                )
                phase = 2  # the pushed vertex: its own direction, below
            elif phase == 4:
                phase = 1
                evaluate = False  # its direction is the one evaluated there
        if evaluate:
            # ---- the growth direction at q (arc length s_q), §3.4 ----------------------
            n_cell = 0
            cell = 0
            ix = math.floor((qx - g_lo[0]) / g_cell)
            iy = math.floor((qy - g_lo[1]) / g_cell)
            iz = math.floor((qz - g_lo[2]) / g_cell)
            if 0 <= ix < g_dims[0] and 0 <= iy < g_dims[1] and 0 <= iz < g_dims[2]:
                cell = as_int(ix) + g_dims[0] * (as_int(iy) + g_dims[1] * as_int(iz))
                n_cell = g_start[cell + 1] - g_start[cell]
            fx = 0.0
            fy = 0.0
            fz = 0.0
            # the region's unbounded primitives, the bounded ones of q's cell, then the strand's
            # owner of each exclusive group: the exclusive ones are in neither list, so 273
            # rollers cost what one does (§6)
            for j in range(n_global + n_cell + n_groups):
                if j < n_global:
                    m = glo_idx[glo_off[g] + j]
                else:
                    if j < n_global + n_cell:
                        m = g_idx[g_start[cell] + j - n_global]
                        if group[m] >= 0 or not domain[m, g]:
                            continue
                    else:
                        m = owner[i, j - n_global - n_cell]
                        if m < 0:
                            continue
                    rad = sphere_radius[m]
                    ex = qx - sphere_centre[m, 0]
                    ey = qy - sphere_centre[m, 1]
                    ez = qz - sphere_centre[m, 2]
                    if not math.isinf(rad) and ex * ex + ey * ey + ez * ez >= rad * rad:
                        continue  # outside its support sphere the primitive is exactly 0
                if constant[m]:  # the same vector everywhere (`constant_vectors`)
                    vx, vy, vz = constant_vec[m, 0], constant_vec[m, 1], constant_vec[m, 2]
                else:
                    vx, vy, vz = _primitive_at(
                        m, qx, qy, qz, kind, strength, params, frame, fo_start, fo_count,
                        fo_code, fo_param,
                    )  # fmt: skip
                fx += vx
                fy += vy
                fz += vz
            if sweep_on:
                tx, ty, tz, ck = _sweep_tangent(s_q, ca, cb, ck, c_arc, c_tan, c_pts)
            else:
                tx, ty, tz = nx, ny, nz
            ex = pliability * fx + (1.0 - pliability) * tx
            ey = pliability * fy + (1.0 - pliability) * ty
            ez = pliability * fz + (1.0 - pliability) * tz
            en = math.sqrt(ex * ex + ey * ey + ez * ez)
            if en > 1e-300:
                ex, ey, ez = ex / en, ey / en, ez / en
            elif phase == 0:
                ex, ey, ez = tx, ty, tz
            else:
                ex, ey, ez = dx, dy, dz  # no direction here: keep the previous one
            # ---- what it was evaluated for ---------------------------------------------
            if phase == 3:  # the middle of the step: take the whole step along its direction
                qx, qy, qz = px + h * ex, py + h * ey, pz + h * ez
                s_q = s + h
                phase = 1
                continue
            if phase == 1 and adaptive:
                cosang = dx * ex + dy * ey + dz * ez
                cosang = min2(max2(cosang, -1.0), 1.0)
                ang = math.acos(cosang)
                if ang > tol and h > h_min and trial < _TRIALS - 1:
                    h = max2(h * max2(0.9 * tol / ang, 0.2), h_min)
                    trial += 1
                    qx, qy, qz, s_q, phase = _trial(px, py, pz, dx, dy, dz, s, h, midpoint)
                    continue
                grow = 2.0 if ang <= 0.5 * tol else min2(0.9 * tol / ang, 2.0)
                h_next = min2(max2(h * grow if grow > 1.0 else h, h_min), h_max)
                if collide:
                    phase = 4  # taken: the head's test next (at the top)
                    continue
        if phase > 0:  # accept the step
            if phase == 2:
                # a pushed vertex may have jumped (past an ear's silhouette, say): count the
                # segment's true length, and end the strand on its target length
                sx, sy, sz = qx - px, qy - py, qz - pz
                seg = math.sqrt(sx * sx + sy * sy + sz * sz)
                if s + seg > length and seg > 0.0:
                    w = (length - s) / seg
                    qx, qy, qz = px + w * sx, py + w * sy, pz + w * sz
                    seg = length - s
                if seg < _MIN_SEGMENT:
                    break  # pressed onto the head, the strand cannot move on: it ends here
                h = seg
            px, py, pz = qx, qy, qz
            s += h
            steps += 1
            if write:
                points[base + steps, 0] = px
                points[base + steps, 1] = py
                points[base + steps, 2] = pz
        dx, dy, dz = ex, ey, ez
        # ---- the next step -----------------------------------------------------------
        if steps >= max_steps:
            break
        if adaptive:
            remaining = length - s
            if remaining <= 1e-12 * length or remaining < _MIN_SEGMENT:
                break
            h = min2(h_next, remaining)
        else:
            remaining = length - s
            if steps >= n_fixed or remaining <= 1e-12 * length or remaining < _MIN_SEGMENT:
                break
            h = h_fixed if steps < n_fixed - 1 and remaining > h_fixed else remaining
        trial = 0
        qx, qy, qz, s_q, phase = _trial(px, py, pz, dx, dy, dz, s, h, midpoint)
    return steps


@njit(**parallel.KERNEL)
def _trace_range(
    lo, hi, write, out_offsets, points, steps_out, roots, normals, lengths, regions,
    adaptive, h_fixed, tol, h_min, h_max, max_steps, pliability, midpoint,
    kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param, constant, constant_vec,
    sphere_centre, sphere_radius, domain, glo_off, glo_idx, g_lo, g_cell, g_dims, g_start, g_idx,
    group, owner,
    collide, centre, depth, bound, margin, outside,
    sweep_on, strand_curve, c_off, c_arc, c_tan, c_pts,
):  # fmt: skip
    """Strands lo..hi-1 (parallel.over runs chunks of them on the threads)."""
    for i in range(lo, hi):
        steps_out[i] = _trace_one(
            i, write, out_offsets[i], points, roots, normals, lengths, regions,
            adaptive, h_fixed, tol, h_min, h_max, max_steps, pliability, midpoint,
            kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param, constant,
            constant_vec, sphere_centre, sphere_radius, domain, glo_off, glo_idx, g_lo, g_cell,
            g_dims, g_start, g_idx, group, owner, collide, centre, depth, bound, margin, outside,
            sweep_on, strand_curve, c_off, c_arc, c_tan, c_pts,
        )  # fmt: skip


def _trace_all(n: int, *args) -> None:
    """_trace_range over the n roots (args as _trace_range's after lo, hi)."""
    parallel.over(n, _trace_range, *args, grain=16)


@njit(**ENTRY)
def _move_rows_forward(points, offsets, new_offsets):
    """Strand i's first new_offsets[i + 1] - new_offsets[i] rows moved from offsets[i] to
    new_offsets[i], in place, strand after strand: every row moves towards the front
    (new_offsets[i] <= offsets[i]), so a row is read before anything is written over it."""
    for i in range(offsets.shape[0] - 1):
        a = offsets[i]
        b = new_offsets[i]
        if a == b:
            continue
        for k in range(new_offsets[i + 1] - b):
            points[b + k, 0] = points[a + k, 0]
            points[b + k, 1] = points[a + k, 1]
            points[b + k, 2] = points[a + k, 2]


def _keep_written(
    points: np.ndarray, offsets: np.ndarray, written: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The first written[i] + 1 rows of each strand i (points float32 (V, 3) by offsets), and
    their offsets: the rows a strand that ended early did not write are dropped, the others
    moved up in `points` itself (its leading rows are returned)."""
    new_offsets = np.zeros(offsets.shape[0], dtype=np.int64)
    np.cumsum(written + 1, out=new_offsets[1:])
    _move_rows_forward(points, offsets, new_offsets)
    return points[: int(new_offsets[-1])], new_offsets


def constant_vectors(p: PackedField) -> tuple[np.ndarray, np.ndarray]:
    """(bool (M,), float64 (M, 3)): which primitives are the same vector everywhere (a
    uniform field whose falloffs are all constant factors) and that vector, computed with the
    very operations `_primitive_at` does, in its order (IEEE doubles: the same bits), so that
    the tracer adds it without evaluating the primitive at every point."""
    m_count = p.kind.shape[0]
    constant = np.zeros(m_count, dtype=np.bool_)
    vectors = np.zeros((m_count, 3), dtype=np.float64)
    for m in range(m_count):
        falloffs = range(int(p.fo_start[m]), int(p.fo_start[m] + p.fo_count[m]))
        if p.kind[m] != _UNIFORM or any(p.fo_code[f] != _FO_CONSTANT for f in falloffs):
            continue
        constant[m] = True
        ox, oy, oz = (float(p.params[m, k]) for k in range(3))
        if ox == 0.0 and oy == 0.0 and oz == 0.0:
            continue
        mag = float(p.strength[m])
        for f in falloffs:
            mag *= float(p.fo_param[f, 0])
        r = [float(x) for x in p.frame[m]]
        vectors[m] = (
            mag * (r[12] * ox + r[13] * oy + r[14] * oz),
            mag * (r[15] * ox + r[16] * oy + r[17] * oz),
            mag * (r[18] * ox + r[19] * oy + r[20] * oz),
        )
    return constant, vectors


# ---------------------------------------------------------------- driver
def _step_parameters(step: ir.Step) -> tuple[bool, float, float, float, float]:
    """(adaptive, fixed size, tolerance, min size, max size)."""
    if isinstance(step, ir.FixedStep):
        if not step.size > 0.0:
            raise ValueError(f"step size must be > 0, got {step.size}")
        return False, float(step.size), 0.0, float(step.size), float(step.size)
    if not (0.0 < step.min_size <= step.max_size) or not step.tolerance > 0.0:
        raise ValueError("adaptive step needs 0 < min_size <= max_size and tolerance > 0")
    return True, 0.0, float(step.tolerance), float(step.min_size), float(step.max_size)


def trace_strands(
    roots_pos: np.ndarray,
    roots_normal: np.ndarray,
    lengths: np.ndarray,
    region: np.ndarray,
    style: ir.Style,
    centroid: np.ndarray,
    depth_map: DepthMapLike | None = None,
    sweep: PackedSweep | None = None,
    root_map: np.ndarray | None = None,
) -> TraceResult:
    """Trace one strand per root (§3.2, §3.4) and return them with the kept root indices.

    roots_pos, roots_normal (N, 3); lengths (N,) metres; region (N,) indices into
    style.regions; centroid (3,) the scalp centroid (the wave primitive's apex); depth_map
    (anything with `centre` and `depth`, see DepthMapLike) enables collision when
    style.collision.enabled; sweep None = straight sweeps, else a PackedSweep whose
    strand_curve has one entry per input root; root_map (N, 2) is copied to the strands
    (zeros when None). Strands of length <= 0 are dropped; a strand that would need more than
    style.max_steps steps stops after max_steps (shorter than its target)."""
    roots_pos = np.asarray(roots_pos, dtype=np.float64).reshape(-1, 3)
    n_in = roots_pos.shape[0]
    normals = np.asarray(roots_normal, dtype=np.float64).reshape(n_in, 3)
    lengths = np.asarray(lengths, dtype=np.float64).reshape(n_in)
    region = np.asarray(region, dtype=np.int64).reshape(n_in)
    n_regions = len(style.regions)
    if n_in and (region.min() < 0 or region.max() >= max(n_regions, 1)):
        raise ValueError("region indices must index style.regions")
    if style.max_steps < 1:
        raise BudgetError(f"max_steps is {style.max_steps}; tracing needs at least 1 step")
    if not 0.0 <= style.pliability <= 1.0:
        raise ValueError(f"pliability must lie in 0..1, got {style.pliability}")
    adaptive, h_fixed, tol, h_min, h_max = _step_parameters(style.step)

    kept = np.nonzero(lengths > 0.0)[0].astype(np.int64)
    roots = np.ascontiguousarray(roots_pos[kept])
    norm = np.linalg.norm(normals[kept], axis=1, keepdims=True)
    unit_normals = np.where(norm > 0.0, normals[kept] / np.maximum(norm, 1e-300), [0.0, 1.0, 0.0])
    unit_normals = np.ascontiguousarray(unit_normals)
    lens = np.ascontiguousarray(lengths[kept])
    regs = np.ascontiguousarray(region[kept])
    n = len(kept)

    names = [r.name for r in style.regions]
    packed = pack_field(style.primitives, centroid, names)

    collide = bool(style.collision.enabled and depth_map is not None)
    if collide:
        assert depth_map is not None
        depth = np.ascontiguousarray(depth_map.depth, dtype=np.float64)
        if depth.ndim != 2 or depth.shape[1] != 2 * depth.shape[0] or depth.shape[0] < 1:
            raise ValueError(f"depth map must be (res, 2 res), got {depth.shape}")
        centre = np.asarray(depth_map.centre, dtype=np.float64).reshape(3)
    else:
        depth = np.zeros((1, 2))
        centre = np.zeros(3)
    margin = float(style.collision.margin)
    outside = float(depth.max()) + margin if collide else 0.0
    bound = depth_bound(depth)

    if sweep is not None:
        c = sweep.curves
        strand_curve = np.ascontiguousarray(np.asarray(sweep.strand_curve, np.int64)[kept])
        sweep_arrays = (
            True, strand_curve, c.offsets, np.ascontiguousarray(c.arc),
            np.ascontiguousarray(c.tangents), np.ascontiguousarray(c.points, dtype=np.float64),
        )  # fmt: skip
    else:
        sweep_arrays = (
            False, np.zeros(1, np.int64), np.zeros(2, np.int64), np.zeros(2), np.zeros((2, 3)),
            np.zeros((2, 3)),
        )  # fmt: skip

    p = packed
    common = (
        roots, unit_normals, lens, regs,
        adaptive, h_fixed, tol, h_min, h_max, int(style.max_steps), float(style.pliability),
        style.integrator == "midpoint",
        p.kind, p.strength, p.params, p.frame, p.fo_start, p.fo_count, p.fo_code, p.fo_param,
        *constant_vectors(p), p.sphere_centre, p.sphere_radius, p.domain, p.global_offsets,
        p.global_index,
        p.grid.lo, float(p.grid.cell), p.grid.dims, p.grid.start, p.grid.index,
        p.group, exclusive_owners(p, roots, regs),
        collide, centre, depth, bound, margin, outside, *sweep_arrays,
    )  # fmt: skip
    steps = np.zeros(n, dtype=np.int64)
    if adaptive:  # count pass: the adaptive step count is known only after tracing
        unused = np.zeros((1, 3), np.float32)  # nothing is written in the count pass
        _trace_all(n, False, np.zeros(n + 1, np.int64), unused, steps, *common)
    else:
        needed = np.maximum(np.ceil(lens / h_fixed - 1e-9), 1).astype(np.int64)
        steps = np.minimum(needed, int(style.max_steps))
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(steps + 1, out=offsets[1:])
    # the kernel writes every row, in order: small pages (runtime/pages.py)
    points = fresh_array((int(offsets[-1]), 3), np.float32)
    written = np.zeros(n, dtype=np.int64)
    _trace_all(n, True, offsets, points, written, *common)
    if adaptive:
        assert np.array_equal(written, steps)
    elif not np.array_equal(written, steps):
        # a fixed-step strand whose pushed segment jumped past a silhouette reached its length
        # in fewer steps, or one pressed onto the head ended early: drop the rows it did not
        # write
        assert np.all(written <= steps)
        points, offsets = _keep_written(points, offsets, written)

    if root_map is None:
        rmap = np.zeros((n, 2), dtype=np.float32)
    else:
        rmap = np.asarray(root_map, dtype=np.float32).reshape(n_in, 2)[kept]
    if np.any(written == 0):  # pressed onto the head at its root: no strand grows there
        grew = written > 0
        points = points[np.repeat(grew, written + 1)]
        written, kept, regs = written[grew], kept[grew], regs[grew]
        unit_normals, rmap = unit_normals[grew], rmap[grew]
        offsets = np.zeros(len(written) + 1, dtype=np.int64)
        np.cumsum(written + 1, out=offsets[1:])
    strands = Strands(
        points=points,
        offsets=offsets,
        region=regs.astype(np.int16),
        root_normal=unit_normals.astype(np.float32),
        root_map=np.ascontiguousarray(rmap),
    )
    return TraceResult(strands=strands, kept=kept)
