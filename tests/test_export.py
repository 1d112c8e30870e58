"""Exporters: glTF (validated by the Khronos glTF validator), USD (validated by
UsdValidation), OBJ; atomic writes; the CLI's dispatcher."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pygltflib
import pytest
from pxr import Usd, UsdGeom, UsdValidation

from hairc import files, ir
from hairc.errors import OutputError
from hairc.runtime.camera import preset_camera
from hairc.runtime.colour import srgb_to_linear, strand_colours, strand_widths
from hairc.runtime.export import gltf as gltf_module
from hairc.runtime.export import line_indices, write_groom
from hairc.runtime.export.gltf import write_gltf
from hairc.runtime.export.obj import write_obj
from hairc.runtime.export.usd import write_usd
from hairc.runtime.formats import read_strands
from hairc.runtime.formats.cyhair import write_cyhair
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.strands import Strands
from meshes import uv_sphere

REPO = Path(__file__).resolve().parents[1]
VALIDATOR_DIR = REPO / ".cache" / "gltf-validator"
VALIDATE_JS = """
const fs = require('fs');
const validator = require(process.argv[2]);
const bytes = new Uint8Array(fs.readFileSync(process.argv[3]));
validator.validateBytes(bytes, {maxIssues: 200})
  .then(r => console.log(JSON.stringify(r)))
  .catch(e => { console.error(String(e)); process.exit(2); });
"""


# ---------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def gltf_validator():
    """A function path -> the Khronos validator's report; installs the validator with npm
    under .cache/ (outside the source tree, not in git) the first time."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.fail("the glTF tests need node and npm on PATH (the Khronos glTF validator)")
    package = VALIDATOR_DIR / "node_modules" / "gltf-validator"
    if not (package / "package.json").is_file():
        VALIDATOR_DIR.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(
            [npm, "install", "--prefix", str(VALIDATOR_DIR), "--no-audit", "--no-fund",
             "gltf-validator"],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        if done.returncode != 0:
            pytest.fail(f"npm could not install gltf-validator:\n{done.stderr}")
    script = VALIDATOR_DIR / "validate.js"
    script.write_text(VALIDATE_JS)

    def validate(path: Path) -> dict:
        out = subprocess.run(
            [node, str(script), str(package), str(path)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    return validate


def cube(half: float = 0.1) -> TriangleMesh:
    v = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))]
    return TriangleMesh(vertices=v, faces=np.array(faces, dtype=np.int32))


def groom(n: int = 40, seed: int = 0) -> Strands:
    """n strands of 5..12 vertices hanging from a sphere of radius 0.09."""
    rng = np.random.default_rng(seed)
    counts = rng.integers(5, 13, size=n)
    normals = rng.normal(size=(n, 3))
    normals[:, 1] = np.abs(normals[:, 1])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    lines = [
        normals[i] * 0.09 + np.linspace(0, 0.2, c)[:, None] * (normals[i] * 0.3 + [0, -1, 0])
        for i, c in enumerate(counts)
    ]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return Strands(
        points=np.concatenate(lines).astype(np.float32),
        offsets=offsets,
        region=np.zeros(n, np.int16),
        root_normal=normals.astype(np.float32),
        root_map=np.zeros((n, 2), np.float32),
    )


def settings() -> ir.Render:
    return ir.Render(
        width=64,
        height=64,
        supersample=1,
        camera=preset_camera("front"),
        lights=(),
        ambient=0.3,
        background=(0.5, 0.5, 0.5),
        transparent=False,
        hair_colour=(0.4, 0.25, 0.1),
        hair_colour_variation=0.1,
        root_width=80e-6,
        tip_width=30e-6,
        specular=0.3,
        shininess=40.0,
        head_colour=(0.85, 0.66, 0.55),
        scalp_colour=(0.85, 0.66, 0.55),
        shadows=False,
        shadow_resolution=256,
        coverage_hairs=0,
        tinted_specular=0.0,
        tinted_shift=0.0,
    )


def _accessor_array(doc: pygltflib.GLTF2, blob: bytes, index: int) -> np.ndarray:
    acc = doc.accessors[index]
    view = doc.bufferViews[acc.bufferView]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[acc.componentType]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    data = np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=view.byteOffset)
    return data.reshape(acc.count, width) if width > 1 else data


