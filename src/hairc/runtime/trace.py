"""Vector tracing (§3.2) with pliability (§3.4) and hair-scalp collision.

From each root the strand steps along its growth direction until it reaches its length:

    dir = normalise(pliability * F + (1 - pliability) * T)

F the summed field of the primitives whose domain holds the strand's region (not normalised: a
weak field bends less), T the unit tangent of the strand's original sweep at the current arc
length (the root normal for the default straight sweep). A zero `dir` keeps the previous one.

Steps are fixed, or adaptive: a trial step of size h is evaluated and h shrinks until the
direction turns by at most `tolerance` radians across it (and grows again after easy steps),
within [min_size, max_size]; the direction at the accepted end point is reused for the next step.
Both integrate with Euler steps, as in §3.4. The last step is shortened so that the nominal arc
length equals the target. After each step a vertex inside the head is pushed out along its ray in
the spherical depth map (§3.2), then slid along the chord from the previous vertex so that the
segment keeps its step length (a strand pressed onto the scalp lies along it instead of piling up
on one spot); on a concave part of the head the second push may still shorten the segment.

Locality (§6): per strand, only primitives whose domain holds its region and whose support sphere
meets the ball of radius length + step about its root are candidates (CSR). While tracing, the
candidates are culled again to those whose support meets a ball of radius `CULL_STEPS` steps about
the current vertex, refreshed whenever the vertex leaves that ball, so a strand pays only for the
primitives near it. Both tests are exact (a culled primitive is 0 there); a vertex that leaves its
root ball (possible only after a collision push) falls back to the region's full list.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np
from numba import njit, prange

from hairc.compiler import ir
from hairc.runtime.errors import BudgetError
from hairc.runtime.fields import pack_field, primitive_vector, strand_candidates
from hairc.runtime.strands import Strands
from hairc.runtime.sweeps import PackedSweep

CULL_STEPS = 8.0  # radius of the moving culling ball, in (maximum) steps
_TRIALS = 12  # adaptive: most step-size reductions per step
_SLIDES = 6  # collision: most slide-and-push passes that restore a pushed step's length


class DepthMapLike(Protocol):
    """What the tracer reads of runtime.collision.SphericalDepthMap: `centre` (3,) and
    `depth` float32 (res, 2 res): row i at polar (i + 0.5) pi / res, column j at azimuth
    -pi + (j + 0.5) pi / res (azimuth = atan2(d.x, d.z), polar = acos(d.y / |d|))."""

    centre: np.ndarray
    depth: np.ndarray


class TraceResult(NamedTuple):
    """The traced strands and `kept` int64 (N',): the input root indices they come from
    (roots with length <= 0 are dropped), so strands.region == region[kept]."""

    strands: Strands
    kept: np.ndarray


# ---------------------------------------------------------------- kernel helpers
@njit(cache=True, inline="always")
def _push_out(
    px: float,
    py: float,
    pz: float,
    centre: np.ndarray,
    depth: np.ndarray,
    margin: float,
) -> tuple[float, float, float]:
    """Push p out along its ray from the centre to the bilinear depth + margin (§3.2)."""
    res = depth.shape[0]
    cols = depth.shape[1]
    dx = px - centre[0]
    dy = py - centre[1]
    dz = pz - centre[2]
    rad = math.sqrt(dx * dx + dy * dy + dz * dz)
    if rad < 1e-12:
        dx, dy, dz, rad = 0.0, 1.0, 0.0, 1.0
        px, py, pz = centre[0], centre[1], centre[2]
    c = dy / rad
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    u = math.acos(c) * res / math.pi - 0.5
    v = (math.atan2(dx, dz) + math.pi) * res / math.pi - 0.5
    i0f = math.floor(u)
    fu = u - i0f
    i0 = int(i0f)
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
    j0 = int(j0f) % cols
    j1 = (j0 + 1) % cols
    d = (1.0 - fu) * ((1.0 - fv) * depth[i0, j0] + fv * depth[i0, j1]) + fu * (
        (1.0 - fv) * depth[i1, j0] + fv * depth[i1, j1]
    )
    target = d + margin
    if rad >= target:
        return px, py, pz
    k = target / rad
    return centre[0] + dx * k, centre[1] + dy * k, centre[2] + dz * k


@njit(cache=True)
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
    margin: float,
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
        nx, ny, nz = _push_out(qx, qy, qz, centre, depth, margin)
        if nx == qx and ny == qy and nz == qz:
            return qx, qy, qz
        ox, oy, oz = nx, ny, nz
    return ox, oy, oz


@njit(cache=True, inline="always")
def _recull(
    qx: float,
    qy: float,
    qz: float,
    lst: np.ndarray,
    sphere_centre: np.ndarray,
    sphere_radius: np.ndarray,
    cull: float,
    active: np.ndarray,
    st: np.ndarray,
) -> None:
    n = 0
    for j in range(lst.shape[0]):
        m = lst[j]
        rad = sphere_radius[m]
        if not math.isinf(rad):
            dx = qx - sphere_centre[m, 0]
            dy = qy - sphere_centre[m, 1]
            dz = qz - sphere_centre[m, 2]
            lim = rad + cull
            if dx * dx + dy * dy + dz * dz >= lim * lim:
                continue
        active[n] = m
        n += 1
    st[0] = qx
    st[1] = qy
    st[2] = qz
    st[3] = n


@njit(cache=True)
def _strand_field(
    qx, qy, qz, rx, ry, rz, reach, cand, region_list, cull, active, st,
    kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
    sphere_centre, sphere_radius,
):  # fmt: skip
    """The strand's field at q. st = [cull centre x, y, z, active count (-1: stale),
    fallback flag]."""
    if st[4] == 0.0:
        ex = qx - rx
        ey = qy - ry
        ez = qz - rz
        if ex * ex + ey * ey + ez * ez > reach * reach:
            st[4] = 1.0  # left the root ball (a collision push): use the region's list
            st[3] = -1.0
    lst = region_list if st[4] != 0.0 else cand
    if st[3] < 0.0:
        _recull(qx, qy, qz, lst, sphere_centre, sphere_radius, cull, active, st)
    else:
        ex = qx - st[0]
        ey = qy - st[1]
        ez = qz - st[2]
        if ex * ex + ey * ey + ez * ez > cull * cull:
            _recull(qx, qy, qz, lst, sphere_centre, sphere_radius, cull, active, st)
    fx = 0.0
    fy = 0.0
    fz = 0.0
    for j in range(int(st[3])):
        vx, vy, vz = primitive_vector(
            active[j], qx, qy, qz,
            kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
        )  # fmt: skip
        fx += vx
        fy += vy
        fz += vz
    return fx, fy, fz


@njit(cache=True, inline="always")
def _sweep_tangent(
    s: float, a: int, b: int, arc: np.ndarray, tan: np.ndarray, pts: np.ndarray, st: np.ndarray
) -> tuple[float, float, float]:
    """§3.4: the control tangents linearly interpolated at arc length s (cursor in st[5])."""
    k = int(st[5])
    while k < b - 2 and arc[k + 1] <= s:
        k += 1
    while k > a and arc[k] > s:
        k -= 1
    st[5] = k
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
        return tx / n, ty / n, tz / n
    tx = pts[k + 1, 0] - pts[k, 0]
    ty = pts[k + 1, 1] - pts[k, 1]
    tz = pts[k + 1, 2] - pts[k, 2]
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    return tx / n, ty / n, tz / n


@njit(cache=True)
def _trace_one(
    i, write, base, points, roots, normals, lengths, regions,
    adaptive, h_fixed, tol, h_min, h_max, max_steps, pliability,
    kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
    sphere_centre, sphere_radius, cand_off, cand_idx, reg_off, reg_idx, reach, cull, active,
    collide, centre, depth, margin,
    sweep_on, strand_curve, c_off, c_arc, c_tan, c_pts,
):  # fmt: skip
    """Trace strand i; write its vertices from points[base] when `write`; return the number
    of steps taken."""
    rx, ry, rz = roots[i, 0], roots[i, 1], roots[i, 2]
    nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
    length = lengths[i]
    cand = cand_idx[cand_off[i] : cand_off[i + 1]]
    g = regions[i]
    region_list = reg_idx[reg_off[g] : reg_off[g + 1]]
    st = np.zeros(6)
    st[3] = -1.0
    ca = 0
    cb = 0
    if sweep_on:
        c = strand_curve[i]
        ca = c_off[c]
        cb = c_off[c + 1]
        st[5] = ca
    if write:
        points[base, 0] = rx
        points[base, 1] = ry
        points[base, 2] = rz
    px, py, pz = rx, ry, rz
    # the previous direction starts as the sweep's first tangent
    if sweep_on:
        prx, pry, prz = _sweep_tangent(0.0, ca, cb, c_arc, c_tan, c_pts, st)
    else:
        prx, pry, prz = nx, ny, nz
    s = 0.0
    steps = 0
    # direction at p (arc length s) -------------------------------------------
    fx, fy, fz = _strand_field(
        px, py, pz, rx, ry, rz, reach[i], cand, region_list, cull, active, st,
        kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
        sphere_centre, sphere_radius,
    )  # fmt: skip
    tx, ty, tz = prx, pry, prz
    dx = pliability * fx + (1.0 - pliability) * tx
    dy = pliability * fy + (1.0 - pliability) * ty
    dz = pliability * fz + (1.0 - pliability) * tz
    dn = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dn > 1e-300:
        dx, dy, dz = dx / dn, dy / dn, dz / dn
    else:
        dx, dy, dz = prx, pry, prz
    n_fixed = 0
    if not adaptive:
        n_fixed = int(math.ceil(length / h_fixed - 1e-9))
        if n_fixed < 1:
            n_fixed = 1
    h_next = h_max
    while steps < max_steps:
        if adaptive:
            remaining = length - s
            if remaining <= 1e-12 * length:
                break
            h = h_next if h_next < remaining else remaining
        else:
            if steps >= n_fixed:
                break
            h = h_fixed if steps < n_fixed - 1 else length - (n_fixed - 1) * h_fixed
        # trial end point and its direction; adaptive shrinks h until the turn is small
        for trial in range(_TRIALS):
            qx = px + h * dx
            qy = py + h * dy
            qz = pz + h * dz
            fx, fy, fz = _strand_field(
                qx, qy, qz, rx, ry, rz, reach[i], cand, region_list, cull, active, st,
                kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
                sphere_centre, sphere_radius,
            )  # fmt: skip
            if sweep_on:
                tx, ty, tz = _sweep_tangent(s + h, ca, cb, c_arc, c_tan, c_pts, st)
            else:
                tx, ty, tz = nx, ny, nz
            ex = pliability * fx + (1.0 - pliability) * tx
            ey = pliability * fy + (1.0 - pliability) * ty
            ez = pliability * fz + (1.0 - pliability) * tz
            en = math.sqrt(ex * ex + ey * ey + ez * ez)
            if en > 1e-300:
                ex, ey, ez = ex / en, ey / en, ez / en
            else:
                ex, ey, ez = dx, dy, dz
            if not adaptive:
                break
            cosang = dx * ex + dy * ey + dz * ez
            if cosang > 1.0:
                cosang = 1.0
            elif cosang < -1.0:
                cosang = -1.0
            ang = math.acos(cosang)
            if ang <= tol or h <= h_min or trial == _TRIALS - 1:
                # grow the next step after an easy one
                grow = 2.0 if ang <= 0.5 * tol else 0.9 * tol / ang
                if grow > 2.0:
                    grow = 2.0
                h_next = h * grow if grow > 1.0 else h
                if h_next > h_max:
                    h_next = h_max
                if h_next < h_min:
                    h_next = h_min
                break
            shrink = 0.9 * tol / ang
            if shrink < 0.2:
                shrink = 0.2
            h = h * shrink
            if h < h_min:
                h = h_min
        if collide:
            ox, oy, oz = _push_out(qx, qy, qz, centre, depth, margin)
            if ox != qx or oy != qy or oz != qz:
                qx, qy, qz = _slide(px, py, pz, ox, oy, oz, dx, dy, dz, h, centre, depth, margin)
                # the pushed vertex needs its own direction
                fx, fy, fz = _strand_field(
                    qx, qy, qz, rx, ry, rz, reach[i], cand, region_list, cull, active, st,
                    kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
                    sphere_centre, sphere_radius,
                )  # fmt: skip
                ex = pliability * fx + (1.0 - pliability) * tx
                ey = pliability * fy + (1.0 - pliability) * ty
                ez = pliability * fz + (1.0 - pliability) * tz
                en = math.sqrt(ex * ex + ey * ey + ez * ez)
                if en > 1e-300:
                    ex, ey, ez = ex / en, ey / en, ez / en
                else:
                    ex, ey, ez = dx, dy, dz
        px, py, pz = qx, qy, qz
        dx, dy, dz = ex, ey, ez
        s += h
        steps += 1
        if write:
            points[base + steps, 0] = px
            points[base + steps, 1] = py
            points[base + steps, 2] = pz
    return steps


@njit(cache=True, parallel=True)
def _trace_all(
    write, out_offsets, points, steps_out, roots, normals, lengths, regions,
    adaptive, h_fixed, tol, h_min, h_max, max_steps, pliability,
    kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
    sphere_centre, sphere_radius, cand_off, cand_idx, reg_off, reg_idx, reach, cull, max_active,
    collide, centre, depth, margin,
    sweep_on, strand_curve, c_off, c_arc, c_tan, c_pts,
):  # fmt: skip
    for i in prange(roots.shape[0]):
        active = np.empty(max_active, dtype=np.int64)
        steps_out[i] = _trace_one(
            i, write, out_offsets[i], points, roots, normals, lengths, regions,
            adaptive, h_fixed, tol, h_min, h_max, max_steps, pliability,
            kind, strength, params, frame, fo_start, fo_count, fo_code, fo_param,
            sphere_centre, sphere_radius, cand_off, cand_idx, reg_off, reg_idx, reach, cull,
            active, collide, centre, depth, margin,
            sweep_on, strand_curve, c_off, c_arc, c_tan, c_pts,
        )  # fmt: skip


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
    reach = lens + h_max
    cand_off, cand_idx = strand_candidates(packed, roots, reach, regs)
    region_sizes = np.diff(packed.region_offsets)
    max_active = int(region_sizes.max(initial=0))
    cull = CULL_STEPS * h_max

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
        p.kind, p.strength, p.params, p.frame, p.fo_start, p.fo_count, p.fo_code, p.fo_param,
        p.sphere_centre, p.sphere_radius, cand_off, cand_idx, p.region_offsets, p.region_index,
        reach, cull, max_active, collide, centre, depth, margin, *sweep_arrays,
    )  # fmt: skip
    steps = np.zeros(n, dtype=np.int64)
    if adaptive:  # count pass: the adaptive step count is known only after tracing
        _trace_all(False, np.zeros(n + 1, np.int64), np.zeros((1, 3), np.float32), steps, *common)
    else:
        needed = np.maximum(np.ceil(lens / h_fixed - 1e-9), 1).astype(np.int64)
        steps = np.minimum(needed, int(style.max_steps))
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(steps + 1, out=offsets[1:])
    points = np.zeros((int(offsets[-1]), 3), dtype=np.float32)
    written = np.zeros(n, dtype=np.int64)
    _trace_all(True, offsets, points, written, *common)
    assert np.array_equal(written, steps)

    if root_map is None:
        rmap = np.zeros((n, 2), dtype=np.float32)
    else:
        rmap = np.asarray(root_map, dtype=np.float32).reshape(n_in, 2)[kept]
    strands = Strands(
        points=points,
        offsets=offsets,
        region=regs.astype(np.int16),
        root_normal=unit_normals.astype(np.float32),
        root_map=np.ascontiguousarray(rmap),
    )
    return TraceResult(strands=strands, kept=kept)
