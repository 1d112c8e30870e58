"""Wavefront OBJ polylines (`l` records) read back as strands, for imported sweeps (§3.4).

`v x y z [w | r g b]` records define the vertices (only x y z are kept) and every `l a b c ...`
record is one strand, in file order. Indices are 1-based, or negative to count back from the
vertices defined so far; `v/vt` tokens keep their vertex index. Faces, normals, texture
coordinates, groups and materials are ignored, so hairc's own `export.obj` (head faces, then
the hair's `l` records over global indices) reads back as its strands. Comments (`#` to the
end of a line), CRLF line ends and tabs are accepted.

The parse works on whole byte arrays in chunks of lines: numpy finds the tokens and their
records, and `np.fromstring` converts every chunk's coordinates (or indices) in one call.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from hairc.errors import InputError
from hairc.files import read_bytes

CHUNK_BYTES = 1 << 23  # parse 8 MiB of lines at a time (a few bytes of index per byte)

_NL, _SPACE, _HASH, _SLASH = (ord(c) for c in "\n #/")
_BLANKS = np.array([ord(c) for c in "\r\t\v\f"], dtype=np.uint8)
_V, _L = ord("v"), ord("l")


def read_obj_lines(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 (V, 3), offsets int64 (N+1,)) of the `l` polylines of an OBJ file, in
    file units. InputError when the file is missing, malformed (a short or non-numeric vertex,
    an index that is 0, not an integer or out of range), or holds no `l` record."""
    where = str(path)
    data = read_bytes(path, "OBJ")
    coords: list[np.ndarray] = []
    counts: list[np.ndarray] = []
    indices: list[np.ndarray] = []
    index_lines: list[np.ndarray] = []
    vertices = 0
    lines = 0
    start = 0
    while start < len(data):
        end = min(start + CHUNK_BYTES, len(data))
        if end < len(data):  # end the chunk after its last whole line
            cut = data.rfind(b"\n", start, end)
            end = cut + 1 if cut >= 0 else (data.find(b"\n", end) + 1 or len(data))
        chunk = _parse_chunk(data, start, end, vertices, lines, where)
        coords.append(chunk[0])
        counts.append(chunk[1])
        indices.append(chunk[2])
        index_lines.append(chunk[3])
        vertices += len(chunk[0])
        lines += chunk[4]
        start = end
    strand_counts = np.concatenate(counts) if counts else np.zeros(0, dtype=np.int64)
    if not len(strand_counts):
        raise InputError(
            "no 'l' polyline records in the OBJ file",
            hint="a sweep file needs hair as 'l' records (hairc export)",
            path=where,
        )
    points = np.concatenate(coords)
    idx = np.concatenate(indices)
    bad = np.flatnonzero(idx >= vertices)
    if len(bad):
        k = bad[0]
        raise InputError(
            f"line {int(np.concatenate(index_lines)[k])}: vertex index {int(idx[k]) + 1} is out "
            f"of range ({vertices} vertices)",
            hint="OBJ indices start at 1; negative ones count back from the last",
            path=where,
        )
    strand_points = points[idx]
    if not np.all(np.isfinite(strand_points)):
        raise InputError("OBJ polyline vertices hold NaN or infinity", path=where)
    offsets = np.zeros(len(strand_counts) + 1, dtype=np.int64)
    np.cumsum(strand_counts, out=offsets[1:])
    return np.ascontiguousarray(strand_points, dtype=np.float32), offsets