# ---------------------------------------------------------------- glTF
@pytest.mark.parametrize("name", ["groom.glb", "groom.gltf"])
@pytest.mark.parametrize("mesh", [uv_sphere, cube])
def test_gltf_passes_the_validator_with_the_right_counts(tmp_path, gltf_validator, name, mesh):
    """GIVEN a groom of 40 strands (5..12 vertices) and a head (a UV sphere, a cube)
    WHEN written as .glb and as .gltf (embedded base64 buffer)
    THEN the Khronos validator reports no error and no warning, the hair is one LINES
    primitive with V positions, V colours, V widths and 2 (V - N) uint32 indices, the head
    holds its vertices, unit normals and 3 F indices, and the positions read back exactly."""
    strands, head = groom(), mesh()
    path = tmp_path / name
    size = write_gltf(path, strands, head, settings(), seed=3)
    assert size == path.stat().st_size
    report = gltf_validator(path)
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]
    assert report["issues"]["numWarnings"] == 0, report["issues"]["messages"]

    doc = pygltflib.GLTF2().load(str(path))
    blob = (
        doc.binary_blob()
        if name.endswith(".glb")
        else doc.get_data_from_buffer_uri(doc.buffers[0].uri)
    )
    assert doc.asset.generator.startswith("hairc ")
    meshes = {m.name: m for m in doc.meshes}
    hair = meshes["hair"].primitives[0]
    assert hair.mode == pygltflib.LINES
    v, n = strands.points.shape[0], strands.count
    pos = _accessor_array(doc, blob, hair.attributes.POSITION)
    np.testing.assert_array_equal(pos, strands.points)
    assert doc.accessors[hair.attributes.COLOR_0].count == v
    np.testing.assert_allclose(
        _accessor_array(doc, blob, hair.attributes._WIDTH),
        strand_widths(strands, settings()),
        rtol=1e-6,
    )
    indices = _accessor_array(doc, blob, hair.indices)
    assert indices.dtype == np.uint32 and indices.shape == (2 * (v - n),)
    np.testing.assert_array_equal(indices.reshape(-1, 2), line_indices(strands.offsets))
    body = meshes["head"].primitives[0]
    assert doc.accessors[body.attributes.POSITION].count == head.vertices.shape[0]
    assert doc.accessors[body.indices].count == 3 * head.faces.shape[0]
    normals = _accessor_array(doc, blob, body.attributes.NORMAL)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)


def test_gltf_colours_are_the_render_colours(tmp_path):
    """GIVEN a groom without colours and render settings with a seeded colour jitter
    WHEN exported to .glb with a seed
    THEN COLOR_0 (normalised uint16) holds, per vertex, the linear per-strand colour that
    `render` draws with that seed, and the head material the linear head colour."""
    strands, head = groom(), uv_sphere()
    path = tmp_path / "c.glb"
    write_gltf(path, strands, head, settings(), seed=9)
    doc = pygltflib.GLTF2().load(str(path))
    blob = doc.binary_blob()
    hair = next(m for m in doc.meshes if m.name == "hair").primitives[0]
    rgba = _accessor_array(doc, blob, hair.attributes.COLOR_0) / 65535.0
    expected = strand_colours(strands, settings(), np.random.default_rng(9))
    np.testing.assert_allclose(
        rgba[:, :3], np.repeat(expected, strands.counts, axis=0), atol=1 / 65535
    )
    head_material = next(m for m in doc.materials if m.name == "head")
    np.testing.assert_allclose(
        head_material.pbrMetallicRoughness.baseColorFactor[:3], srgb_to_linear((0.85, 0.66, 0.55))
    )


