"""Hair-head collision (§3.2): the spherical depth map, push_out and exact outermost rays."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from conftest import RUBY, third_party
from hairc import ir
from hairc.runtime.collision import (
    BOUND_COLS,
    BOUND_ROWS,
    _cell_bound,
    build_depth_map,
    build_ray_grid,
    depth_at,
    depth_bound,
    depth_lookup,
    outermost_hits,
    push_out,
    push_out_point,
)
from hairc.runtime.head import builtin_head, load_head
from hairc.runtime.mesh import TriangleMesh
from meshes import winding_numbers

CENTRE = np.array([0.0, -0.005, -0.008])


@njit(cache=True)
def brute_outermost(vertices, faces, origin, directions):
    """Distance along each ray to its farthest triangle hit (0 if none), testing every triangle
    (Möller-Trumbore, written out here independently of the binned caster)."""
    out = np.zeros(directions.shape[0])
    ox, oy, oz = origin[0], origin[1], origin[2]
    for k in range(directions.shape[0]):
        dx, dy, dz = directions[k, 0], directions[k, 1], directions[k, 2]
        best = 0.0
        for t in range(faces.shape[0]):
            i, j, m = faces[t, 0], faces[t, 1], faces[t, 2]
            ax, ay, az = vertices[i, 0], vertices[i, 1], vertices[i, 2]
            e1x, e1y, e1z = vertices[j, 0] - ax, vertices[j, 1] - ay, vertices[j, 2] - az
            e2x, e2y, e2z = vertices[m, 0] - ax, vertices[m, 1] - ay, vertices[m, 2] - az
            hx, hy, hz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
            det = e1x * hx + e1y * hy + e1z * hz
            if det == 0.0:
                continue
            sx, sy, sz = ox - ax, oy - ay, oz - az
            u = (sx * hx + sy * hy + sz * hz) / det
            qx, qy, qz = sy * e1z - sz * e1y, sz * e1x - sx * e1z, sx * e1y - sy * e1x
            v = (dx * qx + dy * qy + dz * qz) / det
            if u < 0.0 or u > 1.0 or v < 0.0 or u + v > 1.0:
                continue
            best = max(best, (e2x * qx + e2y * qy + e2z * qz) / det)
        out[k] = best
    return out


def random_directions(n, seed):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def uv_sphere(centre, radius, rings=48, sectors=96) -> TriangleMesh:
    """A closed, outward UV sphere whose seam lies on the map's azimuth seam (-Z)."""
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    phi = -np.pi + np.arange(sectors) * 2.0 * np.pi / sectors
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], -1).reshape(-1, 3)
    v = np.concatenate([[[0.0, 1.0, 0.0]], ring, [[0.0, -1.0, 0.0]]]) * radius + centre
    idx = 1 + np.arange((rings - 1) * sectors).reshape(rings - 1, sectors)
    nxt = np.roll(idx, -1, axis=1)
    faces = [np.stack([np.zeros(sectors, int), nxt[0], idx[0]], 1)]
    faces.append(np.stack([idx[:-1], nxt[:-1], nxt[1:]], -1).reshape(-1, 3))
    faces.append(np.stack([idx[:-1], nxt[1:], idx[1:]], -1).reshape(-1, 3))
    faces.append(np.stack([np.full(sectors, len(v) - 1), idx[-1], nxt[-1]], 1))
    f = np.concatenate(faces)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    flip = np.einsum("ij,ij->i", n, v[f].mean(axis=1) - centre) < 0
    f[flip] = f[flip][:, ::-1]
    return TriangleMesh(vertices=v, faces=f.astype(np.int32))


def test_outermost_hits_equal_brute_force():
    """GIVEN the built-in head and random rays from inside WHEN the binned caster answers THEN
    its distances equal testing every triangle, and its triangle lies at that distance."""
    mesh = builtin_head()
    grid = build_ray_grid(mesh, CENTRE, 128)
    d = random_directions(150, 1)
    t, face = outermost_hits(grid, d)
    expected = brute_outermost(mesh.vertices, mesh.faces, CENTRE, d)
    assert np.allclose(t, expected, rtol=0, atol=1e-12)
    assert np.all(face >= 0)
    hit = CENTRE + t[:, None] * d
    plane = mesh.vertices[mesh.faces[face, 0]]
    assert np.allclose(np.einsum("ij,ij->i", hit - plane, mesh.face_normals()[face]), 0, atol=1e-9)


