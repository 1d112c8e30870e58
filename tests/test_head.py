"""The head (§1.1 input): the built-in procedural head and the OBJ / glTF / GLB loaders."""

from __future__ import annotations

import base64
import math
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from conftest import RUBY, third_party
from hairc import ir
from hairc.errors import BudgetError, InputError
from hairc.runtime import head as head_module
from hairc.runtime.head import SHIPPED, _read_head, builtin_head, load_head
from hairc.runtime.head_model import build_builtin_head, model_digest
from meshes import winding_numbers


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    v = vertices[faces]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)


def front_z(mesh, x: float, y: float) -> float:
    """The largest z of the vertices within 2.5 mm of (x, y): the front surface there."""
    v = mesh.vertices
    near = np.hypot(v[:, 0] - x, v[:, 1] - y) < 0.0025
    return float(v[near, 2].max())


# ---------------------------------------------------------------- the built-in head
def test_builtin_head_is_closed_and_consistently_wound():
    """GIVEN the built-in head WHEN its edges are counted THEN every undirected edge is shared by
    exactly two faces and every directed edge occurs once (a closed, consistently oriented
    2-manifold), with 20k-60k triangles."""
    mesh = builtin_head()
    f = mesh.faces.astype(np.int64)
    n = mesh.vertices.shape[0]
    assert 20_000 <= f.shape[0] <= 60_000
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    keys = directed[:, 0] * n + directed[:, 1]
    assert np.unique(keys).size == keys.size
    undirected = np.sort(directed, axis=1)
    _, counts = np.unique(undirected[:, 0] * n + undirected[:, 1], return_counts=True)
    assert np.all(counts == 2)
    assert np.all(mesh.face_areas() > 0.0)


def test_builtin_head_winds_outward():
    """GIVEN the built-in head WHEN the winding number is evaluated 0.5 mm either side of random
    faces along their normals THEN it is ~0 outside and ~1 inside, and the enclosed volume
    (4-5 litres with the neck) is positive."""
    mesh = builtin_head()
    rng = np.random.default_rng(7)
    pick = rng.choice(mesh.faces.shape[0], 60, replace=False)
    centre = mesh.vertices[mesh.faces[pick]].mean(axis=1)
    normal = mesh.face_normals()[pick]
    w_out = winding_numbers(mesh.vertices, mesh.faces, centre + 0.0005 * normal)
    w_in = winding_numbers(mesh.vertices, mesh.faces, centre - 0.0005 * normal)
    assert np.all(np.abs(w_out) < 0.05)
    assert np.all(np.abs(w_in - 1.0) < 0.05)
    assert 0.0035 < signed_volume(mesh.vertices, mesh.faces) < 0.006


def test_builtin_head_has_human_proportions():
    """GIVEN the built-in head WHEN measured THEN the cranium is 14-16 cm wide, 19-20.5 cm deep
    (forehead to occiput), 23-24.5 cm from chin to crown, centred near the origin, face +Z."""
    v = builtin_head().vertices
    cranium = v[(v[:, 1] > 0.0)]
    width = cranium[:, 0].max() - cranium[:, 0].min()
    assert 0.14 <= width <= 0.16
    brow_level = v[(v[:, 1] > 0.02) & (v[:, 1] < 0.04)]
    depth = brow_level[:, 2].max() - brow_level[:, 2].min()
    assert 0.19 <= depth <= 0.205
    face = v[(v[:, 2] > 0.04) & (np.abs(v[:, 0]) < 0.02)]
    chin = face[:, 1].min()
    assert 0.23 <= v[:, 1].max() - chin <= 0.245
    assert np.all(np.abs(0.5 * (cranium.max(axis=0) + cranium.min(axis=0))[[0, 2]]) < 0.015)
    assert v[:, 2].argmax() in np.flatnonzero(np.abs(v[:, 0]) < 0.005)  # the nose leads


