"""Curves of hairc's own exports read back as original sweeps (§3.4): glTF lines, USD
BasisCurves and OBJ polylines; their errors; and `curves("x.glb")` compiled and grown."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pygltflib as gl
import pytest
from pxr import Gf, Usd, UsdGeom, Vt

from hairc.compiler.pipeline import compile_target
from hairc.errors import InputError
from hairc.runtime.export.gltf import build_gltf, write_gltf
from hairc.runtime.export.obj import write_obj
from hairc.runtime.export.usd import write_usd
from hairc.runtime.formats import obj_lines, read_strands
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.pipeline import grow
from hairc.runtime.strands import Strands

OBJ_ATOL = 0.5e-6 + 1e-7  # 6 decimals, then float32 rounding of values below 1


def strands_of(points: np.ndarray, counts: np.ndarray) -> Strands:
    n = len(counts)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return Strands(
        points=np.ascontiguousarray(points, dtype=np.float32),
        offsets=offsets,
        region=np.zeros(n, np.int16),
        root_normal=np.tile(np.float32([0, 1, 0]), (n, 1)),
        root_map=np.zeros((n, 2), np.float32),
    )


def random_polylines(n: int = 20, seed: int = 0) -> Strands:
    """n random walks of 2..15 points (variable counts) near a head-sized sphere."""
    rng = np.random.default_rng(seed)
    counts = rng.integers(2, 16, size=n)
    roots = np.repeat(rng.normal(size=(n, 3)) * 0.09, counts, axis=0)
    steps = rng.normal(size=(int(counts.sum()), 3)) * 0.01
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    steps[first] = 0.0
    walk = np.cumsum(steps, axis=0)
    walk -= np.repeat(walk[first], counts, axis=0)  # each strand starts at its root
    return strands_of(roots + walk, counts)


def octahedron(radius: float = 0.09) -> TriangleMesh:
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    return TriangleMesh(vertices=v * radius, faces=np.array(f, dtype=np.int32))


def export(path: Path, strands: Strands | None, head: TriangleMesh | None) -> None:
    """Write with hairc's own exporter for the path's extension."""
    ext = path.suffix.lower()
    if ext in (".glb", ".gltf"):
        write_gltf(path, strands, head)
    elif ext in (".usda", ".usdc", ".usd"):
        write_usd(path, strands, head)
    else:
        write_obj(path, strands, head)


EXTENSIONS = (".glb", ".gltf", ".usda", ".usdc", ".usd", ".obj")
FORMAT_OF = {".glb": "glb", ".gltf": "gltf", ".usda": "usd", ".usdc": "usd", ".usd": "usd",
             ".obj": "obj"}  # fmt: skip


# ---------------------------------------------------------------- round trips
@pytest.mark.parametrize("ext", EXTENSIONS)
def test_own_exports_read_back_as_the_original_polylines(tmp_path: Path, ext: str) -> None:
    """GIVEN 20 random polylines of 2..15 points and a triangle head, exported by hairc
    WHEN the file is read back as sweep curves (format by extension; renamed, by format name)
    THEN the strands come back in order with their point counts, the points equal to float32
    precision (OBJ: to its 6 decimals), and none of the head's vertices or triangles; a
    renamed glTF or OBJ reads the same by name, a renamed USD file is an InputError."""
    hair = random_polylines()
    path = tmp_path / f"groom{ext}"
    export(path, hair, octahedron())
    points, offsets = read_strands(path)
    assert points.dtype == np.float32 and offsets.dtype == np.int64
    np.testing.assert_array_equal(offsets, hair.offsets)
    if ext == ".obj":
        np.testing.assert_allclose(points, hair.points, rtol=0.0, atol=OBJ_ATOL)
    else:
        np.testing.assert_array_equal(points, hair.points)
    renamed = path.rename(tmp_path / "groom.sweep")
    with pytest.raises(InputError, match="unknown strand file extension"):
        read_strands(renamed)
    if FORMAT_OF[ext] == "usd":  # USD itself picks its parser by the extension
        with pytest.raises(InputError, match="cannot open a file named '.sweep'") as caught:
            read_strands(renamed, "usd")
        assert caught.value.hint == "name it .usda, .usdc or .usd"
        return
    by_name, offsets_by_name = read_strands(renamed, FORMAT_OF[ext])
    np.testing.assert_array_equal(by_name, points)
    np.testing.assert_array_equal(offsets_by_name, offsets)


def _view(doc: gl.GLTF2, blob: bytearray, array: np.ndarray, component: int, kind: str) -> int:
    doc.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(blob), byteLength=array.nbytes))
    blob += array.tobytes() + b"\0" * (-array.nbytes % 4)
    count = array.shape[0]
    doc.accessors.append(
        gl.Accessor(bufferView=len(doc.bufferViews) - 1, componentType=component, count=count,
                    type=kind)
    )  # fmt: skip
    return len(doc.accessors) - 1


def test_gltf_sidecar_buffer_node_transforms_strips_and_unindexed_lines(tmp_path: Path) -> None:
    """GIVEN a .gltf whose buffer is a sidecar .bin, a root node translated by (1, 2, 3) with a
    child rotated 90 degrees about +Y and scaled by 2, holding a non-indexed LINE_STRIP, a
    non-indexed LINES primitive repeating its shared vertices, a uint16-indexed LINES primitive
    and a triangle; and a mesh node outside the default scene
    WHEN read as sweep curves
    THEN the strip is one strand, the LINES chain where a segment starts where the last ended
    (by index or by position), the world transform T R S is applied, and the triangle and the
    node outside the scene are ignored."""
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]], np.float32)
    seg = np.array([[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 2, 0], [5, 0, 0], [5, 0, 1]], np.float32)
    q = np.array([[0, 0, 1], [0, 0, 2], [0, 0, 3], [2, 0, 0], [3, 0, 0]], np.float32)
    pairs = np.array([0, 1, 1, 2, 3, 4], np.uint16)
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    doc = gl.GLTF2(asset=gl.Asset(version="2.0"))
    blob = bytearray()
    a_p = _view(doc, blob, p, gl.FLOAT, gl.VEC3)
    a_seg = _view(doc, blob, seg, gl.FLOAT, gl.VEC3)
    a_q = _view(doc, blob, q, gl.FLOAT, gl.VEC3)
    a_pairs = _view(doc, blob, pairs, gl.UNSIGNED_SHORT, gl.SCALAR)
    a_tri = _view(doc, blob, tri, gl.FLOAT, gl.VEC3)
    doc.buffers.append(gl.Buffer(byteLength=len(blob), uri="lines%20data.bin"))
    prims = [
        gl.Primitive(attributes=gl.Attributes(POSITION=a_p), mode=gl.LINE_STRIP),
        gl.Primitive(attributes=gl.Attributes(POSITION=a_tri), mode=gl.TRIANGLES),
        gl.Primitive(attributes=gl.Attributes(POSITION=a_seg), mode=gl.LINES),
        gl.Primitive(attributes=gl.Attributes(POSITION=a_q), indices=a_pairs, mode=gl.LINES),
    ]
    doc.meshes.append(gl.Mesh(primitives=prims))
    s = math.sqrt(0.5)
    doc.nodes = [
        gl.Node(translation=[1.0, 2.0, 3.0], children=[1]),
        gl.Node(mesh=0, rotation=[0.0, s, 0.0, s], scale=[2.0, 2.0, 2.0]),
        gl.Node(mesh=0, translation=[100.0, 0.0, 0.0]),  # not in the scene
    ]
    doc.scenes = [gl.Scene(nodes=[0])]
    doc.scene = 0
    (tmp_path / "lines data.bin").write_bytes(bytes(blob))
    path = tmp_path / "lines.gltf"
    path.write_text(doc.gltf_to_json())
    points, offsets = read_strands(path)
    local = np.concatenate([p, seg[[0, 1, 3]], seg[[4, 5]], q[[0, 1, 2]], q[[3, 4]]])
    rot_y = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # +90 degrees about +Y
    expect = 2.0 * local.astype(np.float64) @ rot_y.T + [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(offsets, [0, 4, 7, 9, 12, 14])
    np.testing.assert_allclose(points, expect, atol=1e-6)


@pytest.mark.parametrize("meters_per_unit", [0.01, None])
def test_usd_world_transform_units_and_cubic_control_points(
    tmp_path: Path, meters_per_unit: float | None
) -> None:
    """GIVEN a USD stage with a cubic B-spline BasisCurves prim (counts 4, 5) under an Xform
    translated by (10, 0, 0) and scaled by 2, a linear one at the root, and a mesh; its
    metersPerUnit authored as 0.01, or not authored
    WHEN read as sweep curves
    THEN the control points are the polylines in traversal order, placed by the world
    transform (2 p + t), times metersPerUnit when it is authored (else in file units)."""
    rng = np.random.default_rng(5)
    cubic = rng.normal(size=(9, 3)).astype(np.float32)
    linear = rng.normal(size=(3, 3)).astype(np.float32)
    stage = Usd.Stage.CreateInMemory()
    if meters_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    xform = UsdGeom.Xform.Define(stage, "/A")
    xform.AddTranslateOp().Set(Gf.Vec3d(10.0, 0.0, 0.0))
    xform.AddScaleOp().Set(Gf.Vec3f(2.0, 2.0, 2.0))
    curves = UsdGeom.BasisCurves.Define(stage, "/A/Cubic")
    curves.CreateTypeAttr(UsdGeom.Tokens.cubic)
    curves.CreateBasisAttr(UsdGeom.Tokens.bspline)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray([4, 5]))
    curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(cubic))
    mesh = UsdGeom.Mesh.Define(stage, "/A/Head")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.eye(3, dtype=np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3]))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2]))
    flat = UsdGeom.BasisCurves.Define(stage, "/B")
    flat.CreateCurveVertexCountsAttr(Vt.IntArray([3]))
    flat.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(linear))
    path = tmp_path / "curves.usda"
    assert stage.GetRootLayer().Export(str(path))
    points, offsets = read_strands(path)
    unit = 1.0 if meters_per_unit is None else meters_per_unit
    expect = np.concatenate([2.0 * cubic.astype(np.float64) + [10.0, 0.0, 0.0], linear]) * unit
    np.testing.assert_array_equal(offsets, [0, 4, 9, 12])
    np.testing.assert_allclose(points, expect, rtol=1e-6, atol=1e-7)


OBJ_TEXT = b"""# a hand-written OBJ\r
o head\r
v 0 0 0\r
v 1 0 0 1.0\r
  v\t0 1 0   0.5 0.5 0.5\r