def test_depth_map_never_underestimates_and_stays_tight():
    """GIVEN the built-in head WHEN its depth map (res 256) is looked up in random directions
    THEN the depth is >= the exact outermost hit everywhere, exceeding it by under 2.5 mm at the
    median (the conservative margin of about one cell)."""
    mesh = builtin_head()
    depth_map = build_depth_map(mesh, CENTRE, 256)
    assert depth_map.depth.shape == (256, 512) and depth_map.depth.dtype == np.float32
    d = random_directions(4000, 2)
    t, _ = outermost_hits(build_ray_grid(mesh, CENTRE, 256), d)
    over = depth_at(depth_map, CENTRE + 0.05 * d).astype(np.float64) - t
    assert over.min() >= 0.0
    assert np.median(over) < 0.0025


def test_sphere_depth_is_its_radius_at_poles_and_seam():
    """GIVEN a UV sphere of radius 0.1 about the map centre, its seam on the azimuth seam WHEN
    the map (res 64) is read in every cell and looked up at the poles and across the seam THEN
    every cell holds between R and R (1 + 2 cell angles): no cell is left empty."""
    centre = np.array([0.01, 0.02, -0.03])
    mesh = uv_sphere(centre, 0.1)
    depth_map = build_depth_map(mesh, centre, 64)
    delta = math.pi / 64
    assert depth_map.depth.min() >= 0.1 * math.cos(math.pi / 96)  # a chord's depth
    assert depth_map.depth.max() <= 0.1 * (1.0 + 2.0 * delta)
    probes = np.array(
        [[0, 1, 0], [0, -1, 0], [0, 0, -1], [1e-4, 0, -1], [-1e-4, 0, -1], [0.01, 0.99, 0.0]]
    )
    probes = probes / np.linalg.norm(probes, axis=1, keepdims=True)
    looked = depth_at(depth_map, centre + 0.03 * probes)
    assert np.all(looked >= 0.1 * math.cos(math.pi / 96)) and np.all(looked < 0.1 * 1.1)


def test_triangle_straddling_the_seam_fills_both_sides_only_there():
    """GIVEN one quad behind the centre (z = -0.1, |x| <= 0.01, |y| <= 0.01) crossing the
    azimuth seam WHEN mapped THEN directions through it on either side of the seam see it
    (depth >= the plane's distance) and the front of the map stays empty."""
    v = np.array(
        [[-0.01, -0.01, -0.1], [0.01, -0.01, -0.1], [0.01, 0.01, -0.1], [-0.01, 0.01, -0.1]]
    )
    mesh = TriangleMesh(vertices=v, faces=np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32))
    depth_map = build_depth_map(mesh, np.zeros(3), 128)
    through = np.array([[0.005, 0.0, -0.1], [-0.005, 0.0, -0.1], [0.0, 0.005, -0.1]])
    assert np.all(depth_at(depth_map, through * 0.5) >= np.linalg.norm(through, axis=1))
    front = np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    assert np.all(depth_at(depth_map, front) == 0.0)


def test_push_out_moves_inside_points_along_their_ray_to_depth_plus_margin():
    """GIVEN points inside and outside the head WHEN pushed out with a 0.5 mm margin THEN each
    moved point keeps its direction from the centre and ends at depth + margin; the others are
    unchanged."""
    mesh = builtin_head()
    depth_map = build_depth_map(mesh, CENTRE, 128)
    d = random_directions(2000, 3)
    r = np.random.default_rng(4).uniform(0.0, 0.25, size=2000)
    points = CENTRE + r[:, None] * d
    pushed = push_out(depth_map, points, 0.0005)
    depth = depth_at(depth_map, points).astype(np.float64)
    moved = r < depth + 0.0005
    assert moved.any() and (~moved).any()
    assert np.array_equal(pushed[~moved], points[~moved])
    new_r = np.linalg.norm(pushed - CENTRE, axis=1)
    assert np.allclose(new_r[moved], depth[moved] + 0.0005, rtol=1e-9)
    assert np.allclose((pushed - CENTRE)[moved] / new_r[moved, None], d[moved], atol=1e-12)


