"""glTF 2.0 line primitives (.glb / .gltf) read back as strands, for imported sweeps (§3.4).

Every mesh primitive of mode LINES (1) or LINE_STRIP (3) reachable from the default scene is
read with its node's world transform applied (glTF units: metres, +Y up, like hairc's); other
modes (triangles, points, LINE_LOOP) are ignored. A LINE_STRIP is one strand. LINES are index
pairs (a_i, b_i): segment i + 1 continues the strand of segment i when a_{i+1} == b_i, or when
the two vertices sit at the same position (non-indexed exporters repeat shared vertices), so
hairc's own `export.gltf` hair (one LINES primitive of every strand segment) reads back as
its strands, in order. Buffers may be the GLB binary chunk, base64 data URIs, or sidecar files
relative to the .gltf.
"""

from __future__ import annotations

import base64
import binascii
import os
import warnings
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import numpy as np
import pygltflib

from hairc.errors import InputError
from hairc.files import read_bytes

LINES = 1
LINE_STRIP = 3
TRIANGLES = 4  # glTF's default mode

_COMPONENT = {5120: "i1", 5121: "u1", 5122: "i2", 5123: "u2", 5125: "u4", 5126: "f4"}
_INDEX_COMPONENTS = (5121, 5123, 5125)
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_MAX_DEPTH = 256  # node nesting (a deeper graph is a cycle or a broken file)
_CORRUPT = "the file looks truncated or corrupt: export it again as glTF 2.0"


