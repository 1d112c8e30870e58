"""The head the hair grows on (§1.1: "the input ... is a polygonal model of a head including the
scalp and face"): the built-in procedural head (its model in head_model.py, shipped as a mesh),
and loaders for OBJ, glTF and GLB meshes.
"""

from __future__ import annotations

import contextlib
import functools
import math
import zipfile
from array import array
from pathlib import Path

import numpy as np

from hairc import ir
from hairc.errors import BudgetError, InputError
from hairc.files import input_problem, read_bytes
from hairc.runtime.head_model import SHIPPED, build_builtin_head, model_digest
from hairc.runtime.mesh import TriangleMesh

MAX_TRIANGLES = 5_000_000  # a head mesh larger than this is refused (BudgetError)
_CORRUPT = "the file looks truncated or corrupt: export the head mesh again"


# ---------------------------------------------------------------- the built-in head
@functools.lru_cache(maxsize=1)
def builtin_head() -> TriangleMesh:
    """The built-in procedural head: metres, cranium centred near the origin, Y up, face +Z.

    About 14.8 cm wide, 19.5 cm deep (forehead to occiput), 23.7 cm chin to crown; cranium,
    forehead, brow ridge, eye sockets with eyes, nose, lips, cheekbones, jaw and chin, ears
    and a neck; closed and outward-wound, 49,152 triangles. `scalp` marks the faces above the
    hairline: above the forehead and temples, above and behind the ears, down to the nape.
    The mesh hairc ships (`head_model.SHIPPED`) when it was made from the model's current
    source, else the one built from the model and kept beside the kernel cache (building it
    compiles the model's kernels on a fresh machine, about 15 s, and takes 0.6 s after); the
    arrays are read-only."""
    shipped = _read_head(SHIPPED, model_digest())
    if shipped is not None:
        return shipped
    cached = _read_head(_head_cache())
    if cached is not None:
        return cached
    mesh = build_builtin_head()
    _write_cached_head(mesh)
    return mesh


SHIPPED_MEMO_KINDS = ("depth", "raygrid")  # the head's arrays whose builds compile kernels


def shipped_memo_entries() -> dict[str, dict[str, np.ndarray]]:
    """The built-in head's depth map and ray grid, built anew, as a style with the default
    settings grows on it (the scalp frame's centroid, `ir.Collision().resolution` and the
    roots' `VISIBILITY_RESOLUTION`), by `memo` entry name: what hairc ships (`memo.SHIPPED`,
    written by tools/ship_head_memo.py), so that a first run compiles none of their kernels."""
    from hairc.runtime import memo
    from hairc.runtime.collision import build_depth_map, build_ray_grid
    from hairc.runtime.scalp import VISIBILITY_RESOLUTION, scalp_frame

    mesh = builtin_head()
    centre = scalp_frame(mesh).centroid
    with memo.recording(SHIPPED_MEMO_KINDS) as made:
        build_depth_map(mesh, centre, ir.Collision().resolution)
        build_ray_grid(mesh, centre, VISIBILITY_RESOLUTION)
    return made


def _head_cache() -> Path:
    """The built model's file in the kernel cache's folder, named by a digest of the model's
    source and numpy's version: a change to either builds it anew."""
    import hashlib

    from hairc.runtime.jit import cache_root

    digest = f"{model_digest()}:{np.__version__}".encode()
    return cache_root() / f"builtin-head-{hashlib.sha256(digest).hexdigest()[:20]}.npz"


