"""Cem Yuksel's cyHair `.hair` files (layout in shared/docs/FORMATS.md).

A 128-byte little-endian header (signature, counts, flags, defaults, 88 bytes of text), then the
arrays named by the flags: uint16 segments, float32 points (x, y, z), thickness, transparency,
colours (r, g, b). Without a segments array every strand has the default segment count.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Callable, Iterator

import numpy as np

from hairc.errors import InputError, OutputError
from hairc.files import read_bytes, write_atomic
from hairc.runtime.formats import check_curves

HEADER = struct.Struct("<4sIIII f f 3f 88s")  # 128 bytes
SIGNATURE = b"HAIR"
HAS_SEGMENTS = 1
HAS_POINTS = 2
HAS_THICKNESS = 4
HAS_TRANSPARENCY = 8
HAS_COLOURS = 16
MAX_POINTS_PER_STRAND = 65536  # uint16 segment counts

CyHair = tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]
# A per-point array, or what makes it a block of whole strands at a time: fill(s0, s1, out)
# writes the values of strands s0..s1-1's points into `out` (float32, (points, width)), so a
# groom's thickness and colours (16 bytes a point) need never be held whole while it is written
PerPoint = np.ndarray | Callable[[int, int, np.ndarray], None]
BLOCK_POINTS = 1 << 18  # points a fill makes at a time, at least (whole strands)


def read_cyhair(path: str | os.PathLike[str]) -> CyHair:
    """(points float32 (V, 3), offsets int64 (N+1,), thickness float32 (V,) | None,
    transparency float32 (V,) | None, colour float32 (V, 3) | None); an absent array is None.
    InputError for a bad signature or flags, counts that disagree, or a wrong file size."""
    data = read_bytes(path, "cyHair")
    where = str(path)
    if len(data) < HEADER.size:
        raise InputError("not a cyHair file: shorter than its 128-byte header", path=where)
    sig, strands, points, flags, default_seg, *_rest = HEADER.unpack_from(data)
    if sig != SIGNATURE:
        raise InputError(f"not a cyHair file: signature {sig!r}, expected b'HAIR'", path=where)
    if flags & ~31:
        raise InputError(f"cyHair flags {flags:#x} set unknown bits (only 1..16)", path=where)
    if not flags & HAS_POINTS:
        raise InputError("cyHair file carries no points array (flag 2)", path=where)
    sizes = [
        (HAS_SEGMENTS, 2 * strands),
        (HAS_POINTS, 12 * points),
        (HAS_THICKNESS, 4 * points),
        (HAS_TRANSPARENCY, 4 * points),
        (HAS_COLOURS, 12 * points),
    ]
    expected = HEADER.size + sum(size for bit, size in sizes if flags & bit)
    if len(data) != expected:
        state = "truncated" if len(data) < expected else "followed by extra bytes"
        raise InputError(
            f"cyHair file is {state}: {len(data)} bytes, the header's {strands} strands and "
            f"{points} points need {expected}",
            path=where,
        )
    pos = HEADER.size
    if flags & HAS_SEGMENTS:
        segments = np.frombuffer(data, dtype="<u2", count=strands, offset=pos).astype(np.int64)
        pos += 2 * strands
    else:
        segments = np.full(strands, default_seg, dtype=np.int64)
    offsets = np.zeros(strands + 1, dtype=np.int64)
    np.cumsum(segments + 1, out=offsets[1:])
    if offsets[-1] != points:
        raise InputError(
            f"cyHair segment counts give {offsets[-1]} points, the header says {points}",
            path=where,
        )
    arrays: dict[int, np.ndarray | None] = {}
    layout = ((HAS_POINTS, 3), (HAS_THICKNESS, 1), (HAS_TRANSPARENCY, 1), (HAS_COLOURS, 3))
    for bit, width in layout:
        if flags & bit:
            a = np.frombuffer(data, dtype="<f4", count=points * width, offset=pos)
            pos += 4 * points * width
            arrays[bit] = a.reshape(points, 3).astype(np.float32) if width == 3 else a.copy()
        else:
            arrays[bit] = None
    pts = arrays[HAS_POINTS]
    assert pts is not None
    if not np.all(np.isfinite(pts)):
        raise InputError("cyHair points hold NaN or infinity", path=where)
    return pts, offsets, arrays[HAS_THICKNESS], arrays[HAS_TRANSPARENCY], arrays[HAS_COLOURS]


def write_cyhair(
    path: str | os.PathLike[str],
    points: np.ndarray,
    offsets: np.ndarray,
    thickness: PerPoint | None = None,
    transparency: PerPoint | None = None,
    colour: PerPoint | None = None,
    info: bytes = b"hairc",
) -> None:
    """Write a cyHair file atomically. When every strand has the same number of points the
    segments array is left out (the header's default count says it). Each per-point array may
    be given as its fill (`PerPoint`), called block by block as the file is written. OutputError
    when a strand has no point or more than 65,536, or `info` exceeds 88 bytes."""
    pts, offs = check_curves(points, offsets)
    counts = np.diff(offs)
    if np.any(counts < 1) or np.any(counts > MAX_POINTS_PER_STRAND):
        raise OutputError(
            f"a cyHair strand needs 1..{MAX_POINTS_PER_STRAND} points "
            f"(found {int(counts.min(initial=1))}..{int(counts.max(initial=1))})",
            path=str(path),
        )
    if len(info) > 88:
        raise OutputError("cyHair info text is longer than 88 bytes", path=str(path))
    v = len(pts)
    uniform = len(counts) > 0 and bool(np.all(counts == counts[0]))
    flags = HAS_POINTS
    # (the array itself as a uint8 view, no copy of the groom; or a fill's blocks, as they
    # are made) and its bytes
    chunks: list[tuple[np.ndarray | Iterator[np.ndarray], int]] = []
    default_seg = int(counts[0] - 1) if uniform else 0
    if not uniform:
        flags |= HAS_SEGMENTS
        chunks.append(((counts - 1).astype("<u2").view(np.uint8), 2 * len(counts)))
    chunks.append((np.ascontiguousarray(pts, dtype="<f4").reshape(-1).view(np.uint8), 12 * v))
    for bit, arr, width in (
        (HAS_THICKNESS, thickness, 1),
        (HAS_TRANSPARENCY, transparency, 1),
        (HAS_COLOURS, colour, 3),
    ):
        if arr is None:
            continue
        flags |= bit
        if callable(arr):
            chunks.append((_filled(arr, offs, width), 4 * v * width))
            continue
        a = np.ascontiguousarray(arr, dtype="<f4")
        if a.size != v * width:
            raise ValueError(f"per-point array of {a.size} values for {v} points x {width}")
        chunks.append((a.reshape(-1).view(np.uint8), 4 * v * width))
    header = HEADER.pack(
        SIGNATURE, len(counts), v, flags, default_seg, 1.0, 0.0, 1.0, 1.0, 1.0, info
    )
    size = HEADER.size + sum(nbytes for _, nbytes in chunks)
    write_atomic(path, _each(header, [chunk for chunk, _ in chunks]), size=size)


def _each(
    header: bytes, chunks: list[np.ndarray | Iterator[np.ndarray]]
) -> Iterator[bytes | np.ndarray]:
    """The file's chunks in order, a fill's blocks as they are made."""
    yield header
    for chunk in chunks:
        if isinstance(chunk, Iterator):
            yield from chunk
        else:
            yield chunk


def _filled(
    fill: Callable[[int, int, np.ndarray], None], offsets: np.ndarray, width: int
) -> Iterator[np.ndarray]:
    """A per-point array's bytes from its fill, whole strands of at least BLOCK_POINTS points
    at a time (the last fewer) in one buffer: each block is written before the next is made."""
    n = offsets.shape[0] - 1
    longest = int(np.max(np.diff(offsets), initial=0))
    buffer = np.empty((BLOCK_POINTS + longest, width), dtype="<f4")
    s0 = 0
    while s0 < n:
        s1 = max(int(np.searchsorted(offsets, offsets[s0] + BLOCK_POINTS, side="left")), s0 + 1)
        s1 = min(s1, n)
        block = buffer[: int(offsets[s1] - offsets[s0])]
        fill(s0, s1, block if width > 1 else block.reshape(-1))
        yield block.reshape(-1).view(np.uint8)
        s0 = s1
