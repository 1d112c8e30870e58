"""The hair offset function (§4.1) and editing the sweeps with it (§4.2).

Offset parameters are float64 arrays of shape (N, 12), one row per strand, columns in
`ir.OFFSET_PARAMS` order (A, B, C, D, alpha, beta, gamma, t0, R, P0, phi0, bias), SI units as
in `ir.Wave`. `wave_row(ir.Wave)` gives one row; `param_rows` broadcasts a Wave or a row to N.

Local frame at every vertex (§4.2), right-handed (x, y, z):
- z: the unit tangent of the unmodified sweep (central differences, one-sided at the ends);
- UP: the vector from the scalp centroid to the vertex;
- x = normalize(UP x z): across the strand, along the scalp;
- y = z x x: UP's component perpendicular to z, i.e. pointing away from the head.
Where UP and z are nearly parallel (the sine of their angle below SINE_HIGH = 0.25, as at
the root of a strand that grows along the scalp normal) UP x z is ill-defined and flips sign
as z passes UP. So each strand starts from its anchor, the first vertex whose UP frame is well
defined: towards the root the anchor's frame is parallel-transported (rotation-minimising);
towards the tip the frame is the UP frame wherever that is well defined and within MAX_TURN
(pi/8) of the previous vertex's, and is otherwise transported and blended back towards the UP
frame with weight smoothstep(sine) (zero below SINE_LOW = 0.05), turning at most MAX_TURN
per vertex: frames never flip between neighbours.

Roots stay fixed: every vertex moves by (Wave_x(t) - Wave_x(0)) x + (Wave_y(t) - Wave_y(0)) y,
i.e. the strand's own root offset is subtracted in each local frame. The wave keeps its shape;
its axis sits at -Wave(0) from the sweep (e.g. the helix preset winds about a line one
magnitude outwards of the sweep, and touches the sweep at the root).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc import ir
from hairc.errors import BudgetError
from hairc.ir.presets import preset_waves
from hairc.runtime import parallel
from hairc.runtime.kernel_ops import ENTRY, HELPER, NO_NRT, empty, max2, min2, zeros
from hairc.runtime.noise import curl_parameters
from hairc.runtime.pages import same_rows
from hairc.runtime.strands import Strands

# Indices into a parameter row (ir.OFFSET_PARAMS order).
_A, _B, _C, _D, _ALPHA, _BETA, _GAMMA, _T0, _R, _P0, _PHI0, _BIAS = range(12)

# Frame fallback (§4.2): below SINE_LOW the UP frame is ignored, above SINE_HIGH it is used as is.
SINE_LOW = 0.05
SINE_HIGH = 0.25
MAX_TURN = math.pi / 8  # the most the blend towards the UP frame turns a frame per vertex
COS_MAX_TURN = math.cos(MAX_TURN)
SIN_MAX_TURN = math.sin(MAX_TURN)
MAX_OFFSET = 10.0  # metres; an offset beyond this is an overflowing parameter set


# ---------------------------------------------------------------- parameters
def wave_row(w: ir.Wave) -> np.ndarray:
    """float64 (12,): the parameters of `w` in ir.OFFSET_PARAMS order."""
    return np.array([getattr(w, name) for name in ir.OFFSET_PARAMS], dtype=np.float64)


def param_rows(p: ir.Wave | np.ndarray, n: int) -> np.ndarray:
    """float64 (n, 12), C-contiguous: a Wave or a (12,) row repeated, or an (n, 12) array."""
    arr = wave_row(p) if isinstance(p, ir.Wave) else np.asarray(p, dtype=np.float64)
    if arr.shape == (12,):
        arr = np.broadcast_to(arr, (n, 12))
    if arr.shape != (n, 12):
        raise ValueError(f"offset parameters must be (12,) or ({n}, 12), got {arr.shape}")
    return np.ascontiguousarray(arr)


def wave(t: np.ndarray, p: ir.Wave | np.ndarray) -> np.ndarray:
    """Eq. (4), (5) in float64: Wave(t) = Mag(t) sin(2 pi (R t + P0) t + phi0) + Bias,
    Mag(t) = A + B t e^(-alpha t) + C (1 - e^(-beta t)) + D e^(gamma (t - t0)).

    `t` is arc length from the root (m); `p` an ir.Wave or an array whose last axis holds the
    12 parameters (ir.OFFSET_PARAMS order), each p[..., k] broadcasting against `t`."""
    t = np.asarray(t, dtype=np.float64)
    q = wave_row(p) if isinstance(p, ir.Wave) else np.asarray(p, dtype=np.float64)
    a, b, c, d, alpha, beta, gamma, t0, r, p0, phi0, bias = (q[..., k] for k in range(12))
    mag = a + b * t * np.exp(-alpha * t) + c * (1.0 - np.exp(-beta * t))
    mag = mag + d * np.exp(gamma * (t - t0))
    return mag * np.sin(2.0 * np.pi * (r * t + p0) * t + phi0) + bias


# ---------------------------------------------------------------- presets (§4.1)
def _preset(name: str):
    def make(magnitude: float, period: float, phase: float = 0.0) -> tuple[ir.Wave, ir.Wave]:
        if not period > 0.0:
            raise ValueError(f"a wave period must be positive, got {period}")
        x, y = preset_waves(name, magnitude, period, phase)
        return ir.Wave(**x), ir.Wave(**y)

    make.__name__ = name
    make.__doc__ = f"§4.1 {name} preset as (x, y) waves; see ir.presets.preset_waves."
    return make


PRESETS = {name: _preset(name) for name in ir.CURL_PRESETS}
uniplanar = PRESETS["uniplanar"]
helix = PRESETS["helix"]
dished = PRESETS["dished"]


# ---------------------------------------------------------------- kernel (§4.2)
# Per strand, in three phases over a per-chunk scratch buffer, so the per-vertex work
# (tangents, UP axes, arc length, waves) runs in branch-free loops and only the frame chain
# is sequential. error_model="numpy": no ZeroDivisionError checks (divisors are guarded).
_JIT = {**ENTRY, "error_model": "numpy"}
_HELPER = {**HELPER, "error_model": "numpy"}  # called only from the offsets kernel
_SINE_LOW2 = SINE_LOW * SINE_LOW
_SINE_HIGH2 = SINE_HIGH * SINE_HIGH
_TINY32 = np.float32(1e-30)
_ONE32 = np.float32(1.0)

# sin by Cody-Waite reduction to [-pi/4, pi/4] and the fdlibm kernels (k_sin.c, k_cos.c),
# branch-free so the wave loop vectorises: within 2 ulp of math.sin for |x| <= _SIN_RANGE
# (about 8x faster than libm's scalar call here); strands whose phase may leave that range
# use math.sin.
_SIN_RANGE = 1e6
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_HI = 1.57079632673412561417e00  # the first 33 bits of pi/2: n * _PIO2_HI is exact
_PIO2_LO = 6.07710050650619224932e-11  # pi/2 - _PIO2_HI
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@njit(**_JIT, **NO_NRT)  # the helpers and the tests call it
def fast_sin(x: float) -> float:
    """sin(x) for |x| <= _SIN_RANGE (see above; larger |x| gives wrong values)."""
    n = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - n * _PIO2_HI) - n * _PIO2_LO
    z = r * r
    quadrant = n - 4.0 * math.floor(n * 0.25)
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    v = s if (quadrant == 0.0 or quadrant == 2.0) else c
    return -v if quadrant >= 2.0 else v


@njit(**_HELPER)
def _active(p: np.ndarray, i: int) -> bool:
    """Whether row i offsets at all (a zero Mag and bias give Wave == 0)."""
    return (p[i, _A] != 0.0 or p[i, _B] != 0.0 or p[i, _C] != 0.0 or p[i, _D] != 0.0) or p[
        i, _BIAS
    ] != 0.0


@njit(**_HELPER)
def _wave_fill(p: np.ndarray, i: int, tt: np.ndarray, m: int, w: np.ndarray) -> None:
    """w[j] = Wave(tt[j]) - Wave(0) for j < m, Eq. (4), (5) with row i of p. The sine and
    each magnitude term are separate loops (vectorisable; zero terms skipped: exp is dear)."""
    a, b, c, d = p[i, _A], p[i, _B], p[i, _C], p[i, _D]
    alpha, beta, gamma, t0 = p[i, _ALPHA], p[i, _BETA], p[i, _GAMMA], p[i, _T0]
    r, p0, phi0, bias = p[i, _R], p[i, _P0], p[i, _PHI0], p[i, _BIAS]
    two_pi = 2.0 * math.pi
    length = tt[m - 1]
    w0 = (a + d * math.exp(-gamma * t0)) * math.sin(phi0) + bias
    if two_pi * (abs(r) * length + abs(p0)) * length + abs(phi0) <= _SIN_RANGE:
        for j in range(m):
            w[j] = fast_sin(two_pi * (r * tt[j] + p0) * tt[j] + phi0)
    else:
        for j in range(m):
            w[j] = math.sin(two_pi * (r * tt[j] + p0) * tt[j] + phi0)
    if b == 0.0 and c == 0.0 and d == 0.0:
        for j in range(m):
            w[j] = (a * w[j] + bias) - w0
    else:
        for j in range(m):
            t = tt[j]
            mag = a
            if b != 0.0:
                mag += b * t * math.exp(-alpha * t)
            if c != 0.0:
                mag += c * (1.0 - math.exp(-beta * t))
            if d != 0.0:
                mag += d * math.exp(gamma * (t - t0))
            w[j] = (mag * w[j] + bias) - w0
    w[0] = 0.0  # the root: exactly no offset


@njit(**_HELPER)
def _strand_basis(
    points: np.ndarray,
    a: int,
    b: int,
    c: np.ndarray,
    soa: np.ndarray,
    buf: np.ndarray,
    tt: np.ndarray,
) -> None:
    """Per vertex j of points[a:b] (float32), buf[:, j] = the unit tangent z (central
    difference, one-sided at the ends; 0 where it vanishes), u = normalize(UP x z),
    |UP x z|^2, |UP|^2; tt[j] = arc length from the root (float64). The points are copied
    to `soa` (3, m) first so the loops run over contiguous rows (vectorisable)."""
    m = b - a
    for j in range(m):
        soa[0, j] = points[a + j, 0]
        soa[1, j] = points[a + j, 1]
        soa[2, j] = points[a + j, 2]
    cx0, cy0, cz0 = c[0], c[1], c[2]
    for j in range(m):  # the central difference, one-sided at the ends
        lo = j - 1 if j > 0 else 0
        hi = j + 1 if j < m - 1 else m - 1
        buf[0, j] = soa[0, hi] - soa[0, lo]
        buf[1, j] = soa[1, hi] - soa[1, lo]
        buf[2, j] = soa[2, hi] - soa[2, lo]
    for j in range(m):  # contiguous rows only: vectorisable
        dx, dy, dz = buf[0, j], buf[1, j], buf[2, j]
        dn2 = dx * dx + dy * dy + dz * dz
        iz = _ONE32 / math.sqrt(max2(dn2, _TINY32))  # z == 0 exactly where D == 0
        zx, zy, zz = dx * iz, dy * iz, dz * iz
        ux = soa[0, j] - cx0
        uy = soa[1, j] - cy0
        uz = soa[2, j] - cz0
        cx = uy * zz - uz * zy
        cy = uz * zx - ux * zz
        cz = ux * zy - uy * zx
        cn2 = cx * cx + cy * cy + cz * cz
        ic = _ONE32 / math.sqrt(max2(cn2, _TINY32))
        buf[0, j], buf[1, j], buf[2, j] = zx, zy, zz
        buf[3, j], buf[4, j], buf[5, j] = cx * ic, cy * ic, cz * ic
        buf[6, j] = cn2
        buf[7, j] = ux * ux + uy * uy + uz * uz
    tt[0] = 0.0
    for j in range(1, m):
        ex = np.float64(soa[0, j]) - np.float64(soa[0, j - 1])
        ey = np.float64(soa[1, j]) - np.float64(soa[1, j - 1])
        ez = np.float64(soa[2, j]) - np.float64(soa[2, j - 1])
        tt[j] = math.sqrt(ex * ex + ey * ey + ez * ez)
    for j in range(1, m):  # prefix sum
        tt[j] += tt[j - 1]


@njit(**_HELPER)
def _any_perpendicular(zx: float, zy: float, zz: float) -> tuple[float, float, float]:
    """A unit vector perpendicular to z: the world axis least aligned with z, projected."""
    ex, ey, ez = 1.0, 0.0, 0.0
    if abs(zy) <= abs(zx) and abs(zy) <= abs(zz):
        ex, ey, ez = 0.0, 1.0, 0.0
    elif abs(zz) <= abs(zx) and abs(zz) <= abs(zy):
        ex, ey, ez = 0.0, 0.0, 1.0
    d = ex * zx + ey * zy + ez * zz
    ex -= d * zx
    ey -= d * zy
    ez -= d * zz
    n = math.sqrt(ex * ex + ey * ey + ez * ez)
    return ex / n, ey / n, ez / n


@njit(**_HELPER)
def _next_axis(buf: np.ndarray, j0: int, j1: int) -> None:
    """Set buf[3:6, j1] (the UP axis there) to the frame axis x at vertex j1, from the frame
    axis at its neighbour j0. Going forwards (j1 > j0): where the UP frame is well defined and
    within MAX_TURN of the neighbour's, it is the frame; otherwise the neighbour's axis is
    parallel-transported (rotation-minimising: the least rotation between the tangents) and
    blended towards the UP axis with weight smoothstep(sine) (normalised lerp), turning at most
    MAX_TURN (§4.2). Going backwards (before the anchor no UP frame is well defined), it is
    transported only. (The direction is read here, not passed: numba compiles a kernel once
    for each literal True or False it is called with.)"""
    blend = j1 > j0
    xx, xy, xz = np.float64(buf[3, j0]), np.float64(buf[4, j0]), np.float64(buf[5, j0])
    ux, uy, uz = np.float64(buf[3, j1]), np.float64(buf[4, j1]), np.float64(buf[5, j1])
    cn2, un2 = np.float64(buf[6, j1]), np.float64(buf[7, j1])
    if not blend:
        cn2 = 0.0  # carry only
    elif cn2 >= _SINE_HIGH2 * un2 and ux * xx + uy * xy + uz * xz >= COS_MAX_TURN:
        return  # the UP axis is the frame
    t0x, t0y, t0z = np.float64(buf[0, j0]), np.float64(buf[1, j0]), np.float64(buf[2, j0])
    t1x, t1y, t1z = np.float64(buf[0, j1]), np.float64(buf[1, j1]), np.float64(buf[2, j1])
    # parallel transport: the least rotation taking t0 to t1, applied to x (Rodrigues:
    # x' = c x + v x x + v (v . x) / (1 + c), v = t0 x t1, c = t0 . t1); near a reversal of
    # the tangent (c -> -1) only the projection below
    c = t0x * t1x + t0y * t1y + t0z * t1z
    lx, ly, lz = xx, xy, xz
    if c > -0.99:
        vx = t0y * t1z - t0z * t1y
        vy = t0z * t1x - t0x * t1z
        vz = t0x * t1y - t0y * t1x
        f = (vx * xx + vy * xy + vz * xz) * (1.0 / (1.0 + c))  # the division is off the chain
        lx = c * xx + (vy * xz - vz * xy) + f * vx
        ly = c * xy + (vz * xx - vx * xz) + f * vy
        lz = c * xz + (vx * xy - vy * xx) + f * vz
    # project onto the plane normal to t1 (the tangents are float32) and renormalise (one
    # Newton step for 1 / sqrt when the length is near 1, as it is but for rounding)
    d = lx * t1x + ly * t1y + lz * t1z
    lx, ly, lz = lx - d * t1x, ly - d * t1y, lz - d * t1z
    n2 = lx * lx + ly * ly + lz * lz
    if abs(n2 - 1.0) < 1e-6:
        g = 1.5 - 0.5 * n2
        lx, ly, lz = lx * g, ly * g, lz * g
    elif n2 > 1e-18:
        g = 1.0 / math.sqrt(n2)
        lx, ly, lz = lx * g, ly * g, lz * g
    else:
        lx, ly, lz = _any_perpendicular(t1x, t1y, t1z)
    rx, ry, rz = lx, ly, lz
    if cn2 > _SINE_LOW2 * un2:
        e = min2((math.sqrt(cn2 / un2) - SINE_LOW) / (SINE_HIGH - SINE_LOW), 1.0)
        w = e * e * (3.0 - 2.0 * e)  # smoothstep
        mx, my, mz = lx + w * (ux - lx), ly + w * (uy - ly), lz + w * (uz - lz)
        mn = math.sqrt(mx * mx + my * my + mz * mz)
        if mn > 1e-12 and mx * lx + my * ly + mz * lz >= COS_MAX_TURN * mn:
            rx, ry, rz = mx / mn, my / mn, mz / mn
        else:  # turn by MAX_TURN about t1 towards u
            bx = t1y * lz - t1z * ly
            by = t1z * lx - t1x * lz
            bz = t1x * ly - t1y * lx  # t1 x l
            sn = SIN_MAX_TURN if bx * ux + by * uy + bz * uz >= 0.0 else -SIN_MAX_TURN
            rx = COS_MAX_TURN * lx + sn * bx
            ry = COS_MAX_TURN * ly + sn * by
            rz = COS_MAX_TURN * lz + sn * bz
    buf[3, j1], buf[4, j1], buf[5, j1] = rx, ry, rz


@njit(**_HELPER)
def _strand_frames(buf: np.ndarray, m: int) -> None:
    """Turn buf[3:6] (UP axes) into frame axes x: fill vanishing tangents from their
    neighbours, pick the anchor (the first vertex whose UP frame is well defined, else the
    one where UP and the tangent are furthest from parallel), carry the frame forwards
    (blending towards the UP frame) and backwards (transport only) from it (§4.2)."""
    first = -1
    for j in range(m):
        if buf[0, j] != 0.0 or buf[1, j] != 0.0 or buf[2, j] != 0.0:
            if first < 0:
                first = j
        elif j > 0 and first >= 0:
            buf[0, j], buf[1, j], buf[2, j] = buf[0, j - 1], buf[1, j - 1], buf[2, j - 1]
    if first < 0:  # a strand of coincident points: any frame
        first = 0
        buf[0, 0], buf[1, 0], buf[2, 0] = 0.0, 0.0, 1.0
    for j in range(first):
        buf[0, j], buf[1, j], buf[2, j] = buf[0, first], buf[1, first], buf[2, first]
    anchor = 0
    best = -1.0
    for j in range(m):
        s2 = buf[6, j] / buf[7, j] if buf[7, j] > 0.0 else 0.0
        if s2 > best:
            best = s2
            anchor = j
        if s2 >= _SINE_HIGH2:
            break
    if not best > 1e-8:
        zx, zy, zz = (
            np.float64(buf[0, anchor]),
            np.float64(buf[1, anchor]),
            np.float64(buf[2, anchor]),
        )
        buf[3, anchor], buf[4, anchor], buf[5, anchor] = _any_perpendicular(zx, zy, zz)
    for j in range(anchor + 1, m):
        _next_axis(buf, j - 1, j)  # forwards: blended towards the UP frame
    for j in range(anchor - 1, -1, -1):
        _next_axis(buf, j + 1, j)  # backwards: transported only


@njit(**_HELPER)
def _strand_emit(
    points: np.ndarray, a: int, m: int, buf: np.ndarray, w: np.ndarray, out: np.ndarray
) -> float:
    """out = points + dx x + dy y, y = z x x; returns the largest |dx| + |dy| (inf where an
    offset is NaN or infinite)."""
    big = 0.0
    poison = 0.0  # stays 0 unless some offset is NaN or inf (inf * 0 is NaN)
    for j in range(m):
        k = a + j
        xx, xy, xz = np.float64(buf[3, j]), np.float64(buf[4, j]), np.float64(buf[5, j])
        zx, zy, zz = np.float64(buf[0, j]), np.float64(buf[1, j]), np.float64(buf[2, j])
        yx = zy * xz - zz * xy
        yy = zz * xx - zx * xz
        yz = zx * xy - zy * xx
        dx = w[0, j]
        dy = w[1, j]
        out[k, 0] = np.float64(points[k, 0]) + dx * xx + dy * yx
        out[k, 1] = np.float64(points[k, 1]) + dx * xy + dy * yy
        out[k, 2] = np.float64(points[k, 2]) + dx * xz + dy * yz
        big = max2(big, abs(dx) + abs(dy))
        poison += dx * 0.0 + dy * 0.0
    return big if poison == 0.0 else math.inf


@njit(**parallel.KERNEL_NRT)
def _offset_kernel(
    lo: int,
    hi: int,
    points: np.ndarray,
    offsets: np.ndarray,
    centroid: np.ndarray,
    xp: np.ndarray,
    yp: np.ndarray,
    out: np.ndarray,
    frames: np.ndarray,
    want_frames: bool,
    longest: int,
    same: bool,
) -> float:
    """Strands lo..hi-1: basis, frames, waves, offsets (§4.2); `longest` the most vertices of
    any strand (the scratch rows); `same`: `out` is `points` (a strand's points are read before
    its rows are written, so in place is the same; unmoved rows are not copied). Returns their
    largest |offset|. The scratch is allocated here, the strands walked by `_offset_strands`
    (no reference counting: kernel_ops)."""
    soa = empty((3, longest), np.float32)
    buf = empty((8, longest), np.float32)
    tt = empty(longest, np.float64)
    w = zeros((2, longest), np.float64)
    return _offset_strands(
        lo, hi, points, offsets, centroid, xp, yp, out, frames, want_frames, soa, buf, tt, w, same
    )


@njit(**_HELPER)
def _offset_strands(
    lo, hi, points, offsets, centroid, xp, yp, out, frames, want_frames, soa, buf, tt, w, same
):  # fmt: skip
    big = 0.0
    for i in range(lo, hi):
        a = offsets[i]
        b = offsets[i + 1]
        m = b - a
        ax = _active(xp, i)
        ay = _active(yp, i)
        if not (ax or ay or want_frames):
            if same:
                continue
            for k in range(a, b):
                out[k, 0] = points[k, 0]
                out[k, 1] = points[k, 1]
                out[k, 2] = points[k, 2]
            continue
        _strand_basis(points, a, b, centroid, soa, buf, tt)
        _strand_frames(buf, m)
        if ax:
            _wave_fill(xp, i, tt, m, w[0])
        else:
            w[0, :m] = 0.0
        if ay:
            _wave_fill(yp, i, tt, m, w[1])
        else:
            w[1, :m] = 0.0
        big = max2(big, _strand_emit(points, a, m, buf, w, out))
        if want_frames:
            for j in range(m):
                k = a + j
                xx, xy, xz = buf[3, j], buf[4, j], buf[5, j]
                zx, zy, zz = buf[0, j], buf[1, j], buf[2, j]
                frames[k, 0], frames[k, 1], frames[k, 2] = xx, xy, xz
                frames[k, 3] = zy * xz - zz * xy
                frames[k, 4] = zz * xx - zx * xz
                frames[k, 5] = zx * xy - zy * xx
                frames[k, 6], frames[k, 7], frames[k, 8] = zx, zy, zz
        # the root never moves: keep its exact input bits
        out[a, 0] = points[a, 0]
        out[a, 1] = points[a, 1]
        out[a, 2] = points[a, 2]
    return big


# ---------------------------------------------------------------- public API
def _run(
    strands: Strands,
    x_params: ir.Wave | np.ndarray,
    y_params: ir.Wave | np.ndarray,
    centroid: np.ndarray,
    want_frames: bool,
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    n = strands.count
    xp = param_rows(x_params, n)
    yp = param_rows(y_params, n)
    points = np.ascontiguousarray(strands.points, dtype=np.float32)
    offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)
    c = np.ascontiguousarray(np.asarray(centroid, dtype=np.float32).reshape(3))
    out = np.empty_like(points) if out is None else out
    frames = np.zeros((points.shape[0] if want_frames else 0, 9), dtype=np.float64)
    longest = max(int(np.diff(offsets).max()), 1) if n else 1
    worst = parallel.over(
        n, _offset_kernel, points, offsets, c, xp, yp, out, frames, want_frames, longest,
        same_rows(out, points), grain=16,
    )  # fmt: skip
    return out, frames, float(max(worst, default=0.0))


def local_frames(strands: Strands, centroid: np.ndarray) -> tuple[np.ndarray, ...]:
    """§4.2 local frames: (x, y, z), each float64 (V, 3), the unit axes at every vertex (see
    the module doc; computed in float32 like the points, so unit to about 1e-7)."""
    _, frames, _ = _run(strands, ir.Wave(), ir.Wave(), centroid, True)
    return frames[:, 0:3], frames[:, 3:6], frames[:, 6:9]


def apply_offsets(
    strands: Strands,
    x_params: ir.Wave | np.ndarray,
    y_params: ir.Wave | np.ndarray,
    centroid: np.ndarray,
    out: np.ndarray | None = None,
) -> Strands:
    """§4.2: move every vertex by (Wave_x(t) - Wave_x(0)) x + (Wave_y(t) - Wave_y(0)) y in its
    local frame, t its arc length along the sweep; roots stay fixed.

    `x_params`, `y_params`: an ir.Wave for all strands, or float64 (N, 12) per strand
    (ir.OFFSET_PARAMS order). `out`: where the moved points go (float32 (V, 3), the input's
    own points for in place), else a new array. Raises BudgetError when an offset exceeds
    MAX_OFFSET metres (`out` then holds what was computed)."""
    if strands.count == 0:
        return strands
    xp = param_rows(x_params, strands.count)
    yp = param_rows(y_params, strands.count)
    if not (np.any(xp[:, [_A, _B, _C, _D, _BIAS]]) or np.any(yp[:, [_A, _B, _C, _D, _BIAS]])):
        return strands
    out, _, worst = _run(strands, xp, yp, centroid, False, out)
    if not worst <= MAX_OFFSET:
        raise BudgetError(
            f"the curl offset function reaches {worst:.3g} m, beyond the {MAX_OFFSET:g} m limit",
            hint="lower D or gamma (the D e^(gamma (t - t0)) term grows exponentially), "
            "or the magnitudes and their noise",
        )
    return strands.with_points(out)


def offset_strands(
    strands: Strands,
    curl: ir.Curl | None,
    centroid: np.ndarray,
    seed: int | np.random.SeedSequence | np.random.Generator,
    out: np.ndarray | None = None,
) -> Strands:
    """The offset stage (§4.1-§4.3): per-strand parameters from `curl` and its multi-scale
    noise (noise.curl_parameters), applied to the sweeps (into `out`, as `apply_offsets`).
    No curl (None, or every parameter zero): the input itself."""
    if curl is None:
        return strands
    x_params, y_params = curl_parameters(curl, strands.root_map, seed)
    if curl.amount is not None:  # painted: each strand's magnitudes times the map at its root
        from .maps import sample

        k = sample(curl.amount, strands.root_map[:, 0], strands.root_map[:, 1])[:, None]
        x_params, y_params = (_scaled_magnitudes(q, k) for q in (x_params, y_params))
    return apply_offsets(strands, x_params, y_params, centroid, out)


def _scaled_magnitudes(params: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Per-strand parameter rows (N, 12) with the magnitude terms (A B C D and bias) times k."""
    out = np.array(params, dtype=np.float64, copy=True)
    for name in ("A", "B", "C", "D", "bias"):
        j = ir.OFFSET_PARAMS.index(name)
        out[:, j] = out[:, j] * k[:, 0]
    return out