def test_builtin_head_has_face_features():
    """GIVEN the built-in head WHEN the front surface is probed THEN the nose tip stands >= 2 cm
    ahead of the cheeks, the brow ridge ahead of the eyes, the lips ahead of the chin's root,
    the ears stand out past the cranium, and the head is mirror-symmetric in x."""
    mesh = builtin_head()
    v = mesh.vertices
    nose = v[v[:, 2].argmax()]
    assert -0.075 < nose[1] < -0.05
    assert nose[2] - front_z(mesh, 0.045, -0.06) > 0.02
    for side in (-1.0, 1.0):
        assert front_z(mesh, side * 0.032, -0.008) > front_z(mesh, side * 0.032, -0.04) + 0.003
    assert front_z(mesh, 0.0, -0.09) > front_z(mesh, 0.0, -0.115) + 0.003
    ear_level = v[(v[:, 1] > -0.06) & (v[:, 1] < -0.02)]
    above = v[(v[:, 1] > 0.0)]
    assert ear_level[:, 0].max() > above[:, 0].max() + 0.008
    rng = np.random.default_rng(3)
    mirrored = v[rng.choice(v.shape[0], 400, replace=False)] * np.array([-1.0, 1.0, 1.0])
    nearest = np.sqrt(((mirrored[:, None, :] - v[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    assert nearest.max() < 0.0005  # a fifth of an edge


def test_builtin_scalp_mask_covers_the_cranium_only():
    """GIVEN the built-in head's scalp mask WHEN compared with landmarks THEN it holds the crown
    and the back of the head, but not the face, the ears or the neck below the nape, and it is
    mirror-symmetric."""
    mesh = builtin_head()
    scalp = mesh.scalp
    assert scalp.dtype == bool and scalp.shape == (mesh.faces.shape[0],)
    centre = mesh.vertices[mesh.faces].mean(axis=1)
    area = mesh.face_areas()
    assert scalp[centre[:, 1].argmax()]  # crown
    assert scalp[centre[:, 2].argmin()]  # back of the head
    assert not scalp[centre[:, 2].argmax()]  # nose
    assert not scalp[(centre[:, 1] < -0.1)].any()  # neck
    assert not scalp[(np.abs(centre[:, 0]) > 0.082)].any()  # the ears' outer faces
    forehead = (centre[:, 2] > 0.07) & (centre[:, 1] < 0.03)
    assert not scalp[forehead].any()
    left = area[scalp & (centre[:, 0] > 0)].sum()
    right = area[scalp & (centre[:, 0] < 0)].sum()
    assert abs(left - right) / (left + right) < 0.01
    assert 0.045 < area[scalp].sum() < 0.075  # 450-750 cm^2: an adult scalp


def test_builtin_head_is_cached_read_only_and_deterministic():
    """GIVEN builtin_head() WHEN called twice and rebuilt from its model THEN the cached object
    is returned, its arrays are read-only and a rebuild is byte-identical."""
    first = builtin_head()
    assert builtin_head() is first
    assert not first.vertices.flags.writeable and not first.faces.flags.writeable
    again = build_builtin_head()
    assert again.vertices.tobytes() == first.vertices.tobytes()
    assert again.faces.tobytes() == first.faces.tobytes()
    assert again.scalp.tobytes() == first.scalp.tobytes()


def test_the_shipped_head_is_the_models():
    """GIVEN the mesh hairc ships (head_model.SHIPPED) WHEN read for the model's current
    source THEN it is there (an edit of head_model.py must write it again), it is the mesh
    the model builds (to 1e-12 m: another machine's libm may round a last bit differently),
    and another model's digest does not read it."""
    shipped = _read_head(SHIPPED, model_digest())
    assert shipped is not None, (
        f"{SHIPPED.name} is not the head head_model.py builds: run "
        "`python -m hairc.runtime.head_model --write` and commit it"
    )
    built = build_builtin_head()
    assert np.array_equal(shipped.faces, built.faces)
    assert np.array_equal(shipped.scalp, built.scalp)
    assert np.abs(shipped.vertices - built.vertices).max() <= 1e-12
    assert _read_head(SHIPPED, "another model") is None


def test_load_builtin_applies_transform_and_keeps_scalp():
    """GIVEN a BuiltinHead with a rotation about Y by 90 degrees and a translation WHEN loaded
    THEN every vertex is R v + t and the scalp mask is kept."""
    t = (0.1, 1.6, -0.2)
    m = (0.0, 0.0, 1.0, t[0], 0.0, 1.0, 0.0, t[1], -1.0, 0.0, 0.0, t[2], 0.0, 0.0, 0.0, 1.0)
    mesh = load_head(ir.BuiltinHead(transform=m))
    base = builtin_head()
    r = np.array(m).reshape(4, 4)[:3, :3]
    assert np.allclose(mesh.vertices, base.vertices @ r.T + np.array(t), atol=1e-12)
    assert np.array_equal(mesh.faces, base.faces)
    assert np.array_equal(mesh.scalp, base.scalp)


# ---------------------------------------------------------------- OBJ
def test_load_ruby_obj_counts_and_scale():
    """GIVEN the TressFX Ruby head OBJ (4236 v; 86 tri, 4114 quads, 2 n-gons; centimetres) WHEN
    loaded with scale 0.01 THEN it has 4236 vertices, the fan-triangulated count computed from
    its face lines, and its bounding box in metres."""
    ruby = third_party(*RUBY)
    text = ruby.read_text().splitlines()
    sizes = [len(line.split()) - 1 for line in text if line.startswith("f ")]
    assert len(sizes) == 4202
    assert sizes.count(3) == 86 and sizes.count(4) == 4114
    ngons = [s for s in sizes if s > 4]
    assert len(ngons) == 2
    expected = 86 + 2 * 4114 + sum(s - 2 for s in ngons)
    mesh = load_head(ir.MeshHead(path=str(ruby), scale=0.01))
    assert mesh.vertices.shape == (4236, 3)
    assert mesh.faces.shape == (expected, 3)
    assert mesh.faces.dtype == np.int32 and mesh.scalp is None
    assert np.allclose(mesh.vertices.min(axis=0), [-0.3041, 0.2839, -0.3770], atol=1e-4)
    assert np.allclose(mesh.vertices.max(axis=0), [0.3041, 1.1998, 0.3683], atol=1e-4)


def test_obj_token_forms_negative_indices_and_ngons(tmp_path):
    """GIVEN an OBJ with comments, o/g/usemtl/s lines, vt/vn, faces written as v, v/vt, v//vn,
    v/vt/vn, negative indices, a quad and a pentagon WHEN loaded THEN the faces are the fan
    triangulation of the resolved 0-based indices."""
    path = tmp_path / "forms.obj"
    path.write_text(
        "# a comment\nmtllib x.mtl\no thing\ng part\nusemtl skin\ns 1\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0 1.0\n"
        "vt 0 0\nvn 0 0 1\n"
        "f 1 2 3\n"
        "f 1/1 3/1 4/1\n"
        "f -5//1 -4//1 -3//1 -2//1\n"
        "f\t1/1/1 2/1/1 3/1/1 5/1/1 4/1/1\n"
    )
    mesh = load_head(ir.MeshHead(path=str(path)))
    assert mesh.vertices.shape == (5, 3)
    assert np.allclose(mesh.vertices[4], [0.5, 1.5, 0.0])
    expected = [[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 4], [0, 4, 3]]
    assert mesh.faces.tolist() == expected


def cube_obj(path: Path) -> None:
    """An outward-wound unit cube as 6 quads."""
    path.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
    )


def test_scale_and_mirroring_transform_keep_faces_outward(tmp_path):
    """GIVEN an outward cube OBJ WHEN loaded with scale 0.5 and a transform that mirrors x and
    translates THEN vertices are M (0.5 v) + t and the enclosed volume stays +0.125 (the
    winding is swapped to stay outward)."""
    path = tmp_path / "cube.obj"
    cube_obj(path)
    plain = load_head(ir.MeshHead(path=str(path)))
    assert math.isclose(signed_volume(plain.vertices, plain.faces), 1.0)
    m = (-1.0, 0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 3.0, 0.0, 0.0, 1.0, 4.0, 0.0, 0.0, 0.0, 1.0)
    mesh = load_head(ir.MeshHead(path=str(path), scale=0.5, transform=m))
    expected = 0.5 * plain.vertices * np.array([-1.0, 1.0, 1.0]) + np.array([2.0, 3.0, 4.0])
    assert np.allclose(mesh.vertices, expected)
    assert math.isclose(signed_volume(mesh.vertices, mesh.faces), 0.125)


# ---------------------------------------------------------------- glTF / GLB
def trs_matrix(t, q, s) -> np.ndarray:
    x, y, z, w = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * np.asarray(s)
    m[:3, 3] = t
    return m


def write_gltf(path: Path, vertices: np.ndarray, faces: np.ndarray, binary: bool) -> np.ndarray:
    """The mesh split in two primitives (indexed uint32; non-indexed), under a parent node with
    a matrix and a child with TRS, plus an ignored LINES primitive. Returns the world matrix."""
    half = faces.shape[0] // 2
    pos = vertices.astype(np.float32)
    idx = faces[:half].astype(np.uint32)
    soup = vertices[faces[half:]].reshape(-1, 3).astype(np.float32)
    lines = np.array([0, 1], dtype=np.uint16)
    blobs = [pos.tobytes(), idx.tobytes(), soup.tobytes(), lines.tobytes()]
    offsets = np.cumsum([0] + [len(b) + (-len(b)) % 4 for b in blobs])
    data = b"".join(b + b"\0" * ((-len(b)) % 4) for b in blobs)
    views = [
        pygltflib.BufferView(buffer=0, byteOffset=int(o), byteLength=len(b))
        for o, b in zip(offsets, blobs, strict=False)
    ]
    accessors = [
        pygltflib.Accessor(bufferView=0, componentType=5126, count=len(pos), type="VEC3"),
        pygltflib.Accessor(bufferView=1, componentType=5125, count=idx.size, type="SCALAR"),
        pygltflib.Accessor(bufferView=2, componentType=5126, count=len(soup), type="VEC3"),
        pygltflib.Accessor(bufferView=3, componentType=5123, count=2, type="SCALAR"),
    ]
    prims = [
        pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=0), indices=1),
        pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=2)),
        pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=0), indices=3, mode=1),
    ]
    parent = trs_matrix([0.0, 1.5, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0])
    parent[:3, :3] = np.diag([0.01, 0.01, 0.01])
    t, q, s = [0.2, 0.0, -0.1], [0.0, math.sin(0.3), 0.0, math.cos(0.3)], [1.0, 2.0, 1.0]
    gltf = pygltflib.GLTF2(
        scene=0,
        scenes=[pygltflib.Scene(nodes=[0])],
        nodes=[
            pygltflib.Node(matrix=parent.T.reshape(-1).tolist(), children=[1]),
            pygltflib.Node(mesh=0, translation=t, rotation=q, scale=s),
        ],
        meshes=[pygltflib.Mesh(primitives=prims)],
        accessors=accessors,
        bufferViews=views,
        buffers=[pygltflib.Buffer(byteLength=len(data))],
    )
    if binary:
        gltf.set_binary_blob(data)
        gltf.save_binary(str(path))
    else:
        uri = "data:application/gltf-buffer;base64," + base64.b64encode(data).decode()
        gltf.buffers[0].uri = uri
        gltf.save_json(str(path))
    return parent @ trs_matrix(t, q, s)