def _read_head(path: Path, model: str | None = None) -> TriangleMesh | None:
    """The head stored at `path` (made from the model of digest `model`, when given), or None
    when there is none, it is not whole (a torn or foreign file is ignored, and a cached one
    written again) or it was made from another model."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if model is not None and str(data["model"]) != model:
                return None
            vertices, faces, scalp = data["vertices"], data["faces"], data["scalp"]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    whole = (
        vertices.ndim == 2 and vertices.shape[1] == 3 and vertices.dtype == np.float64
        and faces.ndim == 2 and faces.shape[1] == 3 and faces.dtype == np.int32
        and scalp.shape == (faces.shape[0],) and scalp.dtype == np.bool_
        and faces.size > 0 and int(faces.min()) >= 0 and int(faces.max()) < vertices.shape[0]
        and bool(np.all(np.isfinite(vertices)))
    )  # fmt: skip
    if not whole:
        return None
    for part in (vertices, faces, scalp):
        part.flags.writeable = False
    return TriangleMesh(vertices=vertices, faces=faces, scalp=scalp)


def _write_cached_head(mesh: TriangleMesh) -> None:
    """Store the built head for the next process (atomically; a cache that cannot be written
    is only slower), and remove the heads earlier models stored."""
    import os
    import tempfile

    target = _head_cache()
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".npz.tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, vertices=mesh.vertices, faces=mesh.faces, scalp=mesh.scalp)
        os.replace(tmp, target)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        return
    for stale in target.parent.glob("builtin-head-*.npz"):  # earlier models' heads
        if stale != target:
            with contextlib.suppress(OSError):
                stale.unlink()


# ---------------------------------------------------------------- transforms
def _matrix(transform: ir.Mat4) -> np.ndarray:
    m = np.asarray(transform, dtype=np.float64)
    if m.shape != (16,) or not np.all(np.isfinite(m)):
        raise InputError(
            "a head transform must be 16 finite numbers",
            hint="give a 4x4 row-major local-to-world matrix",
        )
    return m.reshape(4, 4)


def _apply(
    vertices: np.ndarray, faces: np.ndarray, linear: np.ndarray, offset: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """world = linear @ v + offset; a mirroring map keeps the faces outward by swapping winding."""
    out = vertices @ linear.T + offset
    if np.linalg.det(linear) < 0.0:
        faces = faces[:, [0, 2, 1]]
    return out, np.ascontiguousarray(faces, dtype=np.int32)


def _transformed(mesh: TriangleMesh, transform: ir.Mat4, scale: float = 1.0) -> TriangleMesh:
    m = _matrix(transform)
    vertices, faces = _apply(mesh.vertices, mesh.faces, m[:3, :3] * scale, m[:3, 3])
    return TriangleMesh(vertices=vertices, faces=faces, scalp=mesh.scalp)


# ---------------------------------------------------------------- OBJ
def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and fan-triangulated faces of a Wavefront OBJ (positions only)."""
    text = read_bytes(path, "head mesh").decode("utf-8", errors="replace")
    coords = array("d")
    tris = array("q")
    count = 0
    for number, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        tag = tokens[0]
        if tag == "v":
            if len(tokens) < 4:
                raise InputError(
                    f"line {number}: a vertex needs 3 coordinates, found {len(tokens) - 1}",
                    hint="write 'v x y z'",
                    path=str(path),
                )
            try:
                coords.extend((float(tokens[1]), float(tokens[2]), float(tokens[3])))
            except ValueError:
                raise InputError(
                    f"line {number}: a vertex coordinate is not a number",
                    hint="write 'v x y z'",
                    path=str(path),
                ) from None
            count += 1
        elif tag == "f":
            if len(tokens) < 4:
                raise InputError(
                    f"line {number}: a face needs at least 3 vertices, found {len(tokens) - 1}",
                    hint="write 'f i j k ...' with 1-based vertex indices",
                    path=str(path),
                )
            resolved = []
            for token in tokens[1:]:
                try:
                    k = int(token.partition("/")[0])
                except ValueError:
                    raise InputError(
                        f"line {number}: face index {token!r} is not an integer",
                        hint="face tokens are v, v/vt, v//vn or v/vt/vn with integer indices",
                        path=str(path),
                    ) from None
                r = k - 1 if k > 0 else count + k  # negative: relative to the vertices so far
                if k == 0 or r < 0 or r >= count:
                    raise InputError(
                        f"line {number}: face index {k} is out of range "
                        f"({count} vertices defined so far)",
                        hint="OBJ indices start at 1; negative ones count back from the last",
                        path=str(path),
                    )
                resolved.append(r)
            first = resolved[0]
            for j in range(1, len(resolved) - 1):  # fan triangulation
                tris.extend((first, resolved[j], resolved[j + 1]))
            if len(tris) > 3 * MAX_TRIANGLES:
                raise BudgetError(
                    f"the head mesh has more than {MAX_TRIANGLES:,} triangles",
                    hint="decimate the mesh",
                    path=str(path),
                )
        # comments, o, g, s, usemtl, mtllib, vt, vn, l, p: not needed for the head's shape
    vertices = np.frombuffer(coords, dtype=np.float64).reshape(-1, 3).copy()
    faces = np.frombuffer(tris, dtype=np.int64).reshape(-1, 3).copy()
    return vertices, faces


