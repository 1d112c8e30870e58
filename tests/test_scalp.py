"""The scalp (§2): frame, flattened map, regions, allocation and root sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import RUBY, third_party
from hairc import ir
from hairc.errors import InputError
from hairc.runtime.collision import build_ray_grid, outermost_hits
from hairc.runtime.head import builtin_head, load_head
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.scalp import (
    ScalpFrame,
    allocate,
    flatten,
    infer_scalp,
    region_mask,
    sample_roots,
    scalp_frame,
)


def contour(points_deg, name="r", share=None, sampling="uniform") -> ir.Region:
    pts = tuple(ir.ContourPoint(math.radians(a), math.radians(p)) for a, p in points_deg)
    return ir.Region(name=name, contour=pts, share=share, length=None, sampling=sampling)


CROWN = contour([(a, 60.0) for a in range(0, 360, 45)], name="crown")


def icosphere(centre, radius, level=4) -> TriangleMesh:
    """An outward icosphere (level 4: 5120 faces)."""
    t = (1.0 + 5.0**0.5) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t)]
    v += [(0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4)]
    f += [(11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8)]
    f += [(3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(level):
        cache: dict[tuple[int, int], int] = {}

        def mid(a, b, cache=cache):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    vv = np.array(verts) * radius + centre
    ff = np.array(faces, dtype=np.int32)
    n = np.cross(vv[ff[:, 1]] - vv[ff[:, 0]], vv[ff[:, 2]] - vv[ff[:, 0]])
    flip = np.einsum("ij,ij->i", n, vv[ff].mean(axis=1) - centre) < 0
    ff[flip] = ff[flip][:, ::-1]
    return TriangleMesh(vertices=vv, faces=ff)


# ---------------------------------------------------------------- the flattened map
def test_flatten_closed_form_directions():
    """GIVEN points on the axes about a centroid WHEN flattened THEN the front is azimuth 0,
    the character's left +pi/2, the back pi, and the top polar 0, the horizon pi/2."""
    c = np.array([0.1, 0.2, 0.3])
    p = c + np.array([[0, 0, 1], [1, 0, 0], [0, 0, -1], [0, 1, 0], [-1, 0, 0], [0, -2, 0.0]])
    az, polar = flatten(p, c)
    assert np.allclose(az[[0, 1, 2, 4]], [0.0, math.pi / 2, math.pi, -math.pi / 2])
    assert np.allclose(polar, [math.pi / 2] * 3 + [0.0, math.pi / 2, math.pi])


def test_crown_contour_is_the_polar_circle():
    """GIVEN a crown contour at polar 60 degrees at 8 azimuths 0..315 WHEN masking a grid of map
    points THEN exactly those below 60 degrees (all azimuths) are inside: the edge from 315 to
    0 degrees closes the short way and each edge keeps polar 60 degrees."""
    az, polar = np.meshgrid(np.radians(np.arange(-180, 180, 7.5)), np.radians([0, 30, 59, 61, 90]))
    mask = region_mask(CROWN, az, polar)
    assert mask.shape == az.shape
    assert mask[:3].all() and not mask[3:].any()


def test_region_away_from_the_top_is_its_azimuth_polar_box():
    """GIVEN a 4-point contour (30, 40), (60, 40), (60, 80), (30, 80) degrees WHEN masking random
    map points THEN a point is inside iff 30 < azimuth < 60 and 40 < polar < 80 (edges of
    constant azimuth and constant polar interpolate exactly), away from the boundary."""
    region = contour([(30, 40), (60, 40), (60, 80), (30, 80)])
    rng = np.random.default_rng(0)
    az = rng.uniform(-math.pi, math.pi, 20000)
    polar = rng.uniform(0, math.pi * 0.9, 20000)
    a, p = np.degrees(az), np.degrees(polar)
    expected = (a > 30) & (a < 60) & (p > 40) & (p < 80)
    clear = (np.abs(a - 30) > 0.5) & (np.abs(a - 60) > 0.5) & (np.abs(p - 40) > 0.5)
    clear &= np.abs(p - 80) > 0.5
    assert np.array_equal(region_mask(region, az, polar)[clear], expected[clear])
    reversed_region = contour([(30, 80), (60, 80), (60, 40), (30, 40)])
    assert np.array_equal(region_mask(reversed_region, az, polar), region_mask(region, az, polar))