@pytest.mark.parametrize("binary", [False, True])
def test_gltf_loads_equal_to_its_obj_twin(tmp_path, binary):
    """GIVEN the built-in head written as OBJ by hairc's exporter, and as glTF/GLB (two
    primitives, indexed and not, a LINES primitive, two nested node transforms) WHEN loaded
    THEN the glTF equals the OBJ loaded with the same world matrix as its transform (same
    triangles, same vertex positions)."""
    from hairc.runtime.export.obj import write_obj

    head_obj = tmp_path / "head.obj"
    write_obj(head_obj, None, builtin_head())
    obj = load_head(ir.MeshHead(path=str(head_obj)))
    path = tmp_path / ("head.glb" if binary else "head.gltf")
    world = write_gltf(path, obj.vertices, obj.faces.astype(np.int64), binary)
    mesh = load_head(ir.MeshHead(path=str(path)))
    twin = load_head(ir.MeshHead(path=str(head_obj), transform=tuple(world.reshape(-1))))
    assert mesh.faces.shape == twin.faces.shape
    assert np.allclose(mesh.vertices[mesh.faces], twin.vertices[twin.faces], atol=1e-6)


# ---------------------------------------------------------------- errors
BAD_OBJ = {
    "vertex": ("v 1 2\n", "line 1: a vertex needs 3 coordinates"),
    "number": ("v 1 two 3\n", "line 1: a vertex coordinate is not a number"),
    "zero": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4: face index 0 is out of range"),
    "high": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: face index 4 is out of range"),
    "negative": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", "face index -4 is out of range"),
    "later": ("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", "face index 3 is out of range"),
    "token": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x/3\n", "face index 'x/3' is not an integer"),
    "short": ("v 0 0 0\nv 1 0 0\nf 1 2\n", "a face needs at least 3 vertices"),
    "empty": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "the head mesh has no triangles"),
}


