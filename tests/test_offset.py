"""§4.1 offset function and §4.2 editing the sweeps with it (runtime/offset.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hairc import ir
from hairc.errors import BudgetError
from hairc.runtime import offset
from hairc.runtime.strands import Strands

# On strands along +z with the centroid at (-1, 0, 0), UP x z is -Y everywhere:
# the frame is x = -Y, y = +X, z = +Z, so a vertex moves to (dy, -dx) in (X, Y).
CENTROID_X = np.array([-1.0, 0.0, 0.0])


def make_strands(polylines: list[np.ndarray]) -> Strands:
    counts = np.array([len(p) for p in polylines])
    k = counts.max()
    dense = np.zeros((len(polylines), k, 3))
    for i, p in enumerate(polylines):
        dense[i, : len(p)] = p
    n = len(polylines)
    return Strands.from_dense(dense, counts, np.zeros(n), np.zeros((n, 3)), np.zeros((n, 2)))


def straight_strands(n: int, count: int, length: float) -> Strands:
    """n strands along +z from roots (0.01 i, 0, 0)."""
    z = np.linspace(0.0, length, count)
    return make_strands(
        [np.stack([np.full(count, 0.01 * i), np.zeros(count), z], 1) for i in range(n)]
    )


def reference_wave(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Eq. (4), (5) written out independently (float64, one parameter row)."""
    a, b, c, d, alpha, beta, gamma, t0, r, p0, phi0, bias = (float(v) for v in q)
    mag = (
        a + b * t * np.exp(-alpha * t) + c * (1 - np.exp(-beta * t)) + d * np.exp(gamma * (t - t0))
    )
    return mag * np.sin(2 * math.pi * (r * t + p0) * t + phi0) + bias


def random_rows(rng: np.random.Generator, n: int) -> np.ndarray:
    rows = np.zeros((n, 12))
    rows[:, 0] = rng.uniform(-0.008, 0.008, n)  # A
    rows[:, 1] = rng.uniform(-0.05, 0.05, n)  # B
    rows[:, 2] = rng.uniform(-0.005, 0.005, n)  # C
    rows[:, 3] = rng.uniform(0.0, 0.002, n)  # D
    rows[:, 4] = rng.uniform(0.0, 30.0, n)  # alpha
    rows[:, 5] = rng.uniform(0.0, 30.0, n)  # beta
    rows[:, 6] = rng.uniform(0.0, 15.0, n)  # gamma
    rows[:, 7] = rng.uniform(0.0, 0.3, n)  # t0
    rows[:, 8] = rng.uniform(0.0, 100.0, n)  # R
    rows[:, 9] = rng.uniform(5.0, 60.0, n)  # P0
    rows[:, 10] = rng.uniform(-math.pi, math.pi, n)  # phi0
    rows[:, 11] = rng.uniform(-0.003, 0.003, n)  # bias
    return rows


def test_wave_terms_follow_eq5() -> None:
    """GIVEN single terms of Eq. (5) with sin == 1 (phi0 = pi/2, P0 = R = 0)
    WHEN wave() is evaluated
    THEN B t e^(-alpha t) peaks at t = 1/alpha, C (1 - e^(-beta t)) tends to C, and
    D e^(gamma (t - t0)) equals D at t0 and grows by e^gamma per metre."""
    t = np.linspace(0.0, 2.0, 200001)
    b_term = offset.wave(t, ir.Wave(B=1.0, alpha=4.0, phi0=math.pi / 2))
    assert t[np.argmax(b_term)] == pytest.approx(0.25, abs=1e-4)
    assert b_term.max() == pytest.approx(0.25 * math.exp(-1.0), rel=1e-9)
    c_term = offset.wave(np.array([0.0, 50.0]), ir.Wave(C=0.003, beta=2.0, phi0=math.pi / 2))
    assert c_term == pytest.approx([0.0, 0.003], abs=1e-15)
    d_wave = ir.Wave(D=0.001, gamma=3.0, t0=0.2, phi0=math.pi / 2)
    d_term = offset.wave(np.array([0.2, 1.2]), d_wave)
    assert d_term == pytest.approx([0.001, 0.001 * math.exp(3.0)], rel=1e-12)
    rows = random_rows(np.random.default_rng(3), 4)
    for q in rows:  # the (12,) row form agrees with the closed form
        assert offset.wave(t[:500], q) == pytest.approx(reference_wave(t[:500], q), rel=1e-12)