def test_no_point_stays_inside_the_closed_builtin_head():
    """GIVEN random points in the built-in head's bounding box WHEN pushed out (res 128, no
    margin) THEN the winding number of the head at every pushed point is 0: all are outside."""
    mesh = builtin_head()
    depth_map = build_depth_map(mesh, CENTRE, 128)
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    points = np.random.default_rng(5).uniform(lo, hi, size=(150, 3))
    inside_before = winding_numbers(mesh.vertices, mesh.faces, points) > 0.5
    pushed = push_out(depth_map, points, 0.0)
    assert inside_before.sum() > 30
    assert np.all(np.abs(winding_numbers(mesh.vertices, mesh.faces, pushed)) < 0.01)


def test_pushed_points_clear_the_open_ruby_head():
    """GIVEN the open Ruby head (metres) and points in its cranium WHEN pushed out THEN each
    lies beyond the true outermost surface along its ray from the centre (exact ray-triangle
    intersection against every triangle)."""
    mesh = load_head(ir.MeshHead(path=str(third_party(*RUBY)), scale=0.01))
    centre = np.array([0.0, 0.9, -0.03])
    depth_map = build_depth_map(mesh, centre, 128)
    d = random_directions(300, 6)
    d[:, 1] = np.abs(d[:, 1])  # the upper half: the cranium, forehead and ears
    points = centre + np.random.default_rng(7).uniform(0.0, 0.35, size=300)[:, None] * d
    pushed = push_out(depth_map, points, 0.0)
    true_r = brute_outermost(mesh.vertices, mesh.faces, centre, d)
    assert (true_r > 0).all()
    assert np.all(np.linalg.norm(pushed - centre, axis=1) >= true_r)


@njit
def _kernel_many(points, centre, depth, bound, margin, outside):
    out = np.empty_like(points)
    for k in range(points.shape[0]):
        x, y, z = push_out_point(
            points[k, 0], points[k, 1], points[k, 2], centre, depth, bound, margin, outside
        )
        out[k, 0], out[k, 1], out[k, 2] = x, y, z
    return out


def test_push_out_kernel_matches_push_out_inside_numba():
    """GIVEN the scalar numba kernel (the one the tracer inlines) called from another njit
    function WHEN run over points (including the centre itself) THEN it equals push_out; the
    centre leaves along +Y."""
    mesh = builtin_head()
    depth_map = build_depth_map(mesh, CENTRE, 64)
    points = CENTRE + np.random.default_rng(8).normal(scale=0.06, size=(500, 3))
    points[0] = CENTRE
    d64 = depth_map.depth.astype(np.float64)
    got = _kernel_many(points, CENTRE, d64, depth_bound(d64), 0.001, float(d64.max()) + 0.001)
    assert np.array_equal(got, push_out(depth_map, points, 0.001))
    assert got[0, 0] == CENTRE[0] and got[0, 2] == CENTRE[2] and got[0, 1] > CENTRE[1] + 0.05
    # the coarse bound only spares lookups: with no bound at all (inf) every point moves the same
    no_bound = np.full_like(depth_bound(d64), np.inf)
    assert np.array_equal(_kernel_many(points, CENTRE, d64, no_bound, 0.001, 1.0), got)


@njit
def _lookups_and_bounds(directions, depth, bound):
    out = np.empty((directions.shape[0], 2))
    for k in range(directions.shape[0]):
        dx, dy, dz = directions[k, 0], directions[k, 1], directions[k, 2]
        rad = math.sqrt(dx * dx + dy * dy + dz * dz)
        out[k, 0] = depth_lookup(dx, dy, dz, rad, depth)
        out[k, 1] = _cell_bound(dx, dy, dz, rad, bound)
    return out


