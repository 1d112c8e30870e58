"""Shearing (§2): fixed lengths, BSP cuts (shortest path outside the scalp sphere) and the
six-point diamond."""

from __future__ import annotations

import math

import numpy as np

from hairc import ir
from hairc.runtime.scalp import Roots, ScalpFrame
from hairc.runtime.shearing import (
    bsp_lengths,
    cut_length,
    diamond_lengths,
    strand_lengths,
)

O = np.array([0.01, 0.02, -0.01])
R = 0.09
FRAME = ScalpFrame(centroid=O, sphere_centre=O, sphere_radius=R)
DIAMOND = ir.DiamondLength(top=0.3, bottom=-0.1, front=0.05, back=0.4, left=0.2, right=0.1)


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def brute_path_2d(alpha: float, radius: float, height: float) -> float:
    """Shortest path from R (sin a, cos a) to the line z = H outside the open disc of radius R,
    by exhaustion: an arc along the circle (either way round) to T = R (sin b, cos b), then a
    straight segment from T to a point F of the line that does not enter the disc (it leaves
    T outward or tangentially: T . (F - T) >= 0); or the arc alone up to the line."""
    beta = np.concatenate([np.linspace(-np.pi, np.pi, 1441), [alpha]])
    span = radius + 3.0 * height
    w = np.linspace(-span, span, 1441)
    t = radius * np.stack([np.sin(beta), np.cos(beta)], axis=1)
    gap = np.abs(alpha - beta)
    arc = radius * np.minimum(gap, 2.0 * np.pi - gap)
    fx = w[None, :] - t[:, 0:1]
    fz = height - t[:, 1:2]
    outward = t[:, 0:1] * fx + t[:, 1:2] * fz >= -1e-12
    total = arc[:, None] + np.hypot(fx, fz)
    best = np.min(np.where(outward, total, np.inf))
    reached = t[:, 1] >= height  # the arc alone touches the plane
    if reached.any():
        best = min(best, float(arc[reached].min()))
    return float(best)


def random_case(rng):
    """A root on the sphere and a plane at signed distance -2.5R..2.5R from the centre."""
    u = unit(rng.normal(size=3))
    n = unit(rng.normal(size=3))
    offset = float(n @ O) + rng.uniform(-2.5, 2.5) * R
    return O + R * u, ir.Plane(normal=tuple(n), offset=offset)


def test_bsp_cut_equals_brute_force_shortest_path():
    """GIVEN random roots on the sphere and random planes (outside it and cutting it) WHEN cut
    THEN the length equals an exhaustive search over arc-then-segment paths in the plane of the
    normal and the root's radius (0 for roots past the plane), to the grid's precision."""
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(24):
        root, plane = random_case(rng)
        n = np.asarray(plane.normal)
        signed = n @ O - plane.offset
        m = -n if signed > 0 else n  # from the centre towards the plane
        height = abs(signed)
        u = unit(root - O)
        alpha = math.acos(float(np.clip(u @ m, -1.0, 1.0)))
        got = float(cut_length(root[None], plane, O, R)[0])
        if R * math.cos(alpha) > height:
            assert got == 0.0
            continue
        expected = brute_path_2d(alpha, R, height)
        assert got <= expected + 1e-9
        assert expected - got < 2e-4
        checked += 1
    assert checked >= 12


def test_bsp_cut_is_the_plane_distance_in_direct_view():
    """GIVEN roots whose perpendicular to the plane leaves the sphere (on the plane's side of
    the sphere) WHEN cut THEN the length is the root's distance to the plane; a root projected
    onto the sphere first (it sits 1 cm out) is measured from its projection."""
    rng = np.random.default_rng(12)
    plane = ir.Plane(normal=tuple(unit([0.2, -1.0, 0.1])), offset=-0.25)
    n = np.asarray(plane.normal)
    u = unit(rng.normal(size=(500, 3)))
    assert n @ O - plane.offset > 0  # the centre is on the +n side: the plane lies along -n
    u = u[(u @ n) <= 0.0]
    roots = O + (R + 0.01) * u
    projected = O + R * u
    expected = np.abs(projected @ n - plane.offset)
    assert np.allclose(cut_length(roots, plane, O, R), expected, rtol=0, atol=1e-12)


def test_wrapped_cut_has_a_witness_path_outside_the_sphere():
    """GIVEN roots on the far side of the sphere from the plane WHEN cut THEN the length is that
    of an explicit 3D path: the great-circle arc to the tangent point facing the plane, then the
    straight line along the normal, which ends on the plane and never enters the sphere."""
    plane = ir.Plane(normal=(0.0, 1.0, 0.0), offset=-0.2)  # the bottom of the neck
    m = np.array([0.0, -1.0, 0.0])
    rng = np.random.default_rng(13)
    u = unit(rng.normal(size=(50, 3)))
    u = u[u @ m < 0]
    length = cut_length(O + R * u, plane, O, R)
    side = unit(u - (u @ m)[:, None] * m)
    tangent = O + R * side
    arc = R * np.arccos(np.clip(np.einsum("ij,ij->i", u, side), -1, 1))
    height = float(O[1] + 0.2)
    end = tangent + height * m
    assert np.allclose(end[:, 1], -0.2)
    s = np.linspace(0, height, 50)
    segment = tangent[:, None, :] + s[None, :, None] * m
    assert np.all(np.linalg.norm(segment - O, axis=2) >= R - 1e-12)
    assert np.allclose(length, arc + height, rtol=0, atol=1e-12)


