"""A groom's large arrays and the memory pages under them.

numpy asks Linux for transparent huge pages (madvise) on every array of 4 MB and more. On
this project's machines, virtual machines whose memory balloon hands freed pages back to the
host, a huge page the host took back costs 2-3x as much to touch the first time as small
pages (1 GiB written once: 0.67-1.32 s against 0.30-0.77 s, `bench/memory.py`). A groom's
points are written once, in order, by the tracer, and then read and rewritten in place in the
same order (the offsets, the clustering, the push): streaming that huge pages do not speed up.
`fresh_array` gives such an array on small pages; everything else keeps numpy's own arrays (a
renderer's raster, written at random, is 5 % faster on huge pages: fewer TLB misses).

`same_rows` tells a kernel's caller whether the output it was given is its input's memory,
row for row, so the kernel works in place (runtime/pipeline.py).
"""

from __future__ import annotations

import mmap

import numpy as np

SMALL_PAGES_FROM = 4 << 20  # bytes: numpy's own threshold for asking for huge pages


def fresh_array(shape: tuple[int, ...], dtype: np.dtype | type) -> np.ndarray:
    """An uninitialised C-order array, on small pages where it is SMALL_PAGES_FROM bytes or
    more (a private anonymous mapping, freed with the array), else numpy's `np.empty`."""
    dt = np.dtype(dtype)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dt.itemsize
    flags = getattr(mmap, "MAP_PRIVATE", None), getattr(mmap, "MAP_ANONYMOUS", None)
    if nbytes < SMALL_PAGES_FROM or None in flags:
        return np.empty(shape, dtype=dt)
    block = mmap.mmap(-1, nbytes, flags=flags[0] | flags[1])
    return np.frombuffer(block, dtype=dt).reshape(shape)


def same_rows(out: np.ndarray, points: np.ndarray) -> bool:
    """Whether `out` is `points`' own memory, row for row (a kernel given both then works in
    place: `out is points` is not enough, a reshape is another object over the same rows)."""
    return (
        out.shape == points.shape
        and out.strides == points.strides
        and out.__array_interface__["data"][0] == points.__array_interface__["data"][0]
    )