def test_region_across_the_back_seam_wraps():
    """GIVEN a contour from azimuth 160 to -160 degrees (through the back) WHEN masking THEN
    the back (180 degrees) at polar 90 is inside and the front is not."""
    region = contour([(160, 70), (-160, 70), (-160, 110), (160, 110)])
    az = np.radians([180.0, -175.0, 175.0, 0.0, 90.0])
    mask = region_mask(region, az, np.radians([90.0] * 5))
    assert mask.tolist() == [True, True, True, False, False]


# ---------------------------------------------------------------- the frame
def test_builtin_frame_centres_the_cranium():
    """GIVEN the built-in head WHEN its scalp frame is taken THEN the centroid lies within 2 cm
    of the origin (the cranium's centre), the sphere radius is 8-10 cm, and the crown is at
    polar angle below 10 degrees."""
    mesh = builtin_head()
    frame = scalp_frame(mesh)
    assert np.linalg.norm(frame.centroid) < 0.02
    assert 0.08 < frame.sphere_radius < 0.1
    crown = mesh.vertices[mesh.vertices[:, 1].argmax()]
    assert flatten(crown[None], frame.centroid)[1][0] < math.radians(10)


def test_frame_of_a_sphere_is_the_sphere():
    """GIVEN an icosphere (radius 0.09 about c) with a scalp mask on its upper half, and again
    without a mask (inferred) WHEN framed THEN the centre is c and the radius 0.09 within the
    facets' sagitta."""
    c = np.array([0.02, 1.5, -0.01])
    mesh = icosphere(c, 0.09)
    upper = mesh.vertices[mesh.faces].mean(axis=1)[:, 1] > c[1]
    for m in (TriangleMesh(mesh.vertices, mesh.faces, upper), mesh):
        frame = scalp_frame(m)
        assert np.linalg.norm(frame.sphere_centre - c) < 0.002
        assert abs(frame.sphere_radius - 0.09) < 0.002
        assert np.array_equal(frame.centroid, frame.sphere_centre)


def test_inferred_cranium_of_the_ruby_head():
    """GIVEN the Ruby head (open, 48 cm wide in metres at scale 0.01, no mask) WHEN framed THEN
    the inferred cranium contains the crown, not the face, and the centroid is enclosed by the
    head: rays up, back, left and right from it all hit the mesh."""
    mesh = load_head(ir.MeshHead(path=str(third_party(*RUBY)), scale=0.01))
    mask = infer_scalp(mesh)
    centre = mesh.vertices[mesh.faces].mean(axis=1)
    assert mask[centre[:, 1].argmax()]
    assert not mask[centre[:, 2].argmax()]
    frame = scalp_frame(mesh)
    assert mesh.vertices[:, 1].max() - 0.4 < frame.centroid[1] < mesh.vertices[:, 1].max() - 0.2
    grid = build_ray_grid(mesh, frame.centroid, 64)
    rays = np.array([[0, 1, 0], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 0.7, 0.7]], float)
    t, _ = outermost_hits(grid, rays / np.linalg.norm(rays, axis=1, keepdims=True))
    assert np.all(t > 0.1)


# ---------------------------------------------------------------- allocation
def test_allocation_shares_then_area_with_largest_remainder():
    """GIVEN shares (0.25, None, None) with areas (_, 1, 3) WHEN 10 hairs are allocated THEN
    exact counts (2.5, 1.875, 5.625) round by largest remainder to (2, 2, 6)."""
    regions = (contour([(0, 1)] * 3, share=0.25), contour([(0, 1)] * 3), contour([(0, 1)] * 3))
    assert allocate(10, regions, np.array([9.0, 1.0, 3.0])).tolist() == [2, 2, 6]
    assert allocate(7, regions[1:], np.array([1.0, 1.0])).tolist() == [4, 3]  # tie: earlier
    only = (contour([(0, 1)] * 3, share=0.2), contour([(0, 1)] * 3, share=0.6))
    assert allocate(8, only, np.array([1.0, 1.0])).tolist() == [2, 6]  # normalised


# ---------------------------------------------------------------- roots
@pytest.fixture(scope="module")
def builtin():
    mesh = builtin_head()
    return mesh, scalp_frame(mesh)


