"""runtime/csr.py: grouping by key and spreading ranges, against the loops they replace."""

from __future__ import annotations

import numpy as np

from hairc.runtime import csr


def test_group_lists_each_keys_items_in_order() -> None:
    """GIVEN random keys in 0..n-1 (some keys empty) WHEN grouped THEN starts[k]..starts[k+1]
    of the order are exactly the items with key k, in ascending order, and the last start is
    the number of items."""
    rng = np.random.default_rng(3)
    keys = rng.integers(0, 40, size=500)
    keys[keys == 7] = 8  # key 7: no item
    start, order = csr.group(keys, 50)
    assert start.shape == (51,) and start[-1] == 500
    for k in range(50):
        assert order[start[k] : start[k + 1]].tolist() == np.flatnonzero(keys == k).tolist()


def test_spread_gives_each_index_its_count_of_entries() -> None:
    """GIVEN counts with zeros WHEN spread THEN the entries are, index by index, (i, 0), (i, 1),
    ..., (i, counts[i] - 1), as a double loop writes them, in the dtype asked for."""
    counts = np.array([2, 0, 3, 1, 0, 4])
    which, k = csr.spread(counts, np.int32)
    loop = [(i, j) for i, c in enumerate(counts) for j in range(c)]
    assert list(zip(which.tolist(), k.tolist(), strict=True)) == loop
    assert which.dtype == np.int32
