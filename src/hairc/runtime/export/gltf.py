"""glTF 2.0 export (.glb, or .gltf with the buffer embedded as base64), via pygltflib.

Two meshes under the default scene: "head", indexed triangles (POSITION with min/max,
NORMAL, a material in the head colour) and "hair", one LINES primitive (mode 1) indexing
every strand segment (uint32), with POSITION (float VEC3, min/max), COLOR_0 (normalised
uint16 VEC4, linear) and the application-specific `_WIDTH` (float SCALAR, metres). glTF's
units are metres and its up axis is +Y, like hairc's.

The document model comes from pygltflib; the binary chunk is streamed from the numpy
arrays (no concatenated copy), so a 15-million-vertex groom writes at disk speed.
"""

from __future__ import annotations

import base64
import os
import struct
from typing import Any

import numpy as np
import pygltflib as gl

from hairc import __version__, ir
from hairc.errors import OutputError
from hairc.files import RESERVE_BYTES, atomic_path, reserve, write_pieces
from hairc.runtime.bounds import bounds
from hairc.runtime.export import (
    head_colour,
    line_indices,
    strand_base_colours,
    vertex_colours_unorm16,
    vertex_widths,
)
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.strands import Strands

_GLB_MAGIC = 0x46546C67  # "glTF"
_JSON_CHUNK = 0x4E4F534A
_BIN_CHUNK = 0x004E4942
_MAX_GLB = 2**32 - 1


class _Blob:
    """The binary buffer as a list of 4-byte aligned numpy parts."""

    def __init__(self) -> None:
        self.parts: list[np.ndarray] = []
        self.size = 0

    def add(self, array: np.ndarray) -> tuple[int, int]:
        data = np.ascontiguousarray(array)
        offset = self.size
        self.parts.append(data)
        self.size += data.nbytes
        pad = -self.size % 4
        if pad:
            self.parts.append(np.zeros(pad, dtype=np.uint8))
            self.size += pad
        return offset, data.nbytes

    def write(self, f: Any) -> None:
        for part in self.parts:
            write_pieces(f, part)

    def tobytes(self) -> bytes:
        return b"".join(memoryview(p).cast("B").tobytes() for p in self.parts)


def _accessor(
    doc: gl.GLTF2,
    blob: _Blob,
    array: np.ndarray,
    component: int,
    kind: str,
    target: int,
    *,
    normalized: bool = False,
    min_max: tuple[list[float], list[float]] | None = None,
) -> int:
    offset, length = blob.add(array)
    doc.bufferViews.append(gl.BufferView(buffer=0, byteOffset=offset, byteLength=length,
                                         target=target))  # fmt: skip
    accessor = gl.Accessor(
        bufferView=len(doc.bufferViews) - 1,
        componentType=component,
        count=int(array.shape[0]),
        type=kind,
        normalized=True if normalized else None,
    )
    if min_max is not None:
        accessor.min, accessor.max = min_max
    doc.accessors.append(accessor)
    return len(doc.accessors) - 1


def _unit_normals(mesh: TriangleMesh) -> np.ndarray:
    n = np.asarray(mesh.vertex_normals(), dtype=np.float64)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 1e-12, n / np.maximum(length, 1e-30), [0.0, 1.0, 0.0])
    return n.astype(np.float32)


def _min_max(points: np.ndarray) -> tuple[list[float], list[float]]:
    lo, hi = bounds(points)
    return [float(np.float32(v)) for v in lo], [float(np.float32(v)) for v in hi]