def test_offsets_equal_eq4_on_straight_strands() -> None:
    """GIVEN 24 straight strands along +z whose frame is known (x = -Y, y = +X) and random
    per-strand parameter rows for both axes (all terms, R > 0)
    WHEN apply_offsets runs
    THEN each vertex sits at (Wave_y(t) - Wave_y(0), -(Wave_x(t) - Wave_x(0)), t) relative to
    its root, to 1e-5 of the wave's size (Eq. 4, 5 evaluated independently in float64)."""
    rng = np.random.default_rng(11)
    n, count, length = 24, 600, 0.3
    strands = straight_strands(n, count, length)
    xp, yp = random_rows(rng, n), random_rows(rng, n)
    out = offset.apply_offsets(strands, xp, yp, CENTROID_X)
    t = np.linspace(0.0, length, count)
    for i in range(n):
        p = out.strand(i).astype(np.float64)
        dx = reference_wave(t, xp[i]) - reference_wave(np.zeros(1), xp[i])
        dy = reference_wave(t, yp[i]) - reference_wave(np.zeros(1), yp[i])
        scale = max(np.abs(dx).max(), np.abs(dy).max())
        assert np.abs(p[:, 0] - 0.01 * i - dy).max() <= 1e-5 * scale
        assert np.abs(p[:, 1] + dx).max() <= 1e-5 * scale
        assert np.abs(p[:, 2] - t).max() <= 1e-7


def test_positive_r_brings_zero_crossings_closer() -> None:
    """GIVEN a sine offset with R > 0 (phi0 = 0, so Wave(0) = 0)
    WHEN it is applied to a straight strand
    THEN the zero crossings of the offset get closer towards the tip, at the roots of
    R t^2 + P0 t = n / 2."""
    count, length = 3001, 0.3
    strands = straight_strands(1, count, length)
    r, p0 = 200.0, 10.0
    out = offset.apply_offsets(strands, ir.Wave(A=0.004, R=r, P0=p0), ir.Wave(), CENTROID_X)
    t = np.linspace(0.0, length, count)
    dx = -out.points[:, 1].astype(np.float64)
    s = np.nonzero(np.sign(dx[1:-1]) != np.sign(dx[2:]))[0] + 1
    crossings = t[s] - dx[s] * (t[s + 1] - t[s]) / (dx[s + 1] - dx[s])
    gaps = np.diff(crossings)
    assert len(crossings) > 10
    assert np.all(gaps[1:] < gaps[:-1])
    nth = np.arange(1, len(crossings) + 1)
    expected = (-p0 + np.sqrt(p0 * p0 + 2 * r * nth)) / (2 * r)
    assert crossings == pytest.approx(expected, abs=2e-6)


def test_d_term_grows_past_t0() -> None:
    """GIVEN a wave whose magnitude is only the D e^(gamma (t - t0)) term
    WHEN it is applied to a straight strand
    THEN the offset stays under D before t0 and grows by e^(gamma dt) beyond it."""
    count, length = 3001, 0.3
    d, gamma, t0 = 0.0005, 30.0, 0.15
    w = ir.Wave(D=d, gamma=gamma, t0=t0, P0=40.0)
    out = offset.apply_offsets(straight_strands(1, count, length), w, ir.Wave(), CENTROID_X)
    t = np.linspace(0.0, length, count)
    dx = np.abs(out.points[:, 1].astype(np.float64))
    assert dx[t <= t0].max() <= d * (1 + 1e-5)
    late = (t > 0.27) & (t <= 0.3)
    assert dx[late].max() >= 0.9 * d * math.exp(gamma * (0.27 - t0))
    assert np.all(dx <= d * np.exp(gamma * (t - t0)) * (1 + 1e-5) + 1e-9)


def test_helix_keeps_constant_distance_magnitude() -> None:
    """GIVEN the helix preset (magnitude 5 mm, period 2 cm, phase 0.7) on a straight strand
    WHEN it is applied
    THEN every vertex is 5 mm from the helix axis (the sweep moved by -Wave(0) in the frame),
    the strand turns once per period, and with phase 0 it never goes inwards of the sweep."""
    m, phase = 0.005, 0.7
    x, y = offset.helix(m, 0.02, phase)
    out = offset.apply_offsets(straight_strands(1, 2000, 0.3), x, y, CENTROID_X)
    p = out.points.astype(np.float64)
    wx0, wy0 = m * math.sin(phase), -m * math.cos(phase)
    radius = np.hypot(-p[:, 1] + wx0, p[:, 0] + wy0)
    assert radius == pytest.approx(np.full(len(p), m), rel=1e-5)
    angle = np.unwrap(np.arctan2(p[:, 0] + wy0, -p[:, 1] + wx0))
    assert abs(angle[-1] - angle[0]) == pytest.approx(2 * math.pi * 0.3 / 0.02, rel=1e-4)
    x, y = offset.helix(m, 0.02)
    out = offset.apply_offsets(straight_strands(1, 2000, 0.3), x, y, CENTROID_X)
    assert out.points[:, 0].min() >= -1e-9  # y offsets (world +X) stay outwards
    assert out.points[:, 0].max() == pytest.approx(2 * m, rel=1e-4)


