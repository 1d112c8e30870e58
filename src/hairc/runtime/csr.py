"""Compressed sparse rows in numpy: items grouped by an integer key, each group's first item
found by its key (the ray grid's cells, the scalp polygon's bands, the sweeps' and the
fields' grids), and ranges spread out item by item."""

from __future__ import annotations

import numpy as np


def starts(keys: np.ndarray, n: int) -> np.ndarray:
    """int64 (n + 1,): where the items of each key 0..n-1 begin among the items sorted by key
    (the last entry is their count)."""
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=start[1:])
    return start


def group(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(`starts(keys, n)`, the items' indices sorted by key): a key's items keep their order."""
    return starts(keys, n), np.argsort(keys, kind="stable")


def spread(counts: np.ndarray, dtype=np.int64) -> tuple[np.ndarray, np.ndarray]:
    """For counts (M,) >= 0, one entry per unit of each: (which int (sum,), the entry's index in
    0..M-1 as `dtype`; k int64 (sum,), its place 0..counts[which]-1 among that index's)."""
    which = np.repeat(np.arange(counts.shape[0], dtype=dtype), counts)
    k = np.arange(which.shape[0]) - np.repeat(np.cumsum(counts) - counts, counts)
    return which, k