# ---------------------------------------------------------------- USD
@pytest.mark.parametrize("name", ["groom.usda", "groom.usdc"])
def test_usd_passes_validation_with_the_right_curves(tmp_path, name):
    """GIVEN a groom and a sphere head
    WHEN written as .usda and .usdc
    THEN every registered UsdValidation validator reports no error; the stage is in metres
    with Y up and a default prim; the hair is linear BasisCurves whose curveVertexCounts,
    points and per-vertex widths equal the strands'; the head Mesh has its triangles."""
    strands, head = groom(), uv_sphere()
    path = tmp_path / name
    write_usd(path, strands, head, settings(), seed=1)
    stage = Usd.Stage.Open(str(path))
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    assert [e.GetMessage() for e in errors] == []
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert stage.GetDefaultPrim().GetPath() == "/Groom"
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/Groom/Hair"))
    assert curves.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    np.testing.assert_array_equal(np.array(curves.GetCurveVertexCountsAttr().Get()), strands.counts)
    np.testing.assert_array_equal(np.array(curves.GetPointsAttr().Get()), strands.points)
    assert curves.GetWidthsInterpolation() == UsdGeom.Tokens.vertex
    np.testing.assert_allclose(
        np.array(curves.GetWidthsAttr().Get()), strand_widths(strands, settings()), rtol=1e-6
    )
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Groom/Head"))
    assert len(mesh.GetFaceVertexCountsAttr().Get()) == head.faces.shape[0]
    np.testing.assert_array_equal(
        np.array(mesh.GetFaceVertexIndicesAttr().Get()), head.faces.reshape(-1)
    )


# ---------------------------------------------------------------- OBJ
def test_obj_has_one_polyline_per_strand(tmp_path):
    """GIVEN a groom of 40 strands and a cube head
    WHEN written as OBJ
    THEN there are V_head + V 'v' lines (6 decimals, the values to 1e-6), 12 'f' lines with
    the cube's 1-based indices and 40 'l' lines whose indices enumerate each strand's
    vertices after the head's."""
    strands, head = groom(), cube()
    path = tmp_path / "g.obj"
    size = write_obj(path, strands, head)
    lines = path.read_text().splitlines()
    assert size == path.stat().st_size
    v = [ln for ln in lines if ln.startswith("v ")]
    f = [ln for ln in lines if ln.startswith("f ")]
    polylines = [ln for ln in lines if ln.startswith("l ")]
    assert len(v) == 8 + strands.points.shape[0]
    assert len(f) == 12 and len(polylines) == strands.count
    coords = np.array([[float(t) for t in ln.split()[1:]] for ln in v])
    np.testing.assert_allclose(coords[:8], head.vertices, atol=5e-7)
    np.testing.assert_allclose(coords[8:], strands.points, atol=5e-7)
    faces = np.array([[int(t) for t in ln.split()[1:]] for ln in f])
    np.testing.assert_array_equal(faces, head.faces + 1)
    for i, ln in enumerate(polylines):
        ids = [int(t) for t in ln.split()[1:]]
        assert ids == list(range(9 + strands.offsets[i], 9 + strands.offsets[i + 1]))


# ---------------------------------------------------------------- atomic writes
@pytest.mark.parametrize("name", ["x.glb", "x.gltf", "x.usda", "x.usdc", "x.obj"])
def test_failed_export_leaves_no_file(tmp_path, name):
    """GIVEN a target path that is an existing folder
    WHEN any exporter writes there
    THEN OutputError is raised and the folder holds nothing new (the temporary is gone)."""
    (tmp_path / name).mkdir()
    writers = {
        ".glb": lambda p: write_gltf(p, groom(), cube(), settings()),
        ".gltf": lambda p: write_gltf(p, groom(), cube(), settings()),
        ".usda": lambda p: write_usd(p, groom(), cube(), settings()),
        ".usdc": lambda p: write_usd(p, groom(), cube(), settings()),
        ".obj": lambda p: write_obj(p, groom(), cube()),
    }
    with pytest.raises(OutputError):
        writers[Path(name).suffix](tmp_path / name)
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_glb_failing_mid_write_leaves_no_file(tmp_path, monkeypatch):
    """GIVEN a .glb writer whose disk fills up after the JSON chunk
    WHEN the groom is exported
    THEN OutputError is raised and neither the target nor a temporary file remains."""

    def fill_up(f, doc, blob, target):
        f.write(b"glTF" + b"\0" * 100)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(gltf_module, "_write_glb", fill_up)
    with pytest.raises(OutputError, match="No space left"):
        write_gltf(tmp_path / "full.glb", groom(), cube(), settings())
    assert list(tmp_path.iterdir()) == []