def test_depth_bound_is_never_below_a_lookup():
    """GIVEN the built-in head's depth map at two resolutions
    WHEN directions are drawn at random, on the bound's cell edges (polar and azimuthal),
    at the seam behind the head (azimuth +-pi, dx = +-0), near the poles and on the axes
    THEN no bilinear lookup exceeds the bound of the direction's cell (so a point beyond the
    bound needs no lookup), and the bound is not loose: at most 15 % above the lookups' mean
    over its cell."""
    mesh = builtin_head()
    rng = np.random.default_rng(5)
    d = [random_directions(200_000, 9)]
    c = np.linspace(-1.0, 1.0, BOUND_ROWS + 1)  # cos(polar) on the row edges
    az = np.linspace(-math.pi, math.pi, 4 * BOUND_COLS + 1)
    cc, aa = np.meshgrid(c, az, indexing="ij")
    s = np.sqrt(1.0 - cc**2)
    d.append(np.stack([s * np.sin(aa), cc, s * np.cos(aa)], -1).reshape(-1, 3))
    eps = np.array([0.0, 1e-300, -1e-300, 1e-12, -1e-12, -0.0])
    for e in eps:
        d.append(np.array([[e, 0.3, -1.0], [e, -0.7, -1.0], [1.0, e, e], [e, 1.0, e],
                           [e, -1.0, e], [e, e, 1.0], [e, e, -1.0], [-1.0, e, e]]))  # fmt: skip
    d.append(rng.normal(size=(50_000, 3)) * [1e-3, 1.0, 1e-3])  # near the poles
    directions = np.concatenate(d)
    for res in (64, 256):
        depth = build_depth_map(mesh, CENTRE, res).depth.astype(np.float64)
        bound = depth_bound(depth)
        got = _lookups_and_bounds(directions, depth, bound)
        assert np.all(got[:, 0] <= got[:, 1]), res
        random = got[:200_000]
        assert np.mean(random[:, 1] / np.maximum(random[:, 0], 1e-9)) < 1.15


def test_a_heads_depth_map_and_ray_grid_are_kept_by_their_inputs(tmp_path, monkeypatch) -> None:
    """GIVEN the store that keeps a head's depth map and ray grid (runtime/memo.py) WHEN they
    are asked for again, in the process, from its file, from a torn file, or for a moved head
    THEN each equals a fresh build byte for byte (the moved head's its own), read-only."""
    from hairc.runtime import collision, jit, memo

    monkeypatch.setattr(jit.KernelCacheLocator, "root", tmp_path)
    memo.clear()
    mesh = builtin_head()
    centre = np.array([0.0, 0.02, -0.01])
    v = np.ascontiguousarray(mesh.vertices, np.float64)
    f = np.ascontiguousarray(mesh.faces, np.int64)
    fresh = collision._depth_map(v, f, centre, 64).depth
    first = build_depth_map(mesh, centre, 64)
    assert first.depth.tobytes() == fresh.tobytes() and not first.depth.flags.writeable
    memo.clear()  # from the file
    assert build_depth_map(mesh, centre, 64).depth.tobytes() == fresh.tobytes()
    files = sorted((tmp_path / "heads").glob("depth-*.npz"))
    assert len(files) == 1
    files[0].write_bytes(files[0].read_bytes()[:100])  # torn
    memo.clear()
    assert build_depth_map(mesh, centre, 64).depth.tobytes() == fresh.tobytes()
    moved = TriangleMesh(mesh.vertices + [0.0, 0.01, 0.0], mesh.faces, mesh.scalp)
    other = collision._depth_map(v + [0.0, 0.01, 0.0], f, centre, 64).depth
    assert build_depth_map(moved, centre, 64).depth.tobytes() == other.tobytes()
    grid = collision.build_ray_grid(mesh, centre, 32)
    box = collision._face_boxes(v, f, centre, 32)
    start, items = collision._bin(box, 32)
    assert np.array_equal(grid.cell_start, start) and np.array_equal(grid.cell_faces, items)
    memo.clear()


