"""Wavefront OBJ export, the fallback format: `v` lines for the head's and the hair's
vertices (metres, 6 decimals), `f` triangles for the head (object "head") and one `l`
polyline per strand (object "hair"); indices are 1-based and global.

The text is formatted by parallel numba kernels (two passes: line lengths, then the bytes
at their prefix-summed offsets), since Python string formatting of 15 million vertices
would take minutes.
"""

from __future__ import annotations

import os

import numpy as np
from numba import njit

from hairc import __version__
from hairc.errors import OutputError
from hairc.files import atomic_path, write_pieces
from hairc.runtime import parallel
from hairc.runtime.kernel_ops import HELPER, as_int
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.strands import Strands

DECIMALS = 6
_SCALE = 10**DECIMALS


@njit(**HELPER)
def _int_len(n):
    length = 1
    while n >= 10:
        n //= 10
        length += 1
    return length


@njit(**HELPER)
def _put_int(buf, pos, n):
    """Write the decimal digits of n >= 0 at pos; return the position after them."""
    end = pos + _int_len(n)
    k = end - 1
    while True:
        buf[k] = 48 + n % 10
        n //= 10
        k -= 1
        if n == 0:
            break
    return end


@njit(**HELPER)
def _fixed(v):
    """(negative, units) of v rounded to DECIMALS places; -0 prints as 0."""
    units = as_int(round(abs(v) * _SCALE))
    return v < 0.0 and units > 0, units


@njit(**HELPER)
def _fixed_len(v):
    negative, units = _fixed(v)
    return as_int(negative) + _int_len(units // _SCALE) + 1 + DECIMALS


@njit(**HELPER)
def _put_fixed(buf, pos, v):
    negative, units = _fixed(v)
    if negative:
        buf[pos] = 45  # '-'
        pos += 1
    pos = _put_int(buf, pos, units // _SCALE)
    buf[pos] = 46  # '.'
    frac = units % _SCALE
    for k in range(DECIMALS - 1, -1, -1):
        buf[pos + 1 + k] = 48 + frac % 10
        frac //= 10
    return pos + 1 + DECIMALS


@njit(**parallel.KERNEL)
def _vertex_lengths(lo, hi, points, out):
    for i in range(lo, hi):
        n = 5  # "v", three spaces, the newline
        for k in range(3):
            n += _fixed_len(points[i, k])
        out[i] = n


@njit(**parallel.KERNEL)
def _vertex_text(lo, hi, points, starts, buf):
    for i in range(lo, hi):
        pos = starts[i]
        buf[pos] = 118  # 'v'
        pos += 1
        for k in range(3):
            buf[pos] = 32
            pos = _put_fixed(buf, pos + 1, points[i, k])
        buf[pos] = 10


@njit(**parallel.KERNEL)
def _index_text(lo, hi, offsets, indices, base, letter, starts, buf):
    for g in range(lo, hi):
        pos = starts[g]
        buf[pos] = letter
        pos += 1
        for i in range(offsets[g], offsets[g + 1]):
            buf[pos] = 32
            pos = _put_int(buf, pos + 1, indices[i] + base)
        buf[pos] = 10


def _vertex_block(points: np.ndarray) -> np.ndarray:
    pts = np.ascontiguousarray(points, dtype=np.float64)
    lengths = np.empty(pts.shape[0], dtype=np.int64)
    parallel.over(len(pts), _vertex_lengths, pts, lengths, grain=1024)
    starts = np.zeros(pts.shape[0] + 1, dtype=np.int64)
    np.cumsum(lengths, out=starts[1:])
    buf = np.empty(int(starts[-1]), dtype=np.uint8)
    parallel.over(len(pts), _vertex_text, pts, starts, buf, grain=1024)
    return buf


def _index_block(offsets: np.ndarray, indices: np.ndarray, base: int, letter: str) -> np.ndarray:
    """Lines "<letter> i ..." of `indices` (0-based, + base) grouped by `offsets`."""
    offs = np.ascontiguousarray(offsets, dtype=np.int64)
    idx = np.ascontiguousarray(indices, dtype=np.int64)
    lengths = np.empty(offs.shape[0] - 1, dtype=np.int64)
    parallel.over(len(lengths), _index_lengths, offs, idx, base, lengths, grain=256)
    starts = np.zeros(offs.shape[0], dtype=np.int64)
    np.cumsum(lengths, out=starts[1:])
    buf = np.empty(int(starts[-1]), dtype=np.uint8)
    parallel.over(len(lengths), _index_text, offs, idx, base, ord(letter), starts, buf, grain=256)
    return buf


@njit(**parallel.KERNEL)
def _index_lengths(lo, hi, offsets, indices, base, out):
    """Per group g (a face or a strand): the length of its line over indices[offsets[g]:
    offsets[g + 1]] (the letter, a space and the digits per index, the newline)."""
    for g in range(lo, hi):
        n = 2
        for i in range(offsets[g], offsets[g + 1]):
            n += 1 + _int_len(indices[i] + base)
        out[g] = n


def obj_text(strands: Strands | None, head: TriangleMesh | None) -> list[bytes | np.ndarray]:
    """The OBJ file as a list of byte blocks."""
    blocks: list[bytes | np.ndarray] = [f"# hairc {__version__}: metres, Y up\n".encode()]
    base = 1
    if head is not None and head.faces.shape[0]:
        faces = np.ascontiguousarray(head.faces, dtype=np.int64)
        blocks += [b"o head\n", _vertex_block(head.vertices)]
        face_offsets = np.arange(0, 3 * faces.shape[0] + 1, 3, dtype=np.int64)
        blocks.append(_index_block(face_offsets, faces.reshape(-1), base, "f"))
        base += head.vertices.shape[0]
    if strands is not None and strands.count:
        blocks += [b"o hair\n", _vertex_block(strands.points)]
        vertex_ids = np.arange(strands.points.shape[0], dtype=np.int64)
        blocks.append(_index_block(strands.offsets, vertex_ids, base, "l"))
    return blocks


def write_obj(
    path: str | os.PathLike[str], strands: Strands | None, head: TriangleMesh | None
) -> int:
    """Write the groom as OBJ atomically; returns the file size in bytes."""
    target = str(path)
    blocks = obj_text(strands, head)
    try:
        with atomic_path(target) as tmp, open(tmp, "wb") as f:
            for block in blocks:
                write_pieces(f, block)
            size = f.tell()
    except OSError as err:
        raise OutputError(f"cannot write the file: {err.strerror or err}", path=target) from err
    return size