def test_roots_past_the_plane_get_no_hair():
    """GIVEN a plane cutting the sphere 3 cm above its centre WHEN roots above and below it are
    cut THEN those above (past the plane, away from the centre) get length 0 and those below a
    positive length (the distance up, or around)."""
    plane = ir.Plane(normal=(0.0, 1.0, 0.0), offset=float(O[1]) + 0.03)
    u = unit([[0, 1, 0], [0.3, 1, 0], [1, 0, 0], [0, -1, 0]])
    length = cut_length(O + R * u, plane, O, R)
    assert length[0] == 0.0 and length[1] == 0.0
    assert math.isclose(length[2], 0.03)
    assert math.isclose(length[3], 0.03 + R * math.pi / 2)


def test_bsp_tree_sends_roots_to_the_right_leaf():
    """GIVEN a tree split at x >= 0 (left side: cut to a plane 20 cm below; right side: split
    again at z >= 0 into a plane 25 cm above and one 10 cm behind) WHEN roots on the sphere's
    equator are walked down it THEN each gets its leaf's closed-form length."""
    below = ir.BspCut(ir.Plane(normal=(0.0, 1.0, 0.0), offset=float(O[1]) - 0.2))
    above = ir.BspCut(ir.Plane(normal=(0.0, 1.0, 0.0), offset=float(O[1]) + 0.25))
    behind = ir.BspCut(ir.Plane(normal=(0.0, 0.0, 1.0), offset=float(O[2]) - 0.1))
    inner = ir.BspSplit(ir.Plane(normal=(0.0, 0.0, 1.0), offset=float(O[2])), above, behind)
    split = ir.Plane(normal=(1.0, 0.0, 0.0), offset=float(O[0]))
    tree = ir.BspLength(ir.BspSplit(split, below, inner))
    a = np.radians([10.0, 100.0, 190.0, 280.0, 350.0])
    u = np.stack([np.sin(a), np.zeros(5), np.cos(a)], axis=1)  # azimuths about +Z
    roots = O + R * u
    got = bsp_lengths(tree, roots, FRAME)
    expected = []
    for x, z in zip(u[:, 0], u[:, 2], strict=True):
        if x >= 0:
            expected.append(0.2)
        elif z >= 0:
            expected.append(0.25)
        else:
            expected.append(0.1 + R * z)  # z < 0: straight back
    assert np.allclose(got, expected, rtol=0, atol=1e-12)


def test_diamond_is_exact_at_the_six_points_and_linear_between():
    """GIVEN the diamond (top .3, bottom -.1, front .05, back .4, left .2, right .1) WHEN roots
    lie along the axes, at edge midpoints, at a face centre, at any distance THEN the six
    lengths are exact, midpoints average two, the face centre averages three."""
    axes = unit([[0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0]])
    got = diamond_lengths(DIAMOND, O + 0.07 * axes, O)
    assert np.allclose(got, [0.3, -0.1, 0.05, 0.4, 0.2, 0.1])
    mids = unit([[1, 1, 0], [-1, 0, -1], [0, -1, 1]]) * np.array([[0.05], [0.5], [2.0]])
    assert np.allclose(diamond_lengths(DIAMOND, O + mids, O), [0.25, 0.25, -0.025])
    centre = diamond_lengths(DIAMOND, O + np.array([[0.1, -0.1, 0.1]]), O)
    assert math.isclose(centre[0], (0.2 - 0.1 + 0.05) / 3)


def test_diamond_matches_barycentric_interpolation_in_its_triangle():
    """GIVEN random root directions WHEN interpolated THEN the length equals the barycentric
    interpolation of the octant triangle's corner lengths, the barycentric coordinates solved
    from the projected point (3x3 linear system) rather than from |d| weights."""
    rng = np.random.default_rng(14)
    d = rng.normal(size=(200, 3))
    got = diamond_lengths(DIAMOND, O + d, O)
    for k in range(200):
        s = np.sign(d[k])
        corners = np.diag(s)  # rows: the octant's three vertices on the axes
        q = d[k] / np.abs(d[k]).sum()  # the ray's point on |x| + |y| + |z| = 1
        w = np.linalg.solve(corners.T, q)
        lengths = [
            DIAMOND.left if s[0] > 0 else DIAMOND.right,
            DIAMOND.top if s[1] > 0 else DIAMOND.bottom,
            DIAMOND.front if s[2] > 0 else DIAMOND.back,
        ]
        assert math.isclose(w.sum(), 1.0) and np.all(w >= 0)
        assert math.isclose(got[k], float(w @ lengths), abs_tol=1e-12)


def test_strand_lengths_use_the_region_or_the_style_default():
    """GIVEN two regions, one with a fixed 12 cm length and one without (the style default is
    the diamond) WHEN lengths are taken THEN the first region's roots get 0.12 and the second's
    the diamond's values, negative ones returned as they are."""
    regions = (
        ir.Region(name="a", contour=(), share=None, length=ir.FixedLength(0.12)),
        ir.Region(name="b", contour=(), share=None, length=None),
    )
    positions = O + R * unit([[0, 1, 0], [0, -1, 0], [1, 0, 0], [0, -1, 0]])
    roots = Roots(
        positions=positions,
        normals=unit(positions - O),
        region=np.array([0, 1, 1, 0], dtype=np.int16),
        azimuth=np.zeros(4),
        polar=np.zeros(4),
    )
    got = strand_lengths(roots, regions, DIAMOND, FRAME)
    assert got.dtype == np.float64
    assert np.allclose(got, [0.12, -0.1, 0.2, 0.12])
