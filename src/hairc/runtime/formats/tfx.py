"""AMD TressFX `.tfx` guide-strand files, versions 3.0 and 4.0 (layouts in FORMATS.md and
shared/testdata/LICENSES.md). Little-endian, a fixed number of vertices per strand.

- 3.0: 296-byte header (version, strands, vertices per strand, follow hairs, both-ends-immovable,
  31 reserved, six offsets at byte 144, 32 reserved); float32 x, y, z at `verticesOffset`, or
  right after the header when that offset is 0 (as in AMD's samples).
- 4.0: 160-byte header (version, strands, vertices per strand, offsets of vertex positions,
  strand UVs, vertex UVs, strand thickness, vertex colour, 32 reserved); positions are float32
  x, y, z, w with w the inverse mass (0 at roots).

The version float decides the layout; the file size must hold the vertex array it names.
"""

from __future__ import annotations

import os
import struct
from typing import NamedTuple

import numpy as np

from hairc.errors import InputError, OutputError
from hairc.files import read_bytes, write_atomic
from hairc.runtime.formats import check_curves

V3_HEADER_SIZE = 296
V4_HEADER_SIZE = 160
_V3_OFFSETS_AT = 144


class TfxHair(NamedTuple):
    """points float32 (V, 3), offsets int64 (N+1,), the file's version (3.0 or 4.0), and for
    4.0 the per-vertex inverse mass float32 (V,) (None for 3.0)."""

    points: np.ndarray
    offsets: np.ndarray
    version: float
    inverse_mass: np.ndarray | None


def read_tfx(path: str | os.PathLike[str]) -> TfxHair:
    """Read a TressFX 3.0 or 4.0 file; InputError for an unknown version or a size that
    cannot hold the vertices."""
    data = read_bytes(path, "TressFX")
    where = str(path)
    if len(data) < V4_HEADER_SIZE:
        raise InputError(f"not a TressFX file: {len(data)} bytes", path=where)
    version, strands, verts = struct.unpack_from("<fII", data)
    count = strands * verts
    if abs(version - 3.0) < 1e-3:
        if len(data) < V3_HEADER_SIZE:
            raise InputError("TressFX 3.0 file is shorter than its header", path=where)
        offset = struct.unpack_from("<I", data, _V3_OFFSETS_AT)[0] or V3_HEADER_SIZE
        width = 3
    elif abs(version - 4.0) < 1e-3:
        offset = struct.unpack_from("<I", data, 12)[0] or V4_HEADER_SIZE
        width = 4
    else:
        raise InputError(
            f"TressFX version {version!r} is not supported", hint="3.0 or 4.0", path=where
        )
    if verts < 2 and strands > 0:
        raise InputError(f"TressFX strands have {verts} vertices (2 or more needed)", path=where)
    need = offset + count * width * 4
    if offset < (V3_HEADER_SIZE if width == 3 else V4_HEADER_SIZE) or len(data) < need:
        raise InputError(
            f"TressFX {version:.1f} file is truncated: {len(data)} bytes, {strands} strands x "
            f"{verts} vertices at byte {offset} need {need}",
            path=where,
        )
    if width == 3 and len(data) != need:
        raise InputError(
            f"TressFX 3.0 file has {len(data) - need} bytes after its vertices", path=where
        )
    raw = np.frombuffer(data, dtype="<f4", count=count * width, offset=offset).reshape(-1, width)
    points = raw[:, :3].astype(np.float32)
    if not np.all(np.isfinite(points)):
        raise InputError("TressFX positions hold NaN or infinity", path=where)
    offsets = np.arange(strands + 1, dtype=np.int64) * verts
    inverse_mass = raw[:, 3].astype(np.float32) if width == 4 else None
    return TfxHair(points, offsets, float(round(version, 3)), inverse_mass)


def write_tfx(
    path: str | os.PathLike[str], points: np.ndarray, offsets: np.ndarray, version: int = 3
) -> None:
    """Write a TressFX file atomically (3.0: positions after the header; 4.0: float4 positions
    with w = 0 at roots and 1 elsewhere). Every strand must have the same vertex count."""
    pts, offs = check_curves(points, offsets)
    counts = np.diff(offs)
    if len(counts) == 0 or np.any(counts != counts[0]) or counts[0] < 2:
        raise OutputError(
            "a TressFX file needs at least one strand, all of one vertex count (2 or more)",
            path=str(path),
        )
    strands, verts = len(counts), int(counts[0])
    if version == 3:
        header = bytearray(V3_HEADER_SIZE)
        struct.pack_into("<fIIII", header, 0, 3.0, strands, verts, 0, 0)
        body = pts.tobytes()
    elif version == 4:
        header = bytearray(V4_HEADER_SIZE)
        struct.pack_into("<fIII", header, 0, 4.0, strands, verts, V4_HEADER_SIZE)
        xyzw = np.ones((len(pts), 4), dtype="<f4")
        xyzw[:, :3] = pts
        xyzw[offs[:-1], 3] = 0.0
        body = xyzw.tobytes()
    else:
        raise ValueError("TressFX version must be 3 or 4")
    write_atomic(path, [bytes(header), body])