def test_uniplanar_moves_only_along_x() -> None:
    """GIVEN the uniplanar preset
    WHEN it is applied to a straight strand and to curved strands
    THEN the straight one stays in its plane X == 0, and every displacement of the curved
    ones lies along the local x axis (no y or z component)."""
    x, y = offset.uniplanar(0.004, 0.03, 0.3)
    assert y == ir.Wave()
    out = offset.apply_offsets(straight_strands(1, 500, 0.3), x, y, CENTROID_X)
    assert np.all(out.points[:, 0] == 0.0)
    assert np.abs(out.points[:, 1]).max() > 0.003
    strands = hanging_groom(30, 120)
    centroid = np.zeros(3)
    moved = offset.apply_offsets(strands, x, y, centroid)
    fx, fy, fz = offset.local_frames(strands, centroid)
    delta = moved.points.astype(np.float64) - strands.points
    along = np.abs(np.einsum("ij,ij->i", delta, fx)).max()
    float32_step = 3e-8  # the points are float32 (about 0.3 m from the origin)
    assert np.abs(np.einsum("ij,ij->i", delta, fy)).max() <= 1e-6 * along + float32_step
    assert np.abs(np.einsum("ij,ij->i", delta, fz)).max() <= 1e-6 * along + float32_step
    assert along > 0.003


def test_dished_y_is_never_negative() -> None:
    """GIVEN the dished preset at several phases
    WHEN its y wave is evaluated, and when it is applied with phase 0 to a straight strand
    THEN y >= 0 everywhere, y == x^2 / magnitude (a sinusoid on a trough), y has half x's
    period, and the strand's y offsets are >= 0."""
    m, period = 0.006, 0.04
    t = np.linspace(0.0, 0.5, 5001)
    for phase in (0.0, 0.4, -2.0, 3.0):
        x, y = offset.dished(m, period, phase)
        wx, wy = offset.wave(t, x), offset.wave(t, y)
        assert wy.min() >= -1e-15
        assert wy.max() == pytest.approx(m, rel=1e-3)
        assert wy == pytest.approx(wx**2 / m, abs=1e-12)
        assert pytest.approx(2 * x.P0) == y.P0
    x, y = offset.dished(m, period)
    out = offset.apply_offsets(straight_strands(1, 800, 0.3), x, y, CENTROID_X)
    assert out.points[:, 0].min() >= -1e-9  # y offsets (world +X)
    assert out.points[:, 0].max() == pytest.approx(m, rel=1e-3)


def test_presets_and_bad_period() -> None:
    """GIVEN the three presets
    WHEN built
    THEN they have the documented parameters, and a period <= 0 is a ValueError."""
    x, y = offset.helix(0.002, 0.05, 0.1)
    assert (x.A, x.P0, x.phi0) == (0.002, pytest.approx(20.0), 0.1)
    assert (y.A, y.P0, y.phi0) == (0.002, pytest.approx(20.0), pytest.approx(0.1 - math.pi / 2))
    x, y = offset.dished(0.002, 0.05, 0.1)
    assert (y.A, y.bias, y.P0) == (0.001, 0.001, pytest.approx(40.0))
    assert y.phi0 == pytest.approx(0.2 - math.pi / 2)
    assert set(offset.PRESETS) == {"uniplanar", "helix", "dished"}
    with pytest.raises(ValueError):
        offset.uniplanar(0.001, 0.0)