def _fallocate_calls(monkeypatch, result: int = 0, code: int = 0) -> list[tuple]:
    """files.reserve's libc fallocate replaced: its calls recorded, with each call the size
    of the file it was made on (nothing may be written before the blocks are asked for)."""
    import ctypes
    import os

    calls: list[tuple] = []

    def fake(fd, mode, offset, size):
        calls.append((mode, offset, size, os.fstat(fd).st_size))
        ctypes.set_errno(code)
        return result

    monkeypatch.setattr(files, "_fallocate", lambda: fake)
    return calls


def test_a_large_output_asks_for_its_blocks_before_writing(tmp_path, monkeypatch):
    """GIVEN a cyHair groom of 1.2 MB and a small one of 12 KB WHEN written THEN the large
    file's blocks are asked for at once, all of its bytes before one is written, and it reads
    back the same; the small one writes without asking."""
    calls = _fallocate_calls(monkeypatch)
    big = np.random.default_rng(1).normal(size=(100_000, 3)).astype(np.float32)
    offsets = np.arange(0, 100_001, 100)
    write_cyhair(tmp_path / "big.hair", big, offsets)
    size = (tmp_path / "big.hair").stat().st_size
    assert calls == [(0, 0, size, 0)]
    points, back = read_strands(tmp_path / "big.hair")
    np.testing.assert_array_equal(points, big)
    np.testing.assert_array_equal(back, offsets)
    write_cyhair(tmp_path / "small.hair", big[:1000], offsets[:11])
    assert len(calls) == 1


def test_a_large_glb_asks_for_its_blocks_before_writing(tmp_path, monkeypatch):
    """GIVEN a groom whose .glb is over 1 MiB WHEN written THEN its blocks are asked for once,
    the file's whole size, before its first byte."""
    calls = _fallocate_calls(monkeypatch)
    write_gltf(tmp_path / "big.glb", groom(n=20_000), cube(), settings())
    assert calls == [(0, 0, (tmp_path / "big.glb").stat().st_size, 0)]
    assert calls[0][2] > files.RESERVE_BYTES


def test_reserve_allocates_the_blocks_it_is_asked_for(tmp_path):
    """GIVEN an empty file on this machine's filesystem WHEN 3 GB + 5 bytes are reserved for it
    (a size past 32 bits: the call's arguments are 64-bit) THEN the call succeeds and the file
    is that long (skipped where the filesystem has no fallocate or no room)."""
    import ctypes
    import errno
    import os

    call = files._fallocate()
    if call is None:
        pytest.skip("no fallocate on this system")
    path = tmp_path / "reserved"
    size = 3 * 1024**3 + 5
    with open(path, "wb") as f:
        result = call(f.fileno(), 0, 0, size)
        code = ctypes.get_errno()
    if result != 0 and code in (errno.EOPNOTSUPP, errno.ENOSPC):
        pytest.skip(f"this filesystem cannot reserve 3 GB here: {os.strerror(code)}")
    assert result == 0, os.strerror(code)
    assert os.stat(path).st_size == size


def test_a_disk_too_full_for_an_output_fails_before_writing_it(tmp_path, monkeypatch):
    """GIVEN a previous output and a disk that has no room for the new one (fallocate: ENOSPC)
    WHEN it is written THEN OutputError names the full disk, nothing new remains in the folder
    and the previous output is whole; on a filesystem without fallocate (EOPNOTSUPP) the
    file is written all the same."""
    import errno

    target = tmp_path / "x.hair"
    target.write_bytes(b"previous")
    big = np.zeros((100_000, 3), np.float32)
    offsets = np.arange(0, 100_001, 100)
    _fallocate_calls(monkeypatch, -1, errno.ENOSPC)
    with pytest.raises(OutputError, match="No space left"):
        write_cyhair(target, big, offsets)
    assert [p.name for p in tmp_path.iterdir()] == ["x.hair"]
    assert target.read_bytes() == b"previous"
    _fallocate_calls(monkeypatch, -1, errno.EOPNOTSUPP)
    write_cyhair(target, big, offsets)
    np.testing.assert_array_equal(read_strands(target)[0], big)