vt 0.5 0.5\r
vn 0 0 1\r
f 1 2 3\r
o hair\r
v 0 0 1 # a trailing comment\r
v 0 0 2\r
v 0 0 3\r
l 4 5 6\r
l -3/1 -1/2\r
\tl 1 3 # a comment\r
v 9 9 9\r
l -1 -2 -3 -4"""


def test_obj_polyline_forms_and_chunked_parse(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """GIVEN an OBJ with CRLF ends, tabs, leading blanks, comments, w and colour columns,
    texture coordinates, normals, a face, `v/vt` tokens and negative indices, and no final
    newline
    WHEN read as sweep curves, once whole and once in tiny chunks of lines
    THEN each `l` record is one strand of the vertices it names (negative indices counting
    back from the vertices defined before the record), faces are ignored, and the chunked
    parse gives the same arrays."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 2], [0, 0, 3], [9, 9, 9]])
    order = [3, 4, 5, 3, 5, 0, 2, 6, 5, 4, 3]
    path = tmp_path / "forms.obj"
    path.write_bytes(OBJ_TEXT)
    points, offsets = read_strands(path)
    np.testing.assert_array_equal(offsets, [0, 3, 5, 7, 11])
    np.testing.assert_array_equal(points, v[order].astype(np.float32))
    for size in (1, 7, 40):
        monkeypatch.setattr(obj_lines, "CHUNK_BYTES", size)
        chunked, chunked_offsets = read_strands(path)
        np.testing.assert_array_equal(chunked, points)
        np.testing.assert_array_equal(chunked_offsets, offsets)