def test_the_shipped_depth_map_and_ray_grid_are_the_built_in_heads(tmp_path, monkeypatch) -> None:
    """GIVEN the depth map and ray grid hairc ships for the built-in head (memo.SHIPPED) WHEN
    a style on the built-in head grows with the default settings, in a process with an empty
    store, THEN both are read from it, building neither (an edit of collision.py or of the
    head must write it again), and kept on disk as a build is; they equal fresh builds byte
    for byte; without the file, or with a torn one, they are built."""
    from hairc.compiler.pipeline import compile_target
    from hairc.runtime import collision, jit, memo
    from hairc.runtime.head import SHIPPED_MEMO_KINDS
    from hairc.runtime.pipeline import grow
    from hairc.runtime.scalp import VISIBILITY_RESOLUTION, scalp_frame

    monkeypatch.setattr(jit.KernelCacheLocator, "root", tmp_path)
    memo.clear()
    built: list[str] = []

    def no_build(name, real):
        def build(*args):
            built.append(name)
            return real(*args)

        return build

    monkeypatch.setattr(collision, "_depth_map", no_build("depth", collision._depth_map))
    monkeypatch.setattr(collision, "_face_boxes", no_build("raygrid", collision._face_boxes))
    style = compile_target("stdlib:default", settings=["hairs=20"]).style
    grow(style)
    assert built == [], (
        f"{memo.SHIPPED.name} lacks the built-in head's {built}: run "
        "`.venv/bin/python tools/ship_head_memo.py` and commit it"
    )
    assert sorted(n.split("-")[0] for n in memo.shipped_names()) == sorted(SHIPPED_MEMO_KINDS)
    monkeypatch.undo()
    monkeypatch.setattr(jit.KernelCacheLocator, "root", tmp_path)

    mesh = builtin_head()
    centre = scalp_frame(mesh).centroid
    v = np.ascontiguousarray(mesh.vertices, np.float64)
    f = np.ascontiguousarray(mesh.faces, np.int64)
    fresh = collision._depth_map(v, f, centre, style.collision.resolution).depth
    start, items = collision._bin(
        collision._face_boxes(v, f, centre, VISIBILITY_RESOLUTION), VISIBILITY_RESOLUTION
    )
    memo.clear()
    depth = build_depth_map(mesh, centre, style.collision.resolution).depth
    grid = collision.build_ray_grid(mesh, centre, VISIBILITY_RESOLUTION)
    assert depth.tobytes() == fresh.tobytes() and not depth.flags.writeable
    assert grid.cell_start.tobytes() == start.tobytes()
    assert grid.cell_faces.tobytes() == items.tobytes()
    for kind in SHIPPED_MEMO_KINDS:  # read from the shipped file, then kept on disk
        (kept,) = (tmp_path / "heads").glob(f"{kind}-*.npz")
        assert kept.stem in memo.shipped_names()
        kept.unlink()

    (tmp_path / "torn.npz").write_bytes(memo.SHIPPED.read_bytes()[:5000])
    for stand_in in (tmp_path / "missing.npz", tmp_path / "torn.npz"):
        monkeypatch.setattr(memo, "SHIPPED", stand_in)
        memo.clear()
        assert memo.shipped_names() == frozenset()
        again = build_depth_map(mesh, centre, style.collision.resolution).depth
        assert again.tobytes() == fresh.tobytes()
    memo.clear()


def test_the_shipped_head_memo_tool_rewrites_the_file_byte_for_byte(tmp_path, monkeypatch) -> None:
    """GIVEN tools/ship_head_memo.py WHEN it checks the shipped file, and writes it again to
    another path THEN the check passes and the file written is the one hairc ships, byte for
    byte (the build is deterministic, the archive dated alike); another argument is a usage
    error."""
    import importlib.util
    from pathlib import Path

    from hairc.runtime import jit, memo

    monkeypatch.setattr(jit.KernelCacheLocator, "root", tmp_path)
    path = Path(__file__).resolve().parents[1] / "tools" / "ship_head_memo.py"
    spec = importlib.util.spec_from_file_location("ship_head_memo", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.main(["--check"]) == 0
    assert tool.main(["--nonsense"]) == 2
    shipped = memo.SHIPPED.read_bytes()
    monkeypatch.setattr(memo, "SHIPPED", tmp_path / "again.npz")
    assert tool.main(["--check"]) == 1  # no file there
    assert tool.main([]) == 0
    assert (tmp_path / "again.npz").read_bytes() == shipped