@pytest.mark.parametrize("case", sorted(BAD_OBJ))
def test_malformed_obj_is_an_input_error(tmp_path, case):
    """GIVEN a malformed OBJ WHEN loaded THEN an InputError names the line and the problem, and
    carries the file's path and a hint."""
    text, message = BAD_OBJ[case]
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_head(ir.MeshHead(path=str(path)))
    assert message in info.value.message
    assert info.value.path == str(path) and info.value.hint
    assert info.value.render().startswith(f"{path}: error: ")


def test_missing_unknown_and_unparsable_files_are_input_errors(tmp_path):
    """GIVEN a missing .obj, a .stl, a garbage .gltf, a garbage .glb and a glTF whose index runs
    past its vertices WHEN loaded THEN each is an InputError (never a raw traceback)."""
    cases = {
        tmp_path / "absent.obj": "does not exist",
        tmp_path / "head.stl": "unknown head mesh format '.stl'",
    }
    (tmp_path / "head.stl").write_text("solid x\n")
    (tmp_path / "bad.gltf").write_text("{ not json")
    cases[tmp_path / "bad.gltf"] = "glTF"
    (tmp_path / "bad.glb").write_bytes(b"glTF\x02\x00\x00\x00garbage")
    cases[tmp_path / "bad.glb"] = "glTF"
    cube = tmp_path / "cube.obj"
    cube_obj(cube)
    mesh = load_head(ir.MeshHead(path=str(cube)))
    faces = mesh.faces.astype(np.int64)
    faces[0, 0] = 99
    write_gltf(tmp_path / "range.gltf", mesh.vertices, faces, binary=False)
    cases[tmp_path / "range.gltf"] = "index is out of range"
    for path, message in cases.items():
        with pytest.raises(InputError) as info:
            load_head(ir.MeshHead(path=str(path)))
        assert message in info.value.message, path