def hanging_groom(n: int, count: int, seed: int = 0) -> Strands:
    """Strands from roots on the upper half of a 10 cm sphere about the origin, leaving along
    the normal and bending down (-Y) within a few centimetres."""
    rng = np.random.default_rng(seed)
    azimuth = rng.uniform(-math.pi, math.pi, n)
    polar = rng.uniform(0.1, 1.4, n)
    normal = np.stack(
        [np.sin(polar) * np.sin(azimuth), np.cos(polar), np.sin(polar) * np.cos(azimuth)], 1
    )
    w = 1.0 - np.exp(-np.arange(count) / 15.0)
    step = (
        normal[:, None, :] * (1 - w)[None, :, None] + np.array([0.0, -1.0, 0.0]) * w[None, :, None]
    )
    step /= np.linalg.norm(step, axis=2, keepdims=True)
    pts = 0.1 * normal[:, None, :] + np.cumsum(0.002 * step, axis=1) - 0.002 * step[:, :1]
    return Strands.from_dense(
        pts, np.full(n, count), np.zeros(n), normal, np.stack([azimuth, polar], 1)
    )


def test_roots_never_move() -> None:
    """GIVEN a curved groom and random parameters whose Wave(0) is not zero
    WHEN apply_offsets runs
    THEN every root keeps its exact bits while the other vertices move."""
    strands = hanging_groom(40, 100)
    rng = np.random.default_rng(5)
    out = offset.apply_offsets(strands, random_rows(rng, 40), random_rows(rng, 40), np.zeros(3))
    roots = strands.offsets[:-1]
    assert np.array_equal(out.points[roots], strands.points[roots])
    moved = np.linalg.norm(out.points - strands.points, axis=1)
    assert np.all(moved[roots + 5] > 0)


def test_frames_are_orthonormal_along_the_tangent() -> None:
    """GIVEN a curved groom
    WHEN local_frames is computed
    THEN (x, y, z) is right-handed orthonormal at every vertex, z is the central-difference
    tangent and, where UP and z are well apart, x = normalize(UP x z)."""
    strands = hanging_groom(30, 80)
    fx, fy, fz = offset.local_frames(strands, np.zeros(3))
    for a, b in ((fx, fx), (fy, fy), (fz, fz)):
        assert np.einsum("ij,ij->i", a, b) == pytest.approx(np.ones(len(a)), abs=1e-6)
    for a, b in ((fx, fy), (fy, fz), (fz, fx)):
        assert np.abs(np.einsum("ij,ij->i", a, b)).max() < 1e-6
    assert np.abs(np.cross(fx, fy) - fz).max() < 1e-6
    p = strands.points.astype(np.float64)
    for i in range(strands.count):
        a, b = strands.offsets[i], strands.offsets[i + 1]
        tangent = np.gradient(p[a:b], axis=0)
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        assert np.abs(fz[a:b] - tangent).max() < 1e-6
        up_cross = np.cross(p[a:b], tangent)
        sine = np.linalg.norm(up_cross, axis=1) / np.linalg.norm(p[a:b], axis=1)
        good = sine > offset.SINE_HIGH + 0.01
        good &= np.cumsum(~good) == np.sum(~good)  # after the last ill-defined vertex
        up_cross /= np.linalg.norm(up_cross, axis=1, keepdims=True)
        assert good.sum() > 40
        assert np.abs(fx[a:b][good] - up_cross[good]).max() < 1e-5


def arc_through_up(count: int, tilt: float) -> tuple[Strands, np.ndarray]:
    """An arc whose tangent (sin psi, cos psi, tilt) sweeps psi from -1 to 1 rad, passing
    through (or near) UP = +Y at psi = 0 (centroid far below: UP ~ +Y everywhere)."""
    psi = np.linspace(-1.0, 1.0, count)
    r = 0.2
    pts = np.stack([-r * np.cos(psi), r * np.sin(psi), r * tilt * psi], 1)
    return make_strands([pts]), np.array([0.0, -1000.0, 0.0])


@pytest.mark.parametrize("tilt", [0.0, 0.01, -0.03])
def test_frames_do_not_flip_where_the_tangent_passes_up(tilt: float) -> None:
    """GIVEN a strand whose tangent passes through (tilt 0) or close by UP, so that
    normalize(UP x z) turns by ~180 degrees within a few vertices
    WHEN local_frames is computed
    THEN neighbouring frames differ by at most MAX_TURN (plus the tangent's own turn of
    0.005 rad per vertex: no flip), and away from UP the frame is the UP frame again on both
    sides."""
    strands, centroid = arc_through_up(401, tilt)
    fx, _, fz = offset.local_frames(strands, centroid)
    p = strands.points.astype(np.float64)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", fx[1:], fx[:-1]), -1.0, 1.0))
    assert turn.max() <= offset.MAX_TURN + 0.006
    raw = np.cross(p - centroid, fz)
    raw /= np.linalg.norm(raw, axis=1, keepdims=True)
    raw_turn = np.arccos(np.clip(np.einsum("ij,ij->i", raw[1:], raw[:-1]), -1.0, 1.0))
    if tilt == 0.0:
        assert raw_turn.max() > 3.0  # the naive frame flips
    ends = np.r_[0:100, 301:401]  # |psi| > 0.5
    assert np.abs(fx[ends] - raw[ends]).max() < 1e-5


