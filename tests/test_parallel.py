"""runtime/parallel.py: serial nogil kernels over chunks of a range, on a few threads."""

from __future__ import annotations

import ast
import math
import threading
import time
from pathlib import Path

import numba
import numpy as np
import pytest
from numba import njit

from hairc.runtime import parallel

RUNTIME = Path(parallel.__file__).resolve().parent


@njit(nogil=True)
def _square_rows(lo, hi, x, out):
    """out[i] = x[i]^2 + i; returns the chunk's largest out and its bounds."""
    best = -np.inf
    for i in range(lo, hi):
        out[i] = x[i] * x[i] + i
        best = max(best, out[i])
    return best, lo, hi


@njit(nogil=True)
def _fail_at(lo, hi, bad, out):
    """out[i] = a slow sum (about 25 us a row), raising at row `bad`."""
    for i in range(lo, hi):
        if i == bad:
            raise ValueError("bad row")
        s = 0.0
        for j in range(20_000):
            s += math.sqrt(j + i)
        out[i] = s


def test_chunks_cover_the_range_once_in_order_whatever_the_threads() -> None:
    """GIVEN a kernel that writes each row of [0, n) and returns its chunk's bounds
    WHEN it runs through `over` on 1 and 2 threads, with small and large grains
    THEN the chunks' returns come in order and tile [0, n) exactly (each row once), every row
    holds the serial loop's value, and the combined maximum is the serial one."""
    x = np.random.default_rng(0).normal(size=10_007)
    serial = np.empty_like(x)
    best, _, _ = _square_rows(0, len(x), x, serial)
    old = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            for grain in (1, 64, 5_000, 20_000):
                out = np.full_like(x, np.nan)
                found = parallel.over(len(x), _square_rows, x, out, grain=grain)
                edges = [(lo, hi) for _, lo, hi in found]
                assert edges[0][0] == 0 and edges[-1][1] == len(x)
                assert all(a[1] == b[0] for a, b in zip(edges, edges[1:], strict=False))
                assert len(found) <= max(len(x) // grain, 1)
                if threads == 1:
                    assert len(found) == 1
                assert out.tobytes() == serial.tobytes()
                assert max(b for b, _, _ in found) == best
    finally:
        numba.set_num_threads(old)
    assert parallel.over(0, _square_rows, x, serial) == []


def test_a_failing_chunk_raises_after_every_chunk_has_ended() -> None:
    """GIVEN a slow kernel that raises on one row WHEN it runs over 2 threads, the row in the
    first chunk or the second (one the calling thread's, one the helper's) THEN `over` raises
    that error, and only once the other thread's chunks have ended: nothing writes into the
    output after the call returns."""
    if parallel.threads() < 2:
        pytest.skip("needs numba's 2 threads (NUMBA_NUM_THREADS=1 here)")
    n = 16_000  # 16 chunks of 1,000 rows
    for bad in (0, 1_000):
        out = np.zeros(n)
        with pytest.raises(ValueError, match="bad row"):
            parallel.over(n, _fail_at, bad, out)
        after = out.copy()
        time.sleep(0.3)
        assert out.tobytes() == after.tobytes()
        assert (out != 0.0).any()  # the other thread did run


def test_a_call_from_a_helper_thread_runs_inline() -> None:
    """GIVEN a kernel run through `over` from inside a chunk on a helper thread (a nested
    loop) WHEN it runs THEN it runs on that thread, whole, instead of waiting for the helpers
    it occupies (no deadlock), with the same values."""
    if parallel.threads() < 2:
        pytest.skip("needs numba's 2 threads (NUMBA_NUM_THREADS=1 here)")
    x = np.arange(100.0)
    names: list[tuple[str, int]] = []

    def outer(lo, hi):
        out = np.zeros_like(x)
        found = parallel.over(len(x), _square_rows, x, out)
        names.append((threading.current_thread().name, len(found)))
        return out

    results = parallel.over(2, outer)
    assert all(np.array_equal(r, x * x + np.arange(100)) for r in results)
    helper = [count for name, count in names if name.startswith("hairc-kernel")]
    assert helper == [1]  # inline on the helper: one chunk


def test_the_helpers_hold_nothing_of_a_call_once_it_returns() -> None:
    """GIVEN arrays handed to a kernel that runs on the helper threads too WHEN the call has
    returned and the caller lets them go THEN they are freed (no helper keeps the last call's
    arguments while it waits for the next: a groom's 270 MB of points would stay in memory,
    and the next stage's arrays would take fresh pages instead of reusing them)."""
    import gc
    import weakref

    if parallel.threads() < 2:
        pytest.skip("needs numba's 2 threads (NUMBA_NUM_THREADS=1 here)")
    x = np.arange(16_000.0)
    out = np.zeros_like(x)
    seen: list[str] = []

    def rows(lo, hi, x, out):
        seen.append(threading.current_thread().name)
        time.sleep(0.005)  # the GIL let go: the helper claims chunks too
        return _square_rows(lo, hi, x, out)

    parallel.over(len(x), rows, x, out, grain=100)
    assert any(name.startswith("hairc-kernel") for name in seen)  # a helper ran chunks
    gone = [weakref.ref(x), weakref.ref(out)]
    del x, out
    gc.collect()
    assert [ref() is None for ref in gone] == [True, True]


def test_no_runtime_kernel_uses_numba_parfors() -> None:
    """GIVEN the runtime's sources WHEN their kernels' decorators are read THEN none asks for
    numba's parfors (`parallel=True`) and none loops with prange, but the built-in head's model
    (head_model.py, whose kernels run only where its mesh is rebuilt): a parfor kernel types its
    loop twice and lowers it through the parfor passes, about a third of a first run's
    compiling; `parallel.over` runs a serial kernel over chunks instead (without reference
    counting, kernel_ops.NO_NRT, as fast as a prange body: the shading was the last)."""
    offenders = []
    for path in sorted(RUNTIME.rglob("*.py")):
        if path.name == "head_model.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            is_true = isinstance(getattr(node, "value", None), ast.Constant) and node.value.value
            if isinstance(node, ast.keyword) and node.arg == "parallel" and is_true is True:
                offenders.append(f"{path.name}:{node.value.lineno} parallel=True")
            if isinstance(node, ast.Name) and node.id == "prange":
                offenders.append(f"{path.name}:{node.lineno} prange")
    assert offenders == []
