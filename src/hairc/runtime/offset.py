"""The hair offset function (§4.1) and editing the sweeps with it (§4.2).

Offset parameters are float64 arrays of shape (N, 12), one row per strand, columns in
`ir.OFFSET_PARAMS` order (A, B, C, D, alpha, beta, gamma, t0, R, P0, phi0, bias), SI units as
in `ir.Wave`. `wave_row(ir.Wave)` gives one row; `param_rows` broadcasts a Wave or a row to N.

Local frame at every vertex (§4.2), right-handed (x, y, z):
- z: the unit tangent of the unmodified sweep (central differences, one-sided at the ends);
- UP: the vector from the scalp centroid to the vertex;
- x = normalize(UP x z): across the strand, along the scalp;
- y = z x x: UP's component perpendicular to z, i.e. pointing away from the head.
Where UP and z are nearly parallel (sin of their angle below 0.25, as at the root of a strand
that grows along the scalp normal) the UP frame is ill-defined, so the frame is carried along
the strand from the vertex where UP and z are furthest from parallel by a rotation-minimising
frame (double reflection), and blended back towards the UP frame with a smoothstep of the sine;
the blend turns the frame by at most pi/8 per vertex, so it never flips between neighbours.

Roots stay fixed: every vertex moves by (Wave_x(t) - Wave_x(0)) x + (Wave_y(t) - Wave_y(0)) y,
i.e. the strand's own root offset is subtracted in each local frame. The wave keeps its shape;
its axis sits at -Wave(0) from the sweep (e.g. a helix with phase 0 winds about a line one
magnitude away from the sweep, through the root).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from hairc.compiler import ir
from hairc.runtime.errors import BudgetError
from hairc.runtime.noise import curl_parameters
from hairc.runtime.strands import Strands

# Indices into a parameter row (ir.OFFSET_PARAMS order).
_A, _B, _C, _D, _ALPHA, _BETA, _GAMMA, _T0, _R, _P0, _PHI0, _BIAS = range(12)
PARAM_INDEX = {name: k for k, name in enumerate(ir.OFFSET_PARAMS)}

# Frame fallback (§4.2): below SINE_LOW the UP frame is ignored, above SINE_HIGH it is used as is.
SINE_LOW = 0.05
SINE_HIGH = 0.25
MAX_TURN = math.pi / 8  # the most the blend towards the UP frame turns a frame per vertex
COS_MAX_TURN = math.cos(MAX_TURN)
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
def _frequency(period: float) -> float:
    if not period > 0.0:
        raise ValueError(f"a wave period must be positive, got {period}")
    return 1.0 / period


def uniplanar(magnitude: float, period: float, phase: float = 0.0) -> tuple[ir.Wave, ir.Wave]:
    """§4.1 uniplanar wave: a sinusoid along x (amplitude `magnitude` m, wavelength `period`
    m along the strand, initial phase `phase` rad), no offset along y."""
    x = ir.Wave(A=magnitude, P0=_frequency(period), phi0=phase)
    return x, ir.Wave()


def helix(magnitude: float, period: float, phase: float = 0.0) -> tuple[ir.Wave, ir.Wave]:
    """§4.1 helix: sine along x, cosine along y (phi0 + pi/2), same magnitude and period, so
    the strand winds at a constant distance `magnitude` about its axis."""
    f = _frequency(period)
    x = ir.Wave(A=magnitude, P0=f, phi0=phase)
    y = ir.Wave(A=magnitude, P0=f, phi0=phase + math.pi / 2.0)
    return x, y


def dished(magnitude: float, period: float, phase: float = 0.0) -> tuple[ir.Wave, ir.Wave]:
    """§4.1 dished wave: sine along x; along y a wave of half the period that is never
    negative, y = m/2 sin(2 theta - pi/2) + m/2 = m sin^2(theta) with theta x's phase, so
    y = x^2 / m: the sinusoid bent onto a trough that opens away from the head."""
    f = _frequency(period)
    x = ir.Wave(A=magnitude, P0=f, phi0=phase)
    y = ir.Wave(
        A=magnitude / 2.0,
        P0=2.0 * f,
        phi0=2.0 * phase - math.pi / 2.0,
        bias=magnitude / 2.0,
    )
    return x, y


PRESETS = {"uniplanar": uniplanar, "helix": helix, "dished": dished}


# ---------------------------------------------------------------- kernel (§4.2)
# error_model="numpy": no ZeroDivisionError checks in the inner loops (divisors are guarded).
_JIT = {"cache": True, "error_model": "numpy"}
_SINE_LOW2 = SINE_LOW * SINE_LOW
_SINE_HIGH2 = SINE_HIGH * SINE_HIGH


# sin by Cody-Waite reduction to [-pi/4, pi/4] and the fdlibm kernels (k_sin.c, k_cos.c):
# within 2 ulp of math.sin for |x| <= 1e6, about 8x faster than libm here (no big-argument
# path, no call); beyond 1e6 rad it falls back to math.sin.
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_HI = 1.57079632673412561417e00  # the first 33 bits of pi/2: n * _PIO2_HI is exact
_PIO2_LO = 6.07710050650619224932e-11  # pi/2 - _PIO2_HI
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(**_JIT)
def fast_sin(x: float) -> float:
    """sin(x) for the offset function (see above)."""
    if not abs(x) <= 1e6:
        return math.sin(x)
    n = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - n * _PIO2_HI) - n * _PIO2_LO
    z = r * r
    quadrant = n - 4.0 * math.floor(n * 0.25)
    if quadrant == 0.0 or quadrant == 2.0:
        v = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    else:
        v = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    return -v if quadrant >= 2.0 else v


@njit(**_JIT)
def _wave_at(p: np.ndarray, i: int, t: float) -> float:
    """Eq. (4), (5) for row i of p; terms with a zero coefficient are skipped (exp is dear)."""
    mag = p[i, _A]
    if p[i, _B] != 0.0:
        mag += p[i, _B] * t * math.exp(-p[i, _ALPHA] * t)
    if p[i, _C] != 0.0:
        mag += p[i, _C] * (1.0 - math.exp(-p[i, _BETA] * t))
    if p[i, _D] != 0.0:
        mag += p[i, _D] * math.exp(p[i, _GAMMA] * (t - p[i, _T0]))
    phase = 2.0 * math.pi * (p[i, _R] * t + p[i, _P0]) * t + p[i, _PHI0]
    return mag * fast_sin(phase) + p[i, _BIAS]


@njit(**_JIT)
def _active(p: np.ndarray, i: int) -> bool:
    """Whether row i offsets at all (a zero Mag and bias give Wave == 0)."""
    return (
        p[i, _A] != 0.0 or p[i, _B] != 0.0 or p[i, _C] != 0.0 or p[i, _D] != 0.0
    ) or p[i, _BIAS] != 0.0


@njit(**_JIT)
def _basis(
    points: np.ndarray, a: int, b: int, k: int, c: np.ndarray
) -> tuple[float, float, float, float, float, float, float]:
    """At vertex k of the strand points[a:b]: the unit tangent z (central difference,
    one-sided at the ends and where it vanishes), u = normalize(UP x z) and sin^2 of the
    angle between UP and z. z == 0 where every difference vanishes; u, sin^2 == 0 where
    UP x z vanishes."""
    lo = k - 1 if k > a else a
    hi = k + 1 if k < b - 1 else b - 1
    dx = dy = dz = dn2 = 0.0
    for _ in range(3):
        dx = np.float64(points[hi, 0]) - np.float64(points[lo, 0])
        dy = np.float64(points[hi, 1]) - np.float64(points[lo, 1])
        dz = np.float64(points[hi, 2]) - np.float64(points[lo, 2])
        dn2 = dx * dx + dy * dy + dz * dz
        if dn2 > 1e-24:
            break
        if hi > k:
            hi = k
        else:
            lo = k
    if dn2 <= 1e-24:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    iz = 1.0 / math.sqrt(dn2)
    zx, zy, zz = dx * iz, dy * iz, dz * iz
    ux = np.float64(points[k, 0]) - c[0]
    uy = np.float64(points[k, 1]) - c[1]
    uz = np.float64(points[k, 2]) - c[2]
    cx = uy * zz - uz * zy
    cy = uz * zx - ux * zz
    cz = ux * zy - uy * zx
    cn2 = cx * cx + cy * cy + cz * cz
    un2 = ux * ux + uy * uy + uz * uz
    if cn2 <= 1e-30 * un2 or un2 <= 1e-200:
        return zx, zy, zz, 0.0, 0.0, 0.0, 0.0
    ic = 1.0 / math.sqrt(cn2)
    return zx, zy, zz, cx * ic, cy * ic, cz * ic, cn2 / un2


@njit(**_JIT)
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


@njit(**_JIT)
def _next_axis(
    points: np.ndarray,
    k0: int,
    k1: int,
    x: tuple[float, float, float],
    t0: tuple[float, float, float],
    t1: tuple[float, float, float],
    u: tuple[float, float, float],
    s2: float,
) -> tuple[float, float, float]:
    """The frame axis x at vertex k1 from x at its neighbour k0 (tangents t0, t1; u the UP
    axis at k1, s2 its sine squared): where the UP frame is well defined and within MAX_TURN
    of x it is the frame; otherwise x is carried by double reflection (rotation-minimising,
    Wang et al. 2008) and turned towards u by smoothstep(sine) x the angle between them,
    at most MAX_TURN (§4.2)."""
    xx, xy, xz = x
    ux, uy, uz = u
    if s2 >= _SINE_HIGH2 and ux * xx + uy * xy + uz * xz >= COS_MAX_TURN:
        return ux, uy, uz
    t0x, t0y, t0z = t0
    t1x, t1y, t1z = t1
    vx = np.float64(points[k1, 0]) - np.float64(points[k0, 0])
    vy = np.float64(points[k1, 1]) - np.float64(points[k0, 1])
    vz = np.float64(points[k1, 2]) - np.float64(points[k0, 2])
    c1 = vx * vx + vy * vy + vz * vz
    lx, ly, lz = xx, xy, xz
    sx, sy, sz = t0x, t0y, t0z
    if c1 > 1e-30:
        f = 2.0 / c1 * (vx * xx + vy * xy + vz * xz)
        lx, ly, lz = xx - f * vx, xy - f * vy, xz - f * vz
        f = 2.0 / c1 * (vx * t0x + vy * t0y + vz * t0z)
        sx, sy, sz = t0x - f * vx, t0y - f * vy, t0z - f * vz
    wx, wy, wz = t1x - sx, t1y - sy, t1z - sz
    c2 = wx * wx + wy * wy + wz * wz
    if c2 > 1e-30:
        f = 2.0 / c2 * (wx * lx + wy * ly + wz * lz)
        lx, ly, lz = lx - f * wx, ly - f * wy, lz - f * wz
    # re-orthonormalise against t1 (rounding drift, degenerate reflections)
    d = lx * t1x + ly * t1y + lz * t1z
    lx, ly, lz = lx - d * t1x, ly - d * t1y, lz - d * t1z
    n = math.sqrt(lx * lx + ly * ly + lz * lz)
    if n < 1e-9:
        lx, ly, lz = _any_perpendicular(t1x, t1y, t1z)
    else:
        lx, ly, lz = lx / n, ly / n, lz / n
    if s2 <= _SINE_LOW2:
        return lx, ly, lz
    e = min((math.sqrt(s2) - SINE_LOW) / (SINE_HIGH - SINE_LOW), 1.0)
    w = e * e * (3.0 - 2.0 * e)  # smoothstep
    # the signed angle from l to u about t1
    bx = t1y * lz - t1z * ly
    by = t1z * lx - t1x * lz
    bz = t1x * ly - t1y * lx  # t1 x l
    theta = math.atan2(bx * ux + by * uy + bz * uz, lx * ux + ly * uy + lz * uz)
    phi = min(max(w * theta, -MAX_TURN), MAX_TURN)
    if phi == theta:
        return ux, uy, uz
    cp = math.cos(phi)
    sp = math.sin(phi)
    return cp * lx + sp * bx, cp * ly + sp * by, cp * lz + sp * bz


@njit(**_JIT)
def _emit(
    points: np.ndarray,
    out: np.ndarray,
    frames: np.ndarray,
    want_frames: bool,
    k: int,
    x: tuple[float, float, float],
    z: tuple[float, float, float],
    dx: float,
    dy: float,
) -> None:
    """Write vertex k moved by dx along x and dy along y = z x x (and its frame if wanted)."""
    xx, xy, xz = x
    zx, zy, zz = z
    yx = zy * xz - zz * xy
    yy = zz * xx - zx * xz
    yz = zx * xy - zy * xx
    if want_frames:
        frames[k, 0], frames[k, 1], frames[k, 2] = xx, xy, xz
        frames[k, 3], frames[k, 4], frames[k, 5] = yx, yy, yz
        frames[k, 6], frames[k, 7], frames[k, 8] = zx, zy, zz
    out[k, 0] = np.float64(points[k, 0]) + dx * xx + dy * yx
    out[k, 1] = np.float64(points[k, 1]) + dx * xy + dy * yy
    out[k, 2] = np.float64(points[k, 2]) + dx * xz + dy * yz


@njit(**_JIT)
def _segment(points: np.ndarray, k0: int, k1: int) -> float:
    ex = np.float64(points[k1, 0]) - np.float64(points[k0, 0])
    ey = np.float64(points[k1, 1]) - np.float64(points[k0, 1])
    ez = np.float64(points[k1, 2]) - np.float64(points[k0, 2])
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, parallel=True, error_model="numpy")
def _offset_kernel(
    points: np.ndarray,
    offsets: np.ndarray,
    centroid: np.ndarray,
    xp: np.ndarray,
    yp: np.ndarray,
    out: np.ndarray,
    frames: np.ndarray,
    want_frames: bool,
) -> float:
    """Per strand: find the anchor vertex (the first where the UP frame is well defined, else
    where UP and the tangent are furthest from parallel), carry the frame forwards and
    backwards from it, and move every vertex by its offsets (§4.2). Returns the largest
    |offset| (inf for NaN)."""
    n = offsets.shape[0] - 1
    worst = np.zeros(n)
    for i in prange(n):
        a = offsets[i]
        b = offsets[i + 1]
        ax = _active(xp, i)
        ay = _active(yp, i)
        if not (ax or ay or want_frames):
            for k in range(a, b):
                out[k, 0] = points[k, 0]
                out[k, 1] = points[k, 1]
                out[k, 2] = points[k, 2]
            continue
        wx0 = _wave_at(xp, i, 0.0) if ax else 0.0
        wy0 = _wave_at(yp, i, 0.0) if ay else 0.0
        # pass 1: the anchor and its arc length
        anchor = a
        best = -1.0
        t_anchor = 0.0
        t = 0.0
        for k in range(a, b):
            if k > a:
                t += _segment(points, k - 1, k)
            s2 = _basis(points, a, b, k, centroid)[6]
            if s2 > best:
                best = s2
                anchor = k
                t_anchor = t
            if s2 >= _SINE_HIGH2:
                break
        zx, zy, zz, ux, uy, uz, s2 = _basis(points, a, b, anchor, centroid)
        if zx == 0.0 and zy == 0.0 and zz == 0.0:
            zx, zy, zz = 0.0, 0.0, 1.0  # a strand of coincident points: any frame
        x0 = (ux, uy, uz) if s2 > 1e-8 else _any_perpendicular(zx, zy, zz)
        z0 = (zx, zy, zz)
        big = 0.0
        # pass 2 forwards from the anchor, pass 3 backwards from it
        for step in (1, -1):
            x = x0
            z = z0
            t = t_anchor
            k = anchor if step == 1 else anchor - 1
            stop = b if step == 1 else a - 1
            while k != stop:
                if k != anchor:
                    zx, zy, zz, ux, uy, uz, s2 = _basis(points, a, b, k, centroid)
                    if zx == 0.0 and zy == 0.0 and zz == 0.0:
                        zx, zy, zz = z
                    z1 = (zx, zy, zz)
                    x = _next_axis(points, k - step, k, x, z, z1, (ux, uy, uz), s2)
                    z = z1
                    if step == 1:
                        t += _segment(points, k - 1, k)
                    else:
                        t = 0.0 if k == a else max(t - _segment(points, k, k + 1), 0.0)
                dx = _wave_at(xp, i, t) - wx0 if ax else 0.0
                dy = _wave_at(yp, i, t) - wy0 if ay else 0.0
                _emit(points, out, frames, want_frames, k, x, z, dx, dy)
                size = abs(dx) + abs(dy)
                big = max(big, size if size == size else math.inf)  # NaN: an overflow
                k += step
        # the root never moves (t == 0 gives a zero offset; keep the exact input bits)
        out[a, 0] = points[a, 0]
        out[a, 1] = points[a, 1]
        out[a, 2] = points[a, 2]
        worst[i] = big
    return worst.max() if n > 0 else 0.0


# ---------------------------------------------------------------- public API
def _run(
    strands: Strands,
    x_params: ir.Wave | np.ndarray,
    y_params: ir.Wave | np.ndarray,
    centroid: np.ndarray,
    want_frames: bool,
) -> tuple[np.ndarray, np.ndarray, float]:
    n = strands.count
    xp = param_rows(x_params, n)
    yp = param_rows(y_params, n)
    points = np.ascontiguousarray(strands.points, dtype=np.float32)
    offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)
    c = np.ascontiguousarray(np.asarray(centroid, dtype=np.float64).reshape(3))
    out = np.empty_like(points)
    frames = np.zeros((points.shape[0] if want_frames else 0, 9), dtype=np.float64)
    worst = _offset_kernel(points, offsets, c, xp, yp, out, frames, want_frames)
    return out, frames, float(worst)


def local_frames(strands: Strands, centroid: np.ndarray) -> tuple[np.ndarray, ...]:
    """§4.2 local frames: float64 (V, 3) unit axes (x, y, z) at every vertex (see module doc)."""
    _, frames, _ = _run(strands, ir.Wave(), ir.Wave(), centroid, True)
    return frames[:, 0:3], frames[:, 3:6], frames[:, 6:9]


def apply_offsets(
    strands: Strands,
    x_params: ir.Wave | np.ndarray,
    y_params: ir.Wave | np.ndarray,
    centroid: np.ndarray,
) -> Strands:
    """§4.2: move every vertex by (Wave_x(t) - Wave_x(0)) x + (Wave_y(t) - Wave_y(0)) y in its
    local frame, t its arc length along the sweep; roots stay fixed.

    `x_params`, `y_params`: an ir.Wave for all strands, or float64 (N, 12) per strand
    (ir.OFFSET_PARAMS order). Raises BudgetError when an offset exceeds MAX_OFFSET metres."""
    if strands.count == 0:
        return strands
    xp = param_rows(x_params, strands.count)
    yp = param_rows(y_params, strands.count)
    if not (np.any(xp[:, [_A, _B, _C, _D, _BIAS]]) or np.any(yp[:, [_A, _B, _C, _D, _BIAS]])):
        return strands
    out, _, worst = _run(strands, xp, yp, centroid, False)
    if not worst <= MAX_OFFSET:
        raise BudgetError(
            f"the curl offset function reaches {worst:.3g} m, beyond the {MAX_OFFSET:g} m limit",
            hint="lower D or gamma (the D e^(gamma (t - t0)) term grows exponentially), "
            "or the magnitudes and their noise",
        )
    return strands.with_points(out)


def offset_strands(
    strands: Strands,
    curl: ir.Curl,
    centroid: np.ndarray,
    seed: int | np.random.SeedSequence | np.random.Generator,
) -> Strands:
    """The offset stage (§4.1-§4.3): per-strand parameters from `curl` and its multi-scale
    noise (noise.curl_parameters), applied to the sweeps. No curl: the input itself."""
    x_params, y_params = curl_parameters(curl, strands.root_map, seed)
    return apply_offsets(strands, x_params, y_params, centroid)