def test_root_region_along_up_gets_the_carried_frame() -> None:
    """GIVEN a strand that leaves the scalp exactly along UP and bends away later
    WHEN local_frames is computed
    THEN the frames near the root are the anchor's frame carried back (continuous, and equal
    to the UP frame's limit: the bend plane's normal)."""
    count = 200
    s = np.arange(count) * 0.002
    bend = np.clip((s - 0.1) / 0.1, 0.0, 1.0) * (math.pi / 2)  # straight up, then bends
    step = np.stack([np.sin(bend), np.cos(bend), np.zeros(count)], 1)
    pts = np.array([0.0, 0.1, 0.0]) + np.cumsum(0.002 * step, axis=0) - 0.002 * step[0]
    fx, _, _ = offset.local_frames(make_strands([pts]), np.zeros(3))
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", fx[1:], fx[:-1]), -1.0, 1.0))
    assert turn.max() < 0.05
    assert np.abs(fx[:40] - np.array([0.0, 0.0, -1.0])).max() < 1e-5  # UP x z ~ -Z


def test_no_offset_returns_the_input_and_output_is_deterministic() -> None:
    """GIVEN zero waves, then random ones applied twice
    WHEN apply_offsets runs
    THEN zero waves return the input object; equal inputs give byte-identical points."""
    strands = hanging_groom(20, 60)
    assert offset.apply_offsets(strands, ir.Wave(), ir.Wave(), np.zeros(3)) is strands
    rows = random_rows(np.random.default_rng(2), 20)
    first = offset.apply_offsets(strands, rows, rows[::-1].copy(), np.zeros(3))
    again = offset.apply_offsets(strands, rows, rows[::-1].copy(), np.zeros(3))
    assert first.points.tobytes() == again.points.tobytes()
    assert first.points.dtype == np.float32


@pytest.mark.parametrize("gamma", [100.0, 1e4])
def test_exploding_offset_is_a_budget_error(gamma: float) -> None:
    """GIVEN a D e^(gamma (t - t0)) term that reaches kilometres (gamma 100 / m) or
    overflows to inf and NaN (gamma 1e4 / m) at the tip
    WHEN apply_offsets runs
    THEN a BudgetError names the limit (no NaN or inf points come out)."""
    w = ir.Wave(D=1.0, gamma=gamma, t0=0.0, P0=1.0, phi0=1.0)
    with pytest.raises(BudgetError, match="limit"):
        offset.apply_offsets(straight_strands(1, 50, 0.3), w, ir.Wave(), CENTROID_X)


def test_fast_sin_matches_libm() -> None:
    """GIVEN phases up to 1e4 rad
    WHEN fast_sin (the kernel's sine) is evaluated
    THEN it is within 2 ulp of numpy's sin."""
    x = np.concatenate(
        [np.random.default_rng(0).uniform(-1e4, 1e4, 20000), np.linspace(-7, 7, 5001)]
    )
    got = np.array([offset.fast_sin(v) for v in x])
    assert np.abs(got - np.sin(x)).max() <= 4.5e-16


def test_offset_strands_uses_the_curl_and_its_noise() -> None:
    """GIVEN a curl with a preset and one noise scale
    WHEN offset_strands runs
    THEN it equals apply_offsets with noise.curl_parameters; no curl (None) returns the
    input."""
    from hairc.runtime.noise import curl_parameters

    strands = hanging_groom(25, 50)
    x, y = offset.helix(0.003, 0.02)
    curl = ir.Curl(x, y, (ir.NoiseScale(4, 8, (ir.Variation("x", "phi0", 0.0, 1.0),)),), "helix")
    seed = np.random.SeedSequence(9)
    got = offset.offset_strands(strands, curl, np.zeros(3), seed)
    xp, yp = curl_parameters(curl, strands.root_map, seed)
    want = offset.apply_offsets(strands, xp, yp, np.zeros(3))
    assert np.array_equal(got.points, want.points)
    assert offset.offset_strands(strands, None, np.zeros(3), seed) is strands