def build_gltf(
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render | None = None,
    seed: Any = 0,
) -> tuple[gl.GLTF2, _Blob]:
    """The glTF document and its binary buffer (not yet written)."""
    doc = gl.GLTF2(asset=gl.Asset(version="2.0", generator=f"hairc {__version__}"))
    doc.scene = 0
    doc.scenes = [gl.Scene(name="hairc", nodes=[])]
    blob = _Blob()
    if head is not None and head.faces.shape[0]:
        verts = np.ascontiguousarray(head.vertices, dtype=np.float32)
        colour = head_colour(settings)
        doc.materials.append(
            gl.Material(
                name="head",
                pbrMetallicRoughness=gl.PbrMetallicRoughness(
                    baseColorFactor=[float(c) for c in colour] + [1.0],
                    metallicFactor=0.0,
                    roughnessFactor=0.8,
                ),
            )
        )
        position = _accessor(doc, blob, verts, gl.FLOAT, gl.VEC3, gl.ARRAY_BUFFER,
                             min_max=_min_max(verts))  # fmt: skip
        normal = _accessor(doc, blob, _unit_normals(head), gl.FLOAT, gl.VEC3, gl.ARRAY_BUFFER)
        faces = np.ascontiguousarray(head.faces, dtype=np.uint32).reshape(-1)
        index = _accessor(doc, blob, faces, gl.UNSIGNED_INT, gl.SCALAR, gl.ELEMENT_ARRAY_BUFFER)
        prim = gl.Primitive(
            attributes=gl.Attributes(POSITION=position, NORMAL=normal),
            indices=index,
            mode=gl.TRIANGLES,
            material=len(doc.materials) - 1,
        )
        doc.meshes.append(gl.Mesh(name="head", primitives=[prim]))
        doc.nodes.append(gl.Node(name="head", mesh=len(doc.meshes) - 1))
        doc.scenes[0].nodes.append(len(doc.nodes) - 1)
    if strands is not None and strands.count:
        points = np.ascontiguousarray(strands.points, dtype=np.float32)
        colours, per_vertex = strand_base_colours(strands, settings, seed)
        doc.materials.append(
            gl.Material(
                name="hair",
                pbrMetallicRoughness=gl.PbrMetallicRoughness(
                    baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=0.4
                ),
            )
        )
        position = _accessor(doc, blob, points, gl.FLOAT, gl.VEC3, gl.ARRAY_BUFFER,
                             min_max=_min_max(points))  # fmt: skip
        rgba = vertex_colours_unorm16(colours, per_vertex, strands.offsets)
        colour = _accessor(doc, blob, rgba, gl.UNSIGNED_SHORT, gl.VEC4, gl.ARRAY_BUFFER,
                           normalized=True)  # fmt: skip
        widths = vertex_widths(strands, settings)
        width = _accessor(doc, blob, widths, gl.FLOAT, gl.SCALAR, gl.ARRAY_BUFFER)
        pairs = line_indices(strands.offsets).reshape(-1)
        index = _accessor(doc, blob, pairs, gl.UNSIGNED_INT, gl.SCALAR, gl.ELEMENT_ARRAY_BUFFER)
        prim = gl.Primitive(
            attributes=gl.Attributes(POSITION=position, COLOR_0=colour, _WIDTH=width),
            indices=index,
            mode=gl.LINES,
            material=len(doc.materials) - 1,
        )
        doc.meshes.append(gl.Mesh(name="hair", primitives=[prim]))
        doc.nodes.append(gl.Node(name="hair", mesh=len(doc.meshes) - 1))
        doc.scenes[0].nodes.append(len(doc.nodes) - 1)
    if blob.size:
        doc.buffers.append(gl.Buffer(byteLength=blob.size))
    return doc, blob


def _json_bytes(doc: gl.GLTF2) -> bytes:
    return doc.gltf_to_json(separators=(",", ":"), indent=None).encode("utf-8")


def write_gltf(
    path: str | os.PathLike[str],
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render | None = None,
    *,
    seed: Any = 0,
    binary: bool | None = None,
) -> int:
    """Write a .glb (binary) or .gltf (JSON with the buffer as a base64 data URI) file
    atomically; `binary` None decides by the extension. Returns the file size in bytes."""
    target = str(path)
    if binary is None:
        ext = os.path.splitext(target)[1].lower()
        if ext not in (".glb", ".gltf"):
            raise OutputError(
                f"cannot tell glTF from the extension {ext or '(none)'!r}",
                hint="use .glb or .gltf",
                path=target,
            )
        binary = ext == ".glb"
    doc, blob = build_gltf(strands, head, settings, seed)
    try:
        with atomic_path(target) as tmp, open(tmp, "wb") as f:
            if binary:
                _write_glb(f, doc, blob, target)
            else:
                if blob.size:
                    encoded = base64.b64encode(blob.tobytes()).decode("ascii")
                    doc.buffers[0].uri = "data:application/octet-stream;base64," + encoded
                f.write(_json_bytes(doc))
            size = f.tell()
    except OSError as err:
        raise OutputError(f"cannot write the file: {err.strerror or err}", path=target) from err
    return size


def _write_glb(f: Any, doc: gl.GLTF2, blob: _Blob, target: str) -> None:
    text = _json_bytes(doc)
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + (8 + blob.size if blob.size else 0)
    if total > _MAX_GLB:
        raise OutputError(
            f"the groom needs {total / 2**30:.1f} GiB, over the 4 GiB limit of a .glb file",
            hint="export fewer hairs, or write USD",
            path=target,
        )
    if total >= RESERVE_BYTES:
        reserve(f.fileno(), total)  # a full disk fails here, before a byte is written
    f.write(struct.pack("<III", _GLB_MAGIC, 2, total))
    f.write(struct.pack("<II", len(text), _JSON_CHUNK))
    f.write(text)
    if blob.size:
        f.write(struct.pack("<II", blob.size, _BIN_CHUNK))
        blob.write(f)