# ---------------------------------------------------------------- glTF / GLB
def _read_gltf(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """All TRIANGLES primitives of the default scene, node transforms applied."""
    try:
        return _read_gltf_unchecked(path)
    except (TypeError, ValueError, AttributeError, IndexError, KeyError) as exc:
        raise InputError(
            f"malformed glTF content: {exc}",
            hint="check that it is valid glTF 2.0 (.gltf JSON or .glb binary)",
            path=str(path),
        ) from None


def _read_gltf_unchecked(path: Path) -> tuple[np.ndarray, np.ndarray]:
    # here: pygltflib costs 40-70 ms of every process's start-up, and only glTF heads need it
    import pygltflib

    from hairc.runtime.formats.gltf_lines import accessor, node_matrix

    try:
        gltf = pygltflib.GLTF2().load(str(path))
    except Exception as exc:  # pygltflib raises many kinds on malformed input
        raise InputError(
            f"cannot read the glTF file: {exc}",
            hint="check that it is valid glTF 2.0 (.gltf JSON or .glb binary)",
            path=str(path),
        ) from None
    if gltf is None:
        raise InputError("cannot read the glTF file", hint=_CORRUPT, path=str(path))
    buffers: dict[int, bytes] = {}
    nodes = gltf.nodes or []
    if gltf.scenes:
        scene = gltf.scenes[gltf.scene or 0] if (gltf.scene or 0) < len(gltf.scenes) else None
        if scene is None:
            raise InputError(
                f"glTF default scene {gltf.scene} does not exist", hint=_CORRUPT, path=str(path)
            )
        roots = list(scene.nodes or [])
    else:
        children = {c for n in nodes for c in (n.children or [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    all_vertices: list[np.ndarray] = []
    all_faces: list[np.ndarray] = []
    total_v = 0
    total_f = 0
    stack = [(i, np.eye(4), 0) for i in reversed(roots)]
    while stack:
        index, parent, depth = stack.pop()
        if depth > 256 or not 0 <= index < len(nodes):
            raise InputError(
                f"glTF node {index} is missing or nested too deep", hint=_CORRUPT, path=str(path)
            )
        node = nodes[index]
        world = parent @ node_matrix(node)
        for child in reversed(node.children or []):
            stack.append((child, world, depth + 1))
        if node.mesh is None:
            continue
        if not 0 <= node.mesh < len(gltf.meshes):
            raise InputError(
                f"glTF node {index} names a missing mesh", hint=_CORRUPT, path=str(path)
            )
        for prim in gltf.meshes[node.mesh].primitives:
            if (prim.mode if prim.mode is not None else 4) != 4:
                continue  # points, lines and strips are not a surface
            if prim.attributes.POSITION is None:
                continue
            pos = accessor(gltf, buffers, prim.attributes.POSITION, path, str(path))
            if pos.shape[1] != 3:
                raise InputError("glTF POSITION must be VEC3", hint=_CORRUPT, path=str(path))
            if prim.indices is not None:
                idx = accessor(gltf, buffers, prim.indices, path, str(path)).reshape(-1)
            else:
                idx = np.arange(pos.shape[0], dtype=np.int64)
            if idx.size % 3:
                raise InputError(
                    "a glTF TRIANGLES primitive has an index count not divisible by 3",
                    hint=_CORRUPT,
                    path=str(path),
                )
            if idx.size and (idx.min() < 0 or idx.max() >= pos.shape[0]):
                raise InputError("a glTF index is out of range", hint=_CORRUPT, path=str(path))
            total_f += idx.size // 3
            if total_f > MAX_TRIANGLES:
                raise BudgetError(
                    f"the head mesh has more than {MAX_TRIANGLES:,} triangles",
                    hint="decimate the mesh",
                    path=str(path),
                )
            v, f = _apply(pos, idx.reshape(-1, 3), world[:3, :3], world[:3, 3])
            all_vertices.append(v)
            all_faces.append(f.astype(np.int64) + total_v)
            total_v += v.shape[0]
    if not all_faces:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(all_vertices), np.concatenate(all_faces)


# ---------------------------------------------------------------- loading
_READERS = {".obj": _read_obj, ".gltf": _read_gltf, ".glb": _read_gltf}


def load_head(head: ir.Head) -> TriangleMesh:
    """The head mesh of a style in world coordinates (metres).

    BuiltinHead: `builtin_head()` under its transform. MeshHead: an OBJ, glTF or GLB file,
    times `scale` (metres per file unit), then `transform` (row-major local -> world, applied
    as world = M[:3, :3] @ p + M[:3, 3]). Raises InputError for a missing, unknown or malformed
    file, BudgetError beyond MAX_TRIANGLES triangles."""
    if isinstance(head, ir.BuiltinHead):
        return _transformed(builtin_head(), head.transform)
    path = Path(head.path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise InputError(
            f"unknown head mesh format {path.suffix or '(no extension)'!r}",
            hint="use a .obj, .gltf or .glb file",
            path=str(path),
        )
    problem = input_problem(path)
    if problem is not None:
        raise InputError(
            f"the head mesh file {problem}",
            hint="paths are relative to the script's folder",
            path=str(path),
        )
    if not (math.isfinite(head.scale) and head.scale > 0.0):
        raise InputError(
            f"the head scale must be a positive number, got {head.scale}",
            hint="scale is metres per file unit (centimetres: 0.01)",
            path=str(path),
        )
    vertices, faces = reader(path)
    if faces.shape[0] == 0:
        raise InputError(
            "the head mesh has no triangles",
            hint="export the head as a triangle or polygon mesh",
            path=str(path),
        )
    if not np.all(np.isfinite(vertices)):
        raise InputError(
            "the head mesh has a non-finite vertex coordinate", hint=_CORRUPT, path=str(path)
        )
    m = _matrix(head.transform)
    vertices, faces = _apply(vertices, faces, m[:3, :3] * head.scale, m[:3, 3])
    return TriangleMesh(vertices=vertices, faces=faces, scalp=None)