def test_obj_of_100k_vertices_reads_quickly(tmp_path: Path) -> None:
    """GIVEN hairc's OBJ export of 10,000 strands of 10 points (100,000 vertices)
    WHEN read as sweep curves
    THEN it takes well under a second and a half and gives the strands back."""
    rng = np.random.default_rng(2)
    hair = strands_of(rng.normal(size=(100_000, 3)) * 0.1, np.full(10_000, 10))
    path = tmp_path / "big.obj"
    write_obj(path, hair, None)
    t0 = time.perf_counter()
    points, offsets = read_strands(path)
    assert time.perf_counter() - t0 < 1.5
    np.testing.assert_array_equal(offsets, hair.offsets)
    np.testing.assert_allclose(points, hair.points, rtol=0.0, atol=OBJ_ATOL)


# ---------------------------------------------------------------- errors
def _gltf_json(tmp_path: Path, edit) -> bytes:
    """hairc's .gltf of a small groom, with `edit` applied to its JSON."""
    doc, blob = build_gltf(random_polylines(3), None)
    doc.buffers[0].uri = "groom.bin"
    (tmp_path / "groom.bin").write_bytes(blob.tobytes())
    data = json.loads(doc.gltf_to_json())
    edit(data)
    return json.dumps(data).encode()


def _no_curves(tmp_path: Path, ext: str) -> bytes:
    path = tmp_path / f"head-only{ext}"
    export(path, None, octahedron())
    return path.read_bytes()