# ---------------------------------------------------------------- dispatch
def test_write_groom_dispatches_on_format(tmp_path):
    """GIVEN a grown groom (strands, head, style with render settings and a seed)
    WHEN write_groom writes .glb, .gltf, .usdc, .obj and .hair (cyHair) by extension, and
    an unknown format is asked for
    THEN each file is written in its format (cyHair reads back with the same counts) and the
    unknown format raises OutputError."""
    strands = groom()
    g = SimpleNamespace(strands=strands, head=cube(), style=SimpleNamespace(seed=4,
                        render=settings()))  # fmt: skip
    for name in ("a.glb", "a.gltf", "a.usdc", "a.obj", "a.hair"):
        write_groom(g, tmp_path / name)
    assert (tmp_path / "a.glb").read_bytes()[:4] == b"glTF"
    assert json.loads((tmp_path / "a.gltf").read_text())["asset"]["version"] == "2.0"
    assert (tmp_path / "a.usdc").read_bytes()[:8] == b"PXR-USDC"
    assert (tmp_path / "a.obj").read_text().count("\nl ") == strands.count
    points, offsets = read_strands(tmp_path / "a.hair")
    np.testing.assert_array_equal(offsets, strands.offsets)
    np.testing.assert_allclose(points, strands.points)
    with pytest.raises(OutputError, match="unknown export format"):
        write_groom(g, tmp_path / "a.xyz", "xyz")


# ---------------------------------------------------------------- strands for datasets and engines
def _curly(n: int = 30, seed: int = 5) -> Strands:
    """n helical strands of 20..90 unevenly spaced vertices (a groom's varying counts)."""
    rng = np.random.default_rng(seed)
    lines = []
    for _ in range(n):
        m = int(rng.integers(20, 91))
        t = np.sort(rng.uniform(0.0, 1.0, m))
        t[0], t[-1] = 0.0, 1.0
        a = t * rng.uniform(4, 20) + rng.uniform(0, 6)
        root = rng.normal(size=3) * 0.05 + [0.0, 0.1, 0.0]
        lines.append(root + np.stack([0.01 * np.cos(a), -0.3 * t, 0.01 * np.sin(a)], axis=1))
    counts = [len(p) for p in lines]
    return Strands(
        points=np.concatenate(lines).astype(np.float32),
        offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        region=np.zeros(n, np.int16),
        root_normal=np.tile(np.float32([0, 1, 0]), (n, 1)),
        root_map=np.zeros((n, 2), np.float32),
    )


def _groom_of(strands: Strands) -> SimpleNamespace:
    return SimpleNamespace(strands=strands, head=cube(), style=SimpleNamespace(seed=2,
                           render=settings()))  # fmt: skip


def test_usc_export_reads_back_as_the_same_strands(tmp_path):
    """GIVEN a groom of strands with different vertex counts WHEN written as USC-HairSalon
    .data (by extension) and read back by the reader that imports sweeps THEN the points and
    offsets are exactly the groom's, and the file has the format's size."""
    strands = _curly()
    write_groom(_groom_of(strands), tmp_path / "groom.data")
    points, offsets = read_strands(tmp_path / "groom.data")
    np.testing.assert_array_equal(offsets, strands.offsets)
    np.testing.assert_array_equal(points, strands.points)
    size = (tmp_path / "groom.data").stat().st_size
    assert size == 4 + 4 * strands.count + 12 * len(strands.points)