def _parse_chunk(
    data: bytes, start: int, end: int, v_before: int, line_before: int, where: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """One chunk of whole lines: (vertex coordinates float64 (k, 3), point count of each `l`
    record, their 0-based vertex indices (negative ones resolved; the upper bound is checked
    by the caller), the 1-based line number of each index, the number of lines)."""
    buf = np.frombuffer(data, dtype=np.uint8, count=end - start, offset=start).copy()
    if buf[-1] != _NL:
        buf = np.append(buf, np.uint8(_NL))
    buf[np.isin(buf, _BLANKS)] = _SPACE
    newline = buf == _NL
    line_end = np.flatnonzero(newline)  # the newline closing each line of the chunk
    n_lines = len(line_end)
    hashes = np.flatnonzero(buf == _HASH)
    if len(hashes):  # blank out comments: from a line's first '#' to its newline
        closing = line_end[np.searchsorted(line_end, hashes)]
        first_hash = np.concatenate([[True], closing[1:] != closing[:-1]])
        buf[_ranges(hashes[first_hash], closing[first_hash])] = _SPACE
    word = (buf != _SPACE) & ~newline
    tok_start = np.flatnonzero(word & np.concatenate([[True], ~word[:-1]]))
    tok_end = np.flatnonzero(word & np.concatenate([~word[1:], [True]])) + 1
    empty = np.zeros(0, dtype=np.int64)
    if not len(tok_start):
        return np.zeros((0, 3)), empty, empty, empty, n_lines
    tok_line = np.searchsorted(line_end, tok_start)  # the line (in the chunk) of each
    first = np.concatenate([[True], tok_line[1:] != tok_line[:-1]])
    record_first = np.flatnonzero(first)  # each record's keyword token
    record_of = np.cumsum(first) - 1
    rank = np.arange(len(tok_start)) - record_first[record_of]  # 0: the keyword
    n_tokens = np.diff(np.concatenate([record_first, [len(tok_start)]]))
    key_at = tok_start[record_first]
    single = tok_end[record_first] - key_at == 1
    is_v = single & (buf[key_at] == _V)
    is_l = single & (buf[key_at] == _L)

    # ---- vertices: the first three numbers of every `v` record
    short = np.flatnonzero(is_v & (n_tokens < 4))
    if len(short):
        line = line_before + int(tok_line[record_first[short[0]]]) + 1
        raise InputError(
            f"line {line}: a vertex needs 3 coordinates, found {int(n_tokens[short[0]]) - 1}",
            hint="write 'v x y z'",
            path=where,
        )
    v_tokens = np.flatnonzero(is_v[record_of] & (rank >= 1) & (rank <= 3))
    values = _numbers(buf, tok_start[v_tokens], tok_end[v_tokens], np.float64)
    if values is None:
        k = _first_unparsable(buf, tok_start[v_tokens], tok_end[v_tokens], float)
        raise InputError(
            f"line {line_before + int(tok_line[v_tokens[k]]) + 1}: a vertex coordinate is "
            "not a number",
            hint="write 'v x y z'",
            path=where,
        )
    coords = values.reshape(-1, 3)

    # ---- polylines: the vertex index of every token after `l`
    l_tokens = np.flatnonzero(is_l[record_of] & (rank >= 1))
    counts = (n_tokens[is_l] - 1).astype(np.int64)
    if not len(l_tokens):
        return coords, counts, empty, empty, n_lines
    slash = np.flatnonzero(buf == _SLASH)
    if len(slash):  # `v/vt`: the index is the part before the token's first '/'
        k = np.searchsorted(slash, tok_start)
        nxt = slash[np.minimum(k, len(slash) - 1)]
        tok_end = np.where((k < len(slash)) & (nxt < tok_end), nxt, tok_end)
    raw = _numbers(buf, tok_start[l_tokens], tok_end[l_tokens], np.int64)
    if raw is None or np.any(tok_end[l_tokens] == tok_start[l_tokens]):
        bad = _first_unparsable(buf, tok_start[l_tokens], tok_end[l_tokens], int)
        raise InputError(
            f"line {line_before + int(tok_line[l_tokens[bad]]) + 1}: polyline index is not an "
            "integer",
            hint="'l' tokens are v or v/vt with integer vertex indices",
            path=where,
        )
    # vertices defined before each `l` record (OBJ's negative indices count back from them)
    defined = v_before + np.cumsum(is_v)[record_of[l_tokens]]
    resolved = np.where(raw > 0, raw - 1, defined + raw)
    lines = line_before + tok_line[l_tokens].astype(np.int64) + 1
    bad = np.flatnonzero((raw == 0) | (resolved < 0))
    if len(bad):
        k = bad[0]
        raise InputError(
            f"line {int(lines[k])}: vertex index {int(raw[k])} is out of range "
            f"({int(defined[k])} vertices defined so far)",
            hint="OBJ indices start at 1; negative ones count back from the last",
            path=where,
        )
    return coords, counts, resolved.astype(np.int64), lines, n_lines


def _ranges(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The positions of the disjoint ranges [starts, ends), in order."""
    lengths = ends - starts
    shift = starts - np.concatenate([[0], np.cumsum(lengths)[:-1]])
    return np.arange(int(lengths.sum())) + np.repeat(shift, lengths)


def _numbers(
    buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, dtype: type
) -> np.ndarray | None:
    """The tokens [starts, ends) of buf as numbers, or None when one does not parse."""
    if not len(starts):
        return np.zeros(0, dtype=dtype)
    mark = np.zeros(len(buf) + 1, dtype=np.int8)
    mark[starts] = 1  # tokens are disjoint: no start is another token's end
    mark[ends] -= 1
    keep = np.cumsum(mark[:-1], dtype=np.int8) > 0
    text = np.where(keep, buf, np.uint8(_SPACE)).tobytes()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # numpy warns, then stops, at an unparsable token
            values = np.fromstring(text, dtype=dtype, sep=" ")
    except (ValueError, DeprecationWarning):
        return None
    return values if len(values) == len(starts) else None


def _first_unparsable(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, kind: type) -> int:
    """The position (in starts) of the first token `kind` cannot parse (the error path)."""
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
        try:
            kind(buf[a:b].tobytes())
        except ValueError:
            return k
    return 0
