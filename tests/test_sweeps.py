"""Original sweeps for pliability (§3.4): tangents, arc-length lookup, matching, import."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hairc import ir
from hairc.errors import InputError
from hairc.runtime.formats.cyhair import write_cyhair
from hairc.runtime.sweeps import (
    build_sweep,
    clean_curves,
    control_tangents,
    load_sweep_curves,
    match_index,
    match_nearest,
    sweep_curves,
    tangent_at,
    transform_curves,
)


def helix(n: int, turns: float = 1.0, radius: float = 0.05, pitch: float = 0.1) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi * turns, n)
    return np.stack([radius * np.cos(t), radius * np.sin(t), pitch * t / (2 * np.pi)], axis=1)


def test_control_tangents_are_central_differences_one_sided_at_the_ends():
    """GIVEN two curves (a helix sampled unevenly and a 2-point segment)
    WHEN control tangents are estimated
    THEN inner tangents are unit(P[k+1] - P[k-1]), end tangents unit(P[1]-P[0]) and
    unit(P[n-1]-P[n-2]), and on the helix they approach the analytic tangent."""
    h = helix(60)
    seg = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    pts = np.concatenate([h, seg])
    offs = np.array([0, 60, 62])
    t = control_tangents(pts, offs)

    def unit(v: np.ndarray) -> np.ndarray:
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    np.testing.assert_allclose(t[1:59], unit(h[2:] - h[:-2]), atol=1e-12)
    np.testing.assert_allclose(t[0], unit(h[1] - h[0]), atol=1e-12)
    np.testing.assert_allclose(t[59], unit(h[59] - h[58]), atol=1e-12)
    np.testing.assert_allclose(t[60:], [[0, 0, 1], [0, 0, 1]], atol=1e-12)
    s = np.linspace(0.0, 2 * np.pi, 60)
    exact = unit(np.stack([-0.05 * np.sin(s), 0.05 * np.cos(s), np.full(60, 0.1 / (2 * np.pi))], 1))
    assert np.max(np.linalg.norm(t[1:59] - exact[1:59], axis=1)) < 2e-3


def test_tangent_at_interpolates_linearly_in_distance_proportional_arc_length():
    """GIVEN a 3-point bent curve (0,0,0) -> (1,0,0) -> (1,2,0)
    WHEN the tangent is looked up at arc lengths 0, 0.5, 1, 2, 3 and beyond
    THEN at control points it is the control tangent; at s = 0.5 (halfway along the first
    segment by distance) it is unit(average of the two tangents); past the end the last one."""
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 2.0, 0]])
    c = sweep_curves(pts, np.array([0, 3]))
    np.testing.assert_allclose(c.arc, [0.0, 1.0, 3.0])
    t0, t1, t2 = c.tangents
    s = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 7.0, -1.0])
    got = tangent_at(c, np.zeros(len(s), int), s)
    mid01 = (t0 + t1) / np.linalg.norm(t0 + t1)
    mid12 = (t1 + t2) / np.linalg.norm(t1 + t2)
    expect = np.array([t0, mid01, t1, mid12, t2, t2, t0])
    np.testing.assert_allclose(got, expect, atol=1e-12)


def test_clean_curves_drops_placeholders_and_duplicate_points():
    """GIVEN curves with a 1-point placeholder, an empty curve, a repeated point and a curve
    that collapses to one point
    WHEN cleaned for sweeps
    THEN only curves with >= 2 distinct points remain, without consecutive duplicates."""
    pts = np.array(
        [[0, 0, 0], [5, 5, 5], [0, 0, 0], [0, 0, 0], [1, 0, 0], [2, 2, 2], [2, 2, 2]], float
    )
    offs = np.array([0, 1, 1, 5, 7])  # [1 point], [], [5, 0, 0 (again), 1], [2, 2 (again)]
    p, o = clean_curves(pts, offs)
    np.testing.assert_array_equal(o, [0, 3])
    np.testing.assert_array_equal(p, [[5, 5, 5], [0, 0, 0], [1, 0, 0]])
    with pytest.raises(InputError):
        sweep_curves(pts[:1], np.array([0, 1]))


def test_nearest_matching_equals_brute_force():
    """GIVEN 3,000 roots and 700 curve roots, clustered and with duplicates and far outliers
    WHEN matched with the grid hash
    THEN each root gets the curve of smallest distance (lowest index on ties), as brute force."""
    rng = np.random.default_rng(3)
    curve_roots = np.concatenate(
        [rng.normal(size=(500, 3)) * 0.1, rng.normal(size=(190, 3)) * 0.001 + 0.3,
         np.zeros((5, 3)), np.full((5, 3), 0.0)]
    )  # fmt: skip
    roots = np.concatenate([rng.normal(size=(2990, 3)) * 0.12, rng.normal(size=(10, 3)) * 5.0])
    got = match_nearest(roots, curve_roots)
    d2 = ((roots[:, None, :] - curve_roots[None, :, :]) ** 2).sum(-1)
    expect = np.argmin(d2, axis=1)  # argmin takes the first (lowest) index on ties
    np.testing.assert_array_equal(got, expect)


def test_nearest_matching_scales_to_50k_roots_and_5k_curves():
    """GIVEN 50,000 roots and 5,000 curve roots on a sphere
    WHEN matched
    THEN it takes well under a second after compilation, and a sample agrees with brute force."""
    rng = np.random.default_rng(4)

    def sphere(n: int) -> np.ndarray:
        v = rng.normal(size=(n, 3))
        return 0.1 * v / np.linalg.norm(v, axis=1, keepdims=True)

    roots, curve_roots = sphere(50_000), sphere(5_000)
    match_nearest(roots[:10], curve_roots)  # compile
    t0 = time.perf_counter()
    got = match_nearest(roots, curve_roots)
    assert time.perf_counter() - t0 < 1.0
    sample = rng.choice(50_000, 500, replace=False)
    d2 = ((roots[sample, None, :] - curve_roots[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(got[sample], np.argmin(d2, axis=1))


def test_index_matching_cycles_through_curves():
    """GIVEN 7 strands and 3 curves
    WHEN matched by index
    THEN strand i takes curve i mod 3."""
    np.testing.assert_array_equal(match_index(7, 3), [0, 1, 2, 0, 1, 2, 0])


def test_imported_sweep_applies_scale_flips_and_transform(tmp_path):
    """GIVEN a cyHair file with two curves in centimetres
    WHEN imported with scale 0.01, flip ("z",) and a translation of (0, 1, 0)
    THEN the world curves are (x, y, -z) / 100 + (0, 1, 0), tangents and arc lengths follow,
    and build_sweep matches each root to the nearest curve root."""
    a = helix(20, radius=5.0, pitch=10.0)
    b = np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 20.0, 5.0]]) + [30.0, 0, 0]
    path = tmp_path / "s.hair"
    pts = np.concatenate([a, b]).astype(np.float32)
    write_cyhair(path, pts, np.array([0, 20, 23]))
    tr = (1.0, 0, 0, 0.0, 0, 1.0, 0, 1.0, 0, 0, 1.0, 0.0, 0, 0, 0, 1.0)
    sweep = ir.CurveSweep(
        path=str(path), format="cyhair", scale=0.01, flip=("z",), transform=tr, match="nearest"
    )
    curves = load_sweep_curves(sweep)
    expect = pts.astype(np.float64) * 0.01 * [1.0, 1.0, -1.0] + [0.0, 1.0, 0.0]
    np.testing.assert_allclose(curves.points, expect, atol=1e-7)
    np.testing.assert_allclose(curves.lengths[1], 0.1 + math.hypot(0.1, 0.05), rtol=1e-6)
    np.testing.assert_allclose(curves.tangents[20], [0.0, 1.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(transform_curves(pts, 0.01, ("z",), tr), expect, atol=1e-7)
    roots = np.array([[0.29, 1.0, 0.0], [0.05, 1.0, 0.0], [0.3, 1.01, 0.0]])
    packed = build_sweep(sweep, roots)
    assert packed is not None
    np.testing.assert_array_equal(packed.strand_curve, [1, 0, 1])
    assert build_sweep(ir.StraightSweep(), roots) is None