def test_tfx_export_reads_back_as_the_strands_resampled(tmp_path):
    """GIVEN a groom of strands with different vertex counts WHEN written as TressFX (by
    extension) and read back by the TressFX reader THEN it is version 4.0 with 32 vertices per
    strand in TressFX's left-handed frame (z negated): roots and tips are the groom's, every
    vertex lies on its strand's polyline, evenly spaced along its arc length, and inverse mass
    is 0 at the roots."""
    from hairc.runtime.export import TFX_VERTICES
    from hairc.runtime.formats.tfx import read_tfx

    strands = _curly()
    write_groom(_groom_of(strands), tmp_path / "groom.tfx")
    hair = read_tfx(tmp_path / "groom.tfx")
    assert hair.version == 4.0
    np.testing.assert_array_equal(hair.offsets, np.arange(strands.count + 1) * TFX_VERTICES)
    assert np.all(hair.inverse_mass[hair.offsets[:-1]] == 0.0)
    back = hair.points.astype(np.float64) * [1.0, 1.0, -1.0]
    for j in range(strands.count):
        original = strands.strand(j).astype(np.float64)
        got = back[j * TFX_VERTICES : (j + 1) * TFX_VERTICES]
        np.testing.assert_allclose(got[[0, -1]], original[[0, -1]], atol=1e-6)
        a, ab = original[:-1], np.diff(original, axis=0)
        w = np.clip(np.einsum("pij,ij->pi", got[:, None] - a, ab) / np.sum(ab * ab, 1), 0, 1)
        gap = np.linalg.norm(got[:, None] - (a + w[..., None] * ab), axis=2)  # (point, segment)
        on = np.argmin(gap, axis=1)
        assert gap[np.arange(len(got)), on].max() < 1e-6  # on the polyline
        seg = np.linalg.norm(ab, axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])[on] + w[np.arange(len(got)), on] * seg[on]
        np.testing.assert_allclose(np.diff(arc), arc[-1] / (TFX_VERTICES - 1), rtol=1e-3)


def test_the_cli_builds_the_new_formats(tmp_path):
    """GIVEN a stdlib style WHEN `hairc build` writes .tfx and .data (and --format names one)
    THEN both exit 0 and read back with the groom's strand count."""
    from hairc.cli import main

    for name, fmt in (("a.tfx", []), ("a.data", []), ("b.bin", ["--format", "usc"])):
        code = main(["build", "stdlib:bob", "--hairs", "150", "-o", str(tmp_path / name), *fmt])
        assert code == 0
    n = len(read_strands(tmp_path / "a.data")[1]) - 1
    assert 100 < n <= 150
    assert len(read_strands(tmp_path / "a.tfx")[1]) - 1 == n
    assert len(read_strands(tmp_path / "b.bin", "usc")[1]) - 1 == n


class _Recording:
    """A binary file that records the size of every write it is handed."""

    def __init__(self, f):
        self.f = f
        self.sizes: list[int] = []

    def write(self, data) -> int:
        self.sizes.append(memoryview(data).nbytes)
        return self.f.write(data)