def read_gltf_lines(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 (V, 3), offsets int64 (N+1,)) of the line primitives of a glTF file,
    in the world frame of its default scene (file units, metres by glTF's convention).
    InputError when the file is missing, malformed, or holds no line primitive."""
    where = str(path)
    data = read_bytes(path, "glTF")
    doc = _parse(data, where)
    try:
        points, counts = _lines(doc, Path(path), where)
    except InputError:
        raise
    except (TypeError, ValueError, AttributeError, IndexError, KeyError, OverflowError) as exc:
        raise InputError(f"malformed glTF content: {exc}", hint=_CORRUPT, path=where) from None
    offsets = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return points, offsets


def _parse(data: bytes, where: str) -> pygltflib.GLTF2:
    """The document of a .glb (by its magic) or a .gltf (JSON)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if data[:4] == b"glTF":
                doc = pygltflib.GLTF2.load_from_bytes(data)
            else:
                doc = pygltflib.GLTF2.gltf_from_json(data.decode("utf-8"))
    except Exception as exc:  # pygltflib raises many kinds on malformed input
        raise InputError(
            f"cannot read the glTF file: {exc}",
            hint="check that it is valid glTF 2.0 (.gltf JSON or .glb binary)",
            path=where,
        ) from None
    if not isinstance(doc, pygltflib.GLTF2):
        raise InputError("the glTF file holds no JSON document", hint=_CORRUPT, path=where)
    return doc


def _lines(doc: pygltflib.GLTF2, path: Path, where: str) -> tuple[np.ndarray, np.ndarray]:
    """All strands' points (float32) and point counts, in scene traversal order."""
    buffers: dict[int, bytes] = {}
    nodes = doc.nodes or []
    meshes = doc.meshes or []
    scene_index = doc.scene or 0
    if doc.scenes:
        if not 0 <= scene_index < len(doc.scenes):
            raise InputError(
                f"glTF default scene {scene_index} does not exist", hint=_CORRUPT, path=where
            )
        roots = list(doc.scenes[scene_index].nodes or [])
    else:  # no scene: every node that is nobody's child
        children = {c for n in nodes for c in (n.children or [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    all_points: list[np.ndarray] = []
    all_counts: list[np.ndarray] = []
    found = False
    stack = [(i, np.eye(4), 0) for i in reversed(roots)]
    while stack:
        index, parent, depth = stack.pop()
        if depth > _MAX_DEPTH or not 0 <= index < len(nodes):
            raise InputError(
                f"glTF node {index} is missing or nested too deep", hint=_CORRUPT, path=where
            )
        node = nodes[index]
        world = parent @ node_matrix(node)
        stack.extend((c, world, depth + 1) for c in reversed(node.children or []))
        if node.mesh is None:
            continue
        if not 0 <= node.mesh < len(meshes):
            raise InputError(f"glTF node {index} names a missing mesh", hint=_CORRUPT, path=where)
        for prim in meshes[node.mesh].primitives or []:
            mode = prim.mode if prim.mode is not None else TRIANGLES
            if mode not in (LINES, LINE_STRIP):
                continue
            found = True
            points, counts = _primitive_strands(doc, buffers, prim, mode, path, where)
            if not np.array_equal(world, np.eye(4)):
                points = points.astype(np.float64) @ world[:3, :3].T + world[:3, 3]
            all_points.append(np.asarray(points, dtype=np.float32))
            all_counts.append(counts)
    if not found:
        raise InputError(
            "no line primitives in the glTF file's default scene",
            hint="a sweep file needs hair as LINES or LINE_STRIP primitives (hairc export)",
            path=where,
        )
    points = np.concatenate(all_points).reshape(-1, 3)
    if not np.all(np.isfinite(points)):
        raise InputError("glTF line positions hold NaN or infinity", path=where)
    return points, np.concatenate(all_counts).astype(np.int64)


def _primitive_strands(
    doc: pygltflib.GLTF2,
    buffers: dict[int, bytes],
    prim: Any,
    mode: int,
    path: Path,
    where: str,
) -> tuple[np.ndarray, np.ndarray]:
    """(points (V, 3), counts (N,)) of one LINES or LINE_STRIP primitive, in its mesh frame."""
    attributes = prim.attributes
    position = getattr(attributes, "POSITION", None) if attributes is not None else None
    if position is None:
        raise InputError("a glTF line primitive has no POSITION", hint=_CORRUPT, path=where)
    pos = accessor(doc, buffers, position, path, where)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise InputError("glTF POSITION must be VEC3", hint=_CORRUPT, path=where)
    if prim.indices is not None:
        acc = doc.accessors[prim.indices]
        if acc.componentType not in _INDEX_COMPONENTS or acc.type != "SCALAR":
            raise InputError(
                f"glTF indices (accessor {prim.indices}) must be unsigned integer scalars",
                hint=_CORRUPT,
                path=where,
            )
        idx = accessor(doc, buffers, prim.indices, path, where).reshape(-1).astype(np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= pos.shape[0]):
            raise InputError(
                f"a glTF line index is out of range ({pos.shape[0]} positions)",
                hint=_CORRUPT,
                path=where,
            )
    else:
        idx = np.arange(pos.shape[0], dtype=np.int64)
    if mode == LINE_STRIP:
        if idx.size < 2:  # no segment: nothing to sweep along
            return np.zeros((0, 3), dtype=np.float32), np.zeros(0, dtype=np.int64)
        return pos[idx], np.array([idx.size], dtype=np.int64)
    if idx.size % 2:
        raise InputError(
            f"a glTF LINES primitive has an odd number of vertices ({idx.size})",
            hint=_CORRUPT,
            path=where,
        )
    pairs = idx.reshape(-1, 2)
    if not len(pairs):
        return np.zeros((0, 3), dtype=np.float32), np.zeros(0, dtype=np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    # segment i + 1 continues segment i's strand when it starts where i ends
    joined = (a[1:] == b[:-1]) | np.all(pos[a[1:]] == pos[b[:-1]], axis=1)
    starts = np.concatenate([[True], ~joined])
    keep = np.stack([starts, np.ones_like(starts)], axis=1).reshape(-1)  # a_i only at a start
    vertex = pairs.reshape(-1)[keep]
    counts = np.bincount(np.cumsum(starts) - 1) + 1
    return pos[vertex], counts.astype(np.int64)


def _buffer(
    doc: pygltflib.GLTF2, buffers: dict[int, bytes], i: int, path: Path, where: str
) -> bytes:
    """The bytes of buffer i (GLB chunk, data URI or sidecar file), read once."""
    if i in buffers:
        return buffers[i]
    if not 0 <= i < len(doc.buffers or []):
        raise InputError(f"glTF buffer {i} does not exist", hint=_CORRUPT, path=where)
    uri = doc.buffers[i].uri
    if uri is None:
        blob = doc.binary_blob()
        if blob is None:
            raise InputError(f"glTF buffer {i} has no data", hint=_CORRUPT, path=where)
        data = bytes(blob)
    elif uri.startswith("data:"):
        header, _, payload = uri.partition(",")
        try:
            if not header.endswith(";base64"):
                raise ValueError("not base64")
            data = base64.b64decode(payload, validate=True)
        except (ValueError, binascii.Error):
            raise InputError(
                f"glTF buffer {i} has a malformed data URI",
                hint="embed buffers as base64 data URIs",
                path=where,
            ) from None
    else:
        try:
            data = read_bytes(path.parent / unquote(uri), "buffer")
        except InputError as exc:
            raise InputError(
                f"glTF buffer {uri!r}: {exc.message}",
                hint="keep the buffer file beside the .gltf",
                path=where,
            ) from None
    buffers[i] = data
    return data


def accessor(
    doc: pygltflib.GLTF2, buffers: dict[int, bytes], index: int, path: Path, where: str
) -> np.ndarray:
    """Accessor `index` as an (count, width) array: float64 for floats and normalized
    integers (scaled to -1..1 / 0..1), int64 for the other integers."""
    try:
        acc = doc.accessors[index]
        component = np.dtype(_COMPONENT[acc.componentType]).newbyteorder("<")
        width = _WIDTH[acc.type]
    except (IndexError, KeyError, TypeError):
        raise InputError(
            f"glTF accessor {index} is missing or of an unknown type", hint=_CORRUPT, path=where
        ) from None
    if acc.sparse is not None:
        raise InputError(
            f"glTF accessor {index} is sparse", hint="export without sparse accessors", path=where
        )
    count = int(acc.count)
    if count < 0:
        raise InputError(f"glTF accessor {index} has a negative count", hint=_CORRUPT, path=where)
    if acc.bufferView is None:  # glTF: all zeros
        values = np.zeros((count, width), dtype=component)
    else:
        if not 0 <= acc.bufferView < len(doc.bufferViews or []):
            raise InputError(
                f"glTF accessor {index} names a missing buffer view", hint=_CORRUPT, path=where
            )
        view = doc.bufferViews[acc.bufferView]
        data = _buffer(doc, buffers, view.buffer, path, where)
        view_start = int(view.byteOffset or 0)
        start = view_start + int(acc.byteOffset or 0)
        item = component.itemsize * width
        stride = int(view.byteStride or item)
        end = start + stride * (count - 1) + item if count else start
        if stride < item or end > view_start + int(view.byteLength) or end > len(data):
            raise InputError(
                f"glTF accessor {index} runs past its buffer", hint=_CORRUPT, path=where
            )
        raw = np.frombuffer(data, dtype=np.uint8, count=end - start, offset=start)
        if stride == item:
            values = raw.view(component).reshape(count, width)
        else:  # interleaved: gather each element's bytes
            rows = np.lib.stride_tricks.as_strided(raw, shape=(count, item), strides=(stride, 1))
            values = np.ascontiguousarray(rows).view(component).reshape(count, width)
    if component.kind == "f":
        return values.astype(np.float64)
    if acc.normalized:  # glTF 2.0 §3.11: signed c / max(c / (2^(b-1) - 1), -1)
        scale = float(np.iinfo(component).max)
        return np.maximum(values.astype(np.float64) / scale, -1.0)
    return values.astype(np.int64)


def node_matrix(node: Any) -> np.ndarray:
    """A node's local 4x4 (column vectors): its matrix, or T @ R @ S."""
    if node.matrix is not None:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T  # column-major
    m = np.eye(4)
    if node.scale is not None:
        m[:3, :3] = np.diag(np.asarray(node.scale, dtype=np.float64))
    if node.rotation is not None:
        x, y, z, w = (float(c) for c in node.rotation)
        r = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        m[:3, :3] = r @ m[:3, :3]
    if node.translation is not None:
        m[:3, 3] = np.asarray(node.translation, dtype=np.float64)
    return m