def _truncated_glb(tmp_path: Path) -> bytes:
    path = tmp_path / "whole.glb"
    write_gltf(path, random_polylines(5), None)
    data = path.read_bytes()
    return data[: len(data) - 200]


USDA_MISMATCH = b"""#usda 1.0
def BasisCurves "Hair" {
    int[] curveVertexCounts = [3]
    point3f[] points = [(0, 0, 0), (1, 0, 0)]
}
"""
USDA_NO_POINTS = b"""#usda 1.0
def BasisCurves "Hair" {
    int[] curveVertexCounts = [3]
}
"""
BAD_FILES = {
    "empty.glb": (lambda d: b"", "cannot read the glTF file"),
    "junk.gltf": (lambda d: b"{not json", "cannot read the glTF file"),
    "truncated.glb": (_truncated_glb, "runs past its buffer"),
    "head-only.glb": (lambda d: _no_curves(d, ".glb"), "no line primitives"),
    "bad-index.gltf": (
        lambda d: _gltf_json(d, lambda j: j["accessors"][0].update(count=2)),
        "out of range",
    ),
    "odd-lines.gltf": (
        lambda d: _gltf_json(d, lambda j: j["accessors"][3].update(count=3)),
        "odd number",
    ),
    "no-bin.gltf": (
        lambda d: _gltf_json(d, lambda j: j["buffers"][0].update(uri="gone.bin")),
        "does not exist",
    ),
    "bad-scene.gltf": (lambda d: _gltf_json(d, lambda j: j.update(scene=4)), "scene 4"),
    "empty.usda": (lambda d: b"", "not a valid usda layer"),
    "junk.usdc": (lambda d: bytes(range(256)) * 4, "cannot read the USD file"),
    "unclosed.usda": (lambda d: b'#usda 1.0\ndef Xform "x" { bad', "cannot read the USD file"),
    "head-only.usda": (lambda d: _no_curves(d, ".usda"), "no BasisCurves"),
    "mismatch.usda": (lambda d: USDA_MISMATCH, "sum to 3, but it has 2 points"),
    "no-points.usda": (lambda d: USDA_NO_POINTS, "has no points"),
    "empty.obj": (lambda d: b"", "no 'l' polyline records"),
    "head-only.obj": (lambda d: _no_curves(d, ".obj"), "no 'l' polyline records"),
    "zero.obj": (lambda d: b"v 0 0 0\nv 1 1 1\nl 0 1\n", "line 3: vertex index 0"),
    "far.obj": (lambda d: b"v 0 0 0\nv 1 1 1\nl 1 5\n", "line 3: vertex index 5"),
    "back.obj": (lambda d: b"v 0 0 0\nl -2 -1\nv 1 1 1\n", "line 2: vertex index -2"),
    "short.obj": (lambda d: b"v 0 0 0\nv 1 2\nl 1 2\n", "line 2: a vertex needs 3"),
    "nan-text.obj": (lambda d: b"v 0 0 0\nv 1 y 2\nl 1 2\n", "line 2: a vertex coordinate"),
    "float-index.obj": (lambda d: b"v 0 0 0\nv 1 1 1\n\nl 1 2.5\n", "line 4: polyline index"),
    "slash-first.obj": (lambda d: b"v 0 0 0\nv 1 1 1\nl 1 /2\n", "line 3: polyline index"),
    "inf.obj": (lambda d: b"v 0 0 1e999\nv 1 1 1\nl 1 2\n", "NaN or infinity"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_malformed_empty_and_curveless_files_raise_input_error(tmp_path: Path, name: str) -> None:
    """GIVEN a malformed, empty or curve-less glTF, USD or OBJ file
    WHEN read as sweep curves
    THEN an InputError names the file and says what is wrong (never another exception)."""
    build, message = BAD_FILES[name]
    path = tmp_path / name
    path.write_bytes(build(tmp_path))
    with pytest.raises(InputError, match=message) as caught:
        read_strands(path)
    assert caught.value.path == str(path)


@pytest.mark.parametrize("ext", [".glb", ".usda", ".obj"])
def test_missing_files_raise_input_error(tmp_path: Path, ext: str) -> None:
    """GIVEN a path to no file WHEN read as sweep curves THEN InputError says it is missing."""
    with pytest.raises(InputError, match="does not exist"):
        read_strands(tmp_path / f"nothing{ext}")


# ---------------------------------------------------------------- compiled and grown
@pytest.mark.parametrize("ext", EXTENSIONS)
def test_curves_sweep_format_follows_the_extension(tmp_path: Path, ext: str) -> None:
    """GIVEN a style whose sweep is curves("groom<ext>") on a hairc export
    WHEN compiled THEN the IR's CurveSweep.format is gltf, usd or obj by the extension;
    an unknown extension is still E0511."""
    export(tmp_path / f"groom{ext}", random_polylines(4), None)
    script = tmp_path / "s.hair"
    script.write_text(f'style s {{\n    sweep = curves("groom{ext}")\n}}\n')
    result = compile_target(str(script))
    assert result.ok, result.diagnostics
    assert result.style.sweep.format == FORMAT_OF[ext]
    (tmp_path / "groom.xyz").write_bytes(b"")
    script.write_text('style s {\n    sweep = curves("groom.xyz")\n}\n')
    assert [d.code for d in compile_target(str(script)).diagnostics] == ["E0511"]


@pytest.mark.parametrize("ext", [".glb", ".usda", ".obj"])
def test_grown_strands_follow_imported_straight_sweeps(tmp_path: Path, ext: str) -> None:
    """GIVEN two straight imported sweeps exported by hairc, rooted at x = +0.2 along
    d+ = (0.6, 0.8, 0) and at x = -0.2 along d- = (-0.6, 0, 0.8), with pliability 0, no
    collision and the nearest-root match
    WHEN 200 hairs are grown on the built-in head
    THEN every strand on the +x side runs straight along d+ and every one on the -x side
    along d- (each segment within 0.5 degrees), for its full 4 cm."""
    d_pos, d_neg = np.array([0.6, 0.8, 0.0]), np.array([-0.6, 0.0, 0.8])
    t = np.linspace(0.0, 0.1, 11)[:, None]
    lines = np.concatenate([[0.2, 0.1, 0.0] + t * d_pos, [-0.2, 0.1, 0.0] + t * d_neg])
    export(tmp_path / f"sweeps{ext}", strands_of(lines, np.array([11, 11])), None)
    script = tmp_path / "s.hair"
    script.write_text(
        f'style s {{\n    length = 4cm\n    pliability = 0\n    sweep = curves("sweeps{ext}")\n'
        "    collision { enabled = false }\n}\n"
    )
    result = compile_target(str(script), settings=["hairs=200"])
    assert result.ok, result.diagnostics
    strands = grow(result.style).strands
    assert strands.count == 200
    pts = strands.points.astype(np.float64)
    seg = np.diff(pts, axis=0)
    same = np.ones(len(seg), bool)
    same[strands.offsets[1:-1] - 1] = False  # steps between two strands
    owner = np.repeat(np.arange(strands.count), strands.counts)[:-1]
    root_x = pts[strands.offsets[:-1], 0]
    expect = np.where((root_x[owner] > 0.0)[:, None], d_pos, d_neg)
    length = np.linalg.norm(seg, axis=1)
    cos = np.sum(seg * expect, axis=1) / np.maximum(length, 1e-30)
    assert np.all(cos[same & (length > 1e-6)] > math.cos(math.radians(0.5)))
    assert 20 < int((root_x > 0).sum()) < 180
    np.testing.assert_allclose(strands.arc_length()[strands.offsets[1:] - 1], 0.04, rtol=0.02)