def test_uniform_roots_lie_on_the_visible_scalp_inside_their_region(builtin):
    """GIVEN the built-in head and a crown region WHEN 20,000 uniform roots are sampled THEN
    there are exactly 20,000, all on scalp faces (on their triangle's plane), inside the crown,
    with unit outward normals, and each is the outermost surface along its ray from the
    centroid (exact ray casting)."""
    mesh, frame = builtin
    roots = sample_roots(mesh, frame, (CROWN,), 20_000, np.random.default_rng(1))
    assert roots.count == 20_000 and roots.positions.dtype == np.float64
    assert roots.region.dtype == np.int16 and np.all(roots.region == 0)
    assert mesh.scalp[roots.face].all()
    a = mesh.vertices[mesh.faces[roots.face, 0]]
    off = np.einsum("ij,ij->i", roots.positions - a, mesh.face_normals()[roots.face])
    assert np.abs(off).max() < 1e-12
    assert region_mask(CROWN, roots.azimuth, roots.polar).all()
    az, polar = flatten(roots.positions, frame.centroid)
    assert np.array_equal(az, roots.azimuth) and np.array_equal(polar, roots.polar)
    assert np.allclose(np.linalg.norm(roots.normals, axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", roots.normals, mesh.face_normals()[roots.face]) > 0.7)
    ray = roots.positions - frame.centroid
    r = np.linalg.norm(ray, axis=1)
    t, _ = outermost_hits(build_ray_grid(mesh, frame.centroid, 128), ray / r[:, None])
    assert np.all(t <= r + 1e-5)


def test_uniform_roots_are_uniform_by_area(builtin):
    """GIVEN the crown region WHEN 40,000 roots are sampled THEN the count in each of 8 azimuth
    sectors matches its share of the scalp area inside the crown (estimated independently from
    the faces' areas) within 4 standard deviations, and Pearson's chi-square over the sectors
    passes at p = 0.001."""
    mesh, frame = builtin
    roots = sample_roots(mesh, frame, (CROWN,), 40_000, np.random.default_rng(2))
    centre = mesh.vertices[mesh.faces].mean(axis=1)
    az, polar = flatten(centre, frame.centroid)
    inside = mesh.scalp & (polar < math.radians(60))
    area = mesh.face_areas()
    sector = lambda a: np.floor((a + math.pi) / (math.pi / 4)).astype(int) % 8  # noqa: E731
    expected = np.bincount(sector(az[inside]), weights=area[inside], minlength=8)
    expected /= expected.sum()
    got = np.bincount(sector(roots.azimuth), minlength=8) / roots.count
    sigma = np.sqrt(expected * (1 - expected) / roots.count)
    assert np.all(np.abs(got - expected) < 4 * sigma + 0.002)
    # Pearson's chi-square over the 8 patches (7 degrees of freedom; 24.3 is p = 0.001)
    observed = got * roots.count
    predicted = expected * roots.count
    assert np.sum((observed - predicted) ** 2 / predicted) < 24.3


def test_roots_split_by_share_and_area(builtin):
    """GIVEN a front region with share 0.2 and left/right halves (share None) of the crown WHEN
    10,000 hairs are sampled THEN front gets 2,000 and the symmetric halves split the other
    8,000 nearly evenly; roots are grouped by region in order."""
    mesh, frame = builtin
    front = contour([(-40, 70), (40, 70), (40, 95), (-40, 95)], name="front", share=0.2)
    left = contour([(0, 0.1), (0, 60), (90, 60), (179.9, 60), (179.9, 0.1)], name="left")
    right = contour([(0, 0.1), (0, 60), (-90, 60), (-179.9, 60), (-179.9, 0.1)], name="right")
    roots = sample_roots(mesh, frame, (front, left, right), 10_000, np.random.default_rng(3))
    counts = np.bincount(roots.region, minlength=3)
    assert counts[0] == 2000 and counts.sum() == 10_000
    assert abs(counts[1] - counts[2]) < 200
    assert np.all(np.diff(roots.region) >= 0)
    assert np.all(roots.positions[roots.region == 1, 0] > 0)
    assert np.all(roots.positions[roots.region == 2, 0] < 0)


def test_no_roots_under_overlapping_geometry():
    """GIVEN a sphere scalp under a floating disc (not scalp) that covers polar < 20 degrees
    WHEN roots are sampled over the whole upper half THEN none lies under the disc (their ray
    from the centroid would hit it first), and roots elsewhere still fill the region."""
    c = np.zeros(3)
    sphere = icosphere(c, 0.09)
    angle = np.arange(32) * 2.0 * np.pi / 32
    rim = 0.12 * math.tan(math.radians(22))
    ring = np.stack([rim * np.sin(angle), np.full(32, 0.12), rim * np.cos(angle)], axis=1)
    disc_v = np.concatenate([[[0.0, 0.12, 0.0]], ring])
    disc_f = np.stack([np.zeros(32, int), 1 + np.arange(32), 1 + (np.arange(32) + 1) % 32], 1)
    n = sphere.vertices.shape[0]
    mesh = TriangleMesh(
        vertices=np.concatenate([sphere.vertices, disc_v]),
        faces=np.concatenate([sphere.faces, disc_f + n]).astype(np.int32),
        scalp=np.concatenate([np.ones(sphere.faces.shape[0], bool), np.zeros(32, bool)]),
    )
    frame = ScalpFrame(centroid=c, sphere_centre=c, sphere_radius=0.09, reach=np.full(6, 0.09))
    half = contour([(a, 89.0) for a in range(0, 360, 30)])
    roots = sample_roots(mesh, frame, (half,), 5000, np.random.default_rng(4))
    assert roots.count == 5000
    assert roots.polar.min() > math.radians(20)
    assert np.all(np.abs(np.linalg.norm(roots.positions, axis=1) - 0.09) < 0.001)


def test_poisson_roots_keep_their_distance(builtin):
    """GIVEN the crown WHEN 8,000 roots are sampled uniformly and as Poisson disks THEN the
    Poisson roots are all at least 0.5 sqrt(A / n) apart (A the crown's area) while uniform
    roots come far closer; both are exact in count and inside the crown."""
    mesh, frame = builtin
    poisson = contour([(a, 60.0) for a in range(0, 360, 45)], sampling="poisson")
    n = 8000
    centre = mesh.vertices[mesh.faces].mean(axis=1)
    inside = mesh.scalp & (flatten(centre, frame.centroid)[1] < math.radians(60))
    spacing = math.sqrt(mesh.face_areas()[inside].sum() / n)

    def nearest(p):
        d2 = ((p[:400, None, :] - p[None, :, :]) ** 2).sum(axis=2)
        d2[np.arange(400), np.arange(400)] = np.inf
        return np.sqrt(d2.min(axis=1))

    blue = sample_roots(mesh, frame, (poisson,), n, np.random.default_rng(5))
    white = sample_roots(mesh, frame, (CROWN,), n, np.random.default_rng(5))
    assert blue.count == n and region_mask(poisson, blue.azimuth, blue.polar).all()
    assert nearest(blue.positions).min() > 0.5 * spacing
    assert nearest(white.positions).min() < 0.1 * spacing


def test_roots_are_deterministic_per_seed(builtin):
    """GIVEN the same seed twice and another seed WHEN sampling uniform and Poisson roots THEN
    the same seed gives byte-identical arrays and another seed different ones."""
    mesh, frame = builtin
    regions = (CROWN, contour([(-40, 70), (40, 70), (40, 95), (-40, 95)], sampling="poisson"))
    a = sample_roots(mesh, frame, regions, 3000, np.random.default_rng(9))
    b = sample_roots(mesh, frame, regions, 3000, np.random.default_rng(9))
    c = sample_roots(mesh, frame, regions, 3000, np.random.default_rng(10))
    for name in ("positions", "normals", "region", "azimuth", "polar", "face"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()
    assert not np.array_equal(a.positions, c.positions)


def test_empty_and_impossible_requests():
    """GIVEN zero hairs, a region off the scalp with an explicit share, and only regions off
    the scalp WHEN sampling THEN zero hairs give no roots, hairs allotted to a region with no
    visible scalp are an InputError naming the region, and so is having nowhere to grow."""
    mesh = builtin_head()
    frame = scalp_frame(mesh)
    assert sample_roots(mesh, frame, (CROWN,), 0, np.random.default_rng(0)).count == 0
    chin = contour([(-20, 150), (20, 150), (20, 160), (-20, 160)], name="chin", share=0.5)
    with pytest.raises(InputError, match="chin"):
        sample_roots(mesh, frame, (CROWN, chin), 100, np.random.default_rng(0))
    throat = contour([(-20, 150), (20, 150), (20, 160), (-20, 160)], name="throat")
    with pytest.raises(InputError, match="no scalp region covers visible scalp"):
        sample_roots(mesh, frame, (throat,), 100, np.random.default_rng(0))
