"""The file formats hairc reads and writes: one table. The checker takes a sweep's or a mesh's
format from it (by extension, or `format:` for sweeps), `hairc build -o` and `hairc render -o`
pick the writer by it, the runtime's readers and writers are keyed by its names, and the docs
print it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import PurePath


@dataclass(frozen=True)
class FileFormat:
    name: str  # as `curves(format: NAME)` and `--format NAME` say it
    extensions: tuple[str, ...]
    title: str
    strands: bool  # `curves("file")` reads its strands as original sweeps (§3.4)
    mesh: bool  # `head = mesh("file")` reads its triangles
    output: bool  # `hairc build -o file` writes the groom in it
    image: bool = False  # `hairc render -o file` writes the picture in it


_STRANDS, _MESH, _OUTPUT, _IMAGE = "strands", "mesh", "output", "image"


def _row(name: str, extensions: tuple[str, ...], title: str, *roles: str) -> FileFormat:
    return FileFormat(name, extensions, title, _STRANDS in roles, _MESH in roles,
                      _OUTPUT in roles, _IMAGE in roles)  # fmt: skip


FORMATS: tuple[FileFormat, ...] = (
    _row("cyhair", (".hair",), "cyHair binary strands (Cem Yuksel)", _STRANDS, _OUTPUT),
    _row("usc", (".data",), "USC-HairSalon binary strands", _STRANDS, _OUTPUT),
    _row("tfx", (".tfx",), "AMD TressFX binary strands", _STRANDS, _OUTPUT),
    _row("glb", (".glb",), "glTF 2.0 binary: hair as LINES, the head", _STRANDS, _MESH, _OUTPUT),
    _row("gltf", (".gltf",), "glTF 2.0 JSON: hair as LINES, the head", _STRANDS, _MESH, _OUTPUT),
    _row("usd", (".usda", ".usdc", ".usd"), "USD: BasisCurves hair, the head", _STRANDS, _OUTPUT),
    _row("obj", (".obj",), "Wavefront OBJ: `l` polylines, the head", _STRANDS, _MESH, _OUTPUT),
    _row("npz", (".npz",), "NumPy arrays: points, offsets, roots, per strand", _OUTPUT),
    _row("png", (".png",), "PNG: 8-bit sRGB, alpha where not opaque", _IMAGE),
    _row("exr", (".exr",), "OpenEXR: half float, linear, alpha", _IMAGE),
    _row("tiff", (".tif", ".tiff"), "TIFF: 16-bit sRGB", _IMAGE),
)

BY_NAME: dict[str, FileFormat] = {f.name: f for f in FORMATS}
STRAND_FORMATS = tuple(f.name for f in FORMATS if f.strands)
MESH_FORMATS = tuple(f.name for f in FORMATS if f.mesh)
OUTPUT_FORMATS = tuple(f.name for f in FORMATS if f.output)
IMAGE_FORMATS = tuple(f.name for f in FORMATS if f.image)


def by_extension(path: str, role: str) -> FileFormat | None:
    """The format of `path` by its extension among those with `role` ("strands", "mesh",
    "output" or "image"), or None."""
    ext = PurePath(path).suffix.lower()
    for f in FORMATS:
        if getattr(f, role) and ext in f.extensions:
            return f
    return None


def extensions(role: str) -> tuple[str, ...]:
    """Every extension of the formats with `role`, in table order."""
    return tuple(e for f in FORMATS if getattr(f, role) for e in f.extensions)
