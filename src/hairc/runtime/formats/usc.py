"""USC-HairSalon `.data` files (layout in shared/docs/FORMATS.md).

Little-endian, no magic number: int32 strand count, then per strand an int32 point count and
that many float32 (x, y, z). File size = 4 + sum(4 + 12 * count). 1-point placeholder strands
occur and are kept (consumers drop what they cannot use).
"""

from __future__ import annotations

import os

import numpy as np

from hairc.errors import InputError, OutputError
from hairc.files import read_bytes, write_atomic
from hairc.runtime.formats import check_curves

MAX_POINTS_PER_STRAND = 65535  # the reference reader asserts < 65,536


def read_usc(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 (V, 3), offsets int64 (N+1,)); InputError on truncation, negative or
    oversized counts, or trailing bytes."""
    data = read_bytes(path, "USC-HairSalon")
    where = str(path)
    if len(data) < 4 or len(data) % 4:
        raise InputError(
            f"not a USC-HairSalon .data file: {len(data)} bytes is not a whole number of "
            "32-bit words",
            path=where,
        )
    words = np.frombuffer(data, dtype="<i4")
    strands = int(words[0])
    if strands < 0 or 4 + 4 * strands > len(data):
        raise InputError(f"USC strand count {strands} does not fit the file", path=where)
    counts = np.empty(strands, dtype=np.int64)
    starts = np.empty(strands, dtype=np.int64)
    pos = 1
    end = len(words)
    for i in range(strands):  # header walk only: point data is gathered in one step below
        if pos >= end:
            raise InputError(f"USC file is truncated in strand {i} of {strands}", path=where)
        n = int(words[pos])
        if n < 0 or n > MAX_POINTS_PER_STRAND:
            raise InputError(f"USC strand {i} has {n} points (0..65535 allowed)", path=where)
        counts[i] = n
        starts[i] = pos + 1
        pos += 1 + 3 * n
    if pos != end:
        state = "truncated" if pos > end else "followed by extra bytes"
        raise InputError(f"USC file is {state} ({len(data)} bytes)", path=where)
    offsets = np.zeros(strands + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    first_word = np.repeat(starts, counts) + 3 * (
        np.arange(offsets[-1]) - np.repeat(offsets[:-1], counts)
    )
    floats = words.view("<f4")
    idx = first_word[:, None] + np.arange(3)[None, :]
    points = floats[idx].astype(np.float32)
    if not np.all(np.isfinite(points)):
        raise InputError("USC points hold NaN or infinity", path=where)
    return points, offsets


def write_usc(path: str | os.PathLike[str], points: np.ndarray, offsets: np.ndarray) -> None:
    """Write a USC-HairSalon .data file atomically."""
    pts, offs = check_curves(points, offsets)
    counts = np.diff(offs)
    if np.any(counts > MAX_POINTS_PER_STRAND):
        raise OutputError("a USC strand holds at most 65,535 points", path=str(path))
    n = len(counts)
    total = 1 + n + 3 * len(pts)
    out = np.empty(total, dtype="<i4")
    out[0] = n
    head = np.arange(n) + 3 * offs[:-1] + 1  # word index of each strand's count
    out[head] = counts
    is_float = np.ones(total, dtype=bool)
    is_float[0] = False
    is_float[head] = False
    out.view("<f4")[is_float] = pts.reshape(-1)
    write_atomic(path, [out.view(np.uint8)])
