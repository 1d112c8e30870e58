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
REACH = np.array([0.075, 0.07, 0.09, 0.21, 0.1, 0.095])  # +X -X +Y -Y +Z -Z, like a head
FRAME = ScalpFrame(centroid=O, sphere_centre=O, sphere_radius=R, reach=REACH)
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
    """GIVEN the diamond (top .3, bottom -.1, front .05, back .4, left .2, right .1) on a
    regular octahedron (the same reach on every axis) WHEN roots lie along the axes, at edge
    midpoints, at a face centre, at any distance THEN the six lengths are exact, midpoints
    average two, the face centre averages three."""
    axes = unit([[0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0]])
    even = np.full(6, 0.1)
    got = diamond_lengths(DIAMOND, O + 0.07 * axes, O, even)
    assert np.allclose(got, [0.3, -0.1, 0.05, 0.4, 0.2, 0.1])
    assert np.allclose(diamond_lengths(DIAMOND, O + 0.07 * axes, O, REACH), got)
    mids = unit([[1, 1, 0], [-1, 0, -1], [0, -1, 1]]) * np.array([[0.05], [0.5], [2.0]])
    assert np.allclose(diamond_lengths(DIAMOND, O + mids, O, even), [0.25, 0.25, -0.025])
    centre = diamond_lengths(DIAMOND, O + np.array([[0.1, -0.1, 0.1]]), O, even)
    assert math.isclose(centre[0], (0.2 - 0.1 + 0.05) / 3)


def _ray_hits_triangle(d: np.ndarray, corners: np.ndarray) -> np.ndarray | None:
    """The barycentric coordinates where the ray t d (t > 0) from the origin crosses the
    triangle `corners` (3 x 3, rows), or None: Cramer's rule on t d = sum w_i c_i, sum w = 1."""
    a = np.column_stack([corners[1] - corners[0], corners[2] - corners[0], -d])
    if abs(np.linalg.det(a)) < 1e-15:
        return None
    u, v, t = np.linalg.solve(a, -corners[0])
    if t <= 0 or u < -1e-9 or v < -1e-9 or u + v > 1 + 1e-9:
        return None
    return np.array([1 - u - v, u, v])


def test_diamond_interpolates_on_the_triangle_the_central_projection_hits():
    """GIVEN the diamond's six vertices at unequal distances along the axes (a head is
    longer down its neck than across its ears) and random root directions WHEN interpolated
    THEN the length is the barycentric interpolation at the point where the ray from the
    centroid through the root crosses the one of the eight triangles it hits (found by
    intersecting the ray with all eight, not from the octant's signs), and that differs from
    the regular octahedron's |d| weights by centimetres."""
    rng = np.random.default_rng(14)
    d = rng.normal(size=(300, 3))
    got = diamond_lengths(DIAMOND, O + d, O, REACH)
    vertex = REACH[:, None] * np.array(
        [[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    )
    at = [DIAMOND.left, DIAMOND.right, DIAMOND.top, DIAMOND.bottom, DIAMOND.front, DIAMOND.back]
    triangles = [(x, y, z) for x in (0, 1) for y in (2, 3) for z in (4, 5)]
    for k in range(d.shape[0]):
        hits = [(tri, w) for tri in triangles
                if (w := _ray_hits_triangle(d[k], vertex[list(tri)])) is not None]  # fmt: skip
        assert hits, d[k]
        tri, w = hits[0]
        expected = float(w @ np.array([at[i] for i in tri]))
        assert math.isclose(got[k], expected, abs_tol=1e-12)
    regular = diamond_lengths(DIAMOND, O + d, O, np.full(6, 0.1))
    assert np.abs(got - regular).max() > 0.03


def test_the_frame_reaches_where_the_head_meets_the_axes():
    """GIVEN an ellipsoid head (semi-axes 7, 9 and 10 cm) centred off the origin, whose scalp
    is its upper half WHEN its frame is taken THEN `reach` is the ellipsoid's semi-axis
    along each axis through the centroid, to the ellipsoid's accuracy as a mesh."""
    from hairc.runtime.mesh import TriangleMesh
    from hairc.runtime.scalp import axis_reach

    n = 64
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n + 1), np.linspace(0, 2 * np.pi, 2 * n + 1))
    dirs = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), np.sin(theta) * np.cos(phi)], -1)
    c = np.array([0.003, -0.01, 0.02])
    vertices = (c + dirs * np.array([0.07, 0.09, 0.1])).reshape(-1, 3)
    idx = np.arange(vertices.shape[0]).reshape(2 * n + 1, n + 1)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int32)
    mesh = TriangleMesh(vertices=vertices, faces=faces)
    reach = axis_reach(mesh, c, 1.0)
    assert np.allclose(reach, [0.07, 0.07, 0.09, 0.09, 0.1, 0.1], atol=2e-4)
    open_top = TriangleMesh(
        vertices=vertices, faces=faces[(vertices[faces][:, :, 1] < c[1]).any(1)]
    )
    assert axis_reach(open_top, c, 0.5)[2] == 0.5  # the +Y axis leaves through the hole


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
