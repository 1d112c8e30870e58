"""runtime/pages.py: a groom's arrays on small pages, and whether an output is its input."""

from __future__ import annotations

import gc
import sys
from pathlib import Path

import numpy as np
import pytest

from hairc.runtime.pages import SMALL_PAGES_FROM, fresh_array, same_rows

THP = Path("/sys/kernel/mm/transparent_hugepage/enabled")


def _mapping(array: np.ndarray) -> dict[str, int] | None:
    """The kB fields of the /proc/self/smaps mapping that holds `array`'s first byte."""
    address = array.__array_interface__["data"][0]
    fields: dict[str, int] | None = None
    for line in Path("/proc/self/smaps").read_text().splitlines():
        head = line.split()[0]
        if "-" in head and ":" not in head:
            lo, hi = (int(x, 16) for x in head.split("-"))
            if fields is not None:
                return fields
            fields = {} if lo <= address < hi else None
        elif fields is not None and line.endswith(" kB"):
            fields[head.rstrip(":")] = int(line.split()[1])
    return fields


def test_a_fresh_array_is_an_ordinary_writeable_array_of_its_shape() -> None:
    """GIVEN the shapes of a groom's points, large and small WHEN made by fresh_array THEN each
    is a writeable C-order array of that shape and dtype that keeps what is written to it
    (a small one is numpy's own)."""
    for shape in [(SMALL_PAGES_FROM // 12 + 5, 3), (10, 3), (0, 3)]:
        a = fresh_array(shape, np.float32)
        assert a.shape == shape and a.dtype == np.float32 and a.flags.c_contiguous
        assert a.flags.writeable
        a[...] = np.arange(a.size, dtype=np.float32).reshape(shape)
        assert np.array_equal(a.reshape(-1), np.arange(a.size, dtype=np.float32))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs Linux's /proc")
def test_a_large_fresh_array_lies_on_small_pages_and_is_freed_with_it() -> None:
    """GIVEN Linux with transparent huge pages on request (madvise, as numpy asks for them)
    WHEN a 64 MiB array is made by fresh_array and written THEN its mapping holds no huge page
    (numpy's own np.empty of the size would ask for them), and once the array is let go its
    mapping is gone."""
    if not THP.exists() or "[madvise]" not in THP.read_text():
        pytest.skip("needs transparent huge pages in madvise mode")
    a = fresh_array(((64 << 20) // 12, 3), np.float32)
    a.fill(1.0)
    fields = _mapping(a)
    assert fields is not None and fields["Rss"] >= 60 << 10
    assert fields.get("AnonHugePages", 0) == 0
    address = a.__array_interface__["data"][0]
    del a
    gc.collect()
    still = any(
        int(lo, 16) <= address < int(hi, 16)
        for lo, hi in (
            line.split()[0].split("-") for line in Path("/proc/self/maps").read_text().splitlines()
        )
    )
    assert not still


def test_same_rows_tells_an_array_from_a_copy_and_a_view_of_other_rows() -> None:
    """GIVEN points, a reshape of them, a copy, and a view of their other rows WHEN asked
    whether each is the points' own memory row for row THEN only the points and their
    reshape are."""
    p = np.zeros((100, 3), np.float32)
    assert same_rows(p, p) and same_rows(p.reshape(-1, 3), p)
    assert not same_rows(p.copy(), p)
    assert not same_rows(p[1:], p[:-1])
    assert not same_rows(p[::2], p[:50])