def test_a_large_array_is_written_in_pieces_no_larger_than_the_limit(tmp_path):
    """GIVEN 10 pieces and some of points, a 3-byte header and an empty array WHEN written by
    write_pieces THEN no write(2) is handed more than WRITE_PIECE bytes (Linux fills larger
    writes with folios of up to 2 MiB, slow to touch first on virtual machines), the pieces
    follow one another and the file holds the bytes in order."""
    rng = np.random.default_rng(2)
    points = rng.normal(size=(2 * files.WRITE_PIECE * 5 // 12 + 7, 3)).astype(np.float32)
    path = tmp_path / "pieces.bin"
    with open(path, "wb") as raw:
        f = _Recording(raw)
        for data in (b"abc", points, np.zeros(0, np.uint8)):
            files.write_pieces(f, data)
    assert max(f.sizes) <= files.WRITE_PIECE
    assert f.sizes[0] == 3 and sum(f.sizes) == 3 + points.nbytes
    assert f.sizes[1:-2] == [files.WRITE_PIECE] * (len(f.sizes) - 3)  # whole pieces, the rest last
    assert path.read_bytes() == b"abc" + points.tobytes()


def test_large_outputs_reach_the_file_in_pieces(tmp_path, monkeypatch):
    """GIVEN a cyHair groom and a .glb of over 1 MiB WHEN written THEN each reaches its file
    in writes of at most WRITE_PIECE bytes, and reads back whole."""
    import builtins

    sizes: list[int] = []
    real_open = builtins.open

    def recording_open(file, mode="r", *args, **kwargs):
        f = real_open(file, mode, *args, **kwargs)
        # the outputs' own files only (beside them: atomic_path's temporary), not the kernel
        # cache's that numba writes when a first run compiles the writers' kernels
        if "w" in mode and "b" in mode and Path(str(file)).parent == tmp_path:
            write = f.write

            def counted(data):
                sizes.append(memoryview(data).nbytes)
                return write(data)

            f.write = counted
        return f

    monkeypatch.setattr(builtins, "open", recording_open)
    big = np.random.default_rng(3).normal(size=(200_000, 3)).astype(np.float32)
    offsets = np.arange(0, 200_001, 100)
    write_cyhair(tmp_path / "big.hair", big, offsets)
    assert sum(sizes) == (tmp_path / "big.hair").stat().st_size > 2 * files.WRITE_PIECE
    assert max(sizes) <= files.WRITE_PIECE
    monkeypatch.setattr(builtins, "open", real_open)
    points, back = read_strands(tmp_path / "big.hair")
    np.testing.assert_array_equal(points, big)
    np.testing.assert_array_equal(back, offsets)
    monkeypatch.setattr(builtins, "open", recording_open)
    sizes.clear()
    write_gltf(tmp_path / "big.glb", groom(n=20_000), cube(), settings())
    assert sum(sizes) == (tmp_path / "big.glb").stat().st_size > 2 * files.WRITE_PIECE
    assert max(sizes) <= files.WRITE_PIECE


@pytest.mark.parametrize("block", [7, 64, 1 << 18])
def test_a_cyhair_groom_made_block_by_block_is_the_whole_arrays_file(tmp_path, monkeypatch, block):
    """GIVEN a groom of strands of 5..12 vertices, with the render's taper and seeded colour
    jitter, and blocks of at least 7, 64 or 2^18 points WHEN `hairc build`'s cyHair writer
    writes it (each vertex's width and colour made for a block of whole strands at a time)
    THEN the file is byte for byte the one written from the whole arrays (strand_widths, and
    each strand's colour at every vertex), and no fill is asked for more than a block and a
    strand of points."""
    from hairc.runtime.formats import cyhair

    monkeypatch.setattr(cyhair, "BLOCK_POINTS", block)
    strands = groom(n=300, seed=5)
    render = settings()
    g = SimpleNamespace(strands=strands, head=cube(), style=SimpleNamespace(seed=4, render=render))
    sizes: list[int] = []
    real = cyhair._filled

    def counted(fill, offsets, width):
        for part in real(fill, offsets, width):
            sizes.append(part.nbytes // (4 * width))
            yield part

    monkeypatch.setattr(cyhair, "_filled", counted)
    write_groom(g, tmp_path / "blocks.hair")
    colours = strand_colours(strands, render, np.random.default_rng(write_groom_seed(4)))
    whole = np.repeat(colours, np.diff(strands.offsets), axis=0)
    write_cyhair(tmp_path / "whole.hair", strands.points, strands.offsets,
                 thickness=strand_widths(strands, render), colour=whole)  # fmt: skip
    assert (tmp_path / "blocks.hair").read_bytes() == (tmp_path / "whole.hair").read_bytes()
    v = strands.points.shape[0]
    assert sum(sizes) == 2 * v  # thickness, then colours
    assert max(sizes) <= min(block, v) + 12
    assert len(sizes) >= (4 if block < v else 2)  # more than one block where they are small


def write_groom_seed(seed: int):
    """The colour stream write_groom gives a style of this seed (the render's)."""
    from hairc.runtime.streams import stage

    return stage(seed, "render")


def test_an_output_made_as_it_is_written_is_reserved_and_checked_against_its_size(
    tmp_path, monkeypatch
):
    """GIVEN chunks made as they are written (an iterator) and their total WHEN written THEN
    the total is reserved before the first byte and the file is whole; a total that the
    chunks do not add up to fails (a reserve would have padded the file with zeros) and
    leaves no file."""
    calls = _fallocate_calls(monkeypatch)
    parts = [np.full(files.RESERVE_BYTES // 4, k, np.float32) for k in range(3)]
    size = sum(p.nbytes for p in parts)
    files.write_atomic(tmp_path / "made.bin", iter(parts), size=size)
    assert calls == [(0, 0, size, 0)]
    assert (tmp_path / "made.bin").read_bytes() == b"".join(p.tobytes() for p in parts)
    with pytest.raises(ValueError, match="announced"):
        files.write_atomic(tmp_path / "short.bin", iter(parts[:2]), size=size)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["made.bin"]