def test_triangle_budget_is_a_budget_error(tmp_path, monkeypatch):
    """GIVEN a limit of 10 triangles WHEN a 12-triangle cube is loaded as OBJ or glTF THEN a
    BudgetError is raised; at 12 it loads."""
    path = tmp_path / "cube.obj"
    cube_obj(path)
    mesh = load_head(ir.MeshHead(path=str(path)))
    write_gltf(tmp_path / "cube.glb", mesh.vertices, mesh.faces.astype(np.int64), binary=True)
    monkeypatch.setattr(head_module, "MAX_TRIANGLES", 10)
    for name in ("cube.obj", "cube.glb"):
        with pytest.raises(BudgetError):
            load_head(ir.MeshHead(path=str(tmp_path / name)))
    monkeypatch.setattr(head_module, "MAX_TRIANGLES", 12)
    assert load_head(ir.MeshHead(path=str(tmp_path / "cube.glb"))).faces.shape == (12, 3)


def test_the_built_in_head_is_cached_on_disk(tmp_path, monkeypatch) -> None:
    """GIVEN an empty cache folder and an edited model (its digest no longer the shipped
    mesh's) WHEN the built-in head is asked for THEN it is built from the model and stored;
    read back it is the built head exactly (vertices, faces, scalp; read-only), named by a
    digest of the model, an older model's file removed; a torn or foreign file in its place
    is ignored (None), not trusted."""
    import numpy as np

    from hairc.runtime import head as head_module

    monkeypatch.setenv("HAIRC_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(head_module, "model_digest", lambda: "an edited model")
    assert head_module._read_head(head_module._head_cache()) is None
    fresh = head_module.builtin_head.__wrapped__()
    assert head_module._head_cache().exists()
    np.testing.assert_array_equal(fresh.vertices, head_module.build_builtin_head().vertices)
    (tmp_path / "builtin-head-0123456789abcdef0123.npz").write_bytes(b"an older version's")
    built = head_module.build_builtin_head()
    head_module._write_cached_head(built)
    assert [p.name for p in tmp_path.glob("builtin-head-*")] == [head_module._head_cache().name]
    path = head_module._head_cache()
    assert path.parent == tmp_path and path.name.startswith("builtin-head-")
    back = head_module._read_head(path)
    assert back is not None
    for a, b in ((back.vertices, built.vertices), (back.faces, built.faces),
                 (back.scalp, built.scalp)):  # fmt: skip
        np.testing.assert_array_equal(a, b)
        assert a.dtype == b.dtype and not a.flags.writeable
    path.write_bytes(path.read_bytes()[:1000])  # torn
    assert head_module._read_head(path) is None
    np.savez(path, vertices=np.zeros((3, 3)), faces=np.array([[0, 1, 5]], np.int32),
             scalp=np.ones(1, bool))  # fmt: skip
    assert head_module._read_head(path) is None  # an index past the vertices
