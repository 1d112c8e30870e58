"""Parallel loops without numba's parfors: a serial `nogil` kernel over a range of indices, run
over chunks of the range on a few threads.

numba's `parallel=True` infers a prange loop's types twice (for the kernel, and again for the
function it lowers the loop's body to) and runs its parfor passes over it: on an empty kernel
cache that was about a quarter of the first run's compiling (bench/kernels.py). A kernel here is
written `kernel(lo, hi, *args)` over `range(lo, hi)` with `@njit(**parallel.KERNEL)` (the
options numba compiled a prange body with, `KERNEL`), and compiles once, as any serial
kernel; `over(n, kernel, *args)` runs it over [0, n) in chunks on
numba's thread count of threads (`numba.get_num_threads()`: NUMBA_NUM_THREADS and
`numba.set_num_threads` govern these loops as they did the pranges), the GIL released. The
calling thread takes a share itself and waits for the others.

Each thread takes the next chunk not yet taken, in order, until none is left (the calling
thread one of them), so a groom whose strands cost unevenly (hair lying on the head next to
hair in the air) keeps both cores busy to the end. The helper threads are started once and
kept, waiting on a queue: a call costs 60-120 us more than numba's parfors did (3-6 us; a
pool of futures, 100-600 us).

A kernel's iterations must be independent (each writes its own rows; a per-chunk result, such
as a maximum, is returned and combined by the caller in chunk order): the result is then the
serial loop's, byte for byte, whatever the thread count or the chunking.
"""

from __future__ import annotations

import itertools
import os
import queue
import threading
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numba.np.ufunc import parallel as _numba_parallel

from hairc.runtime.kernel_ops import ENTRY, NO_NRT, WITH_NRT

# How every kernel that `over` runs is compiled: with numpy's error model, as numba compiled
# a prange body (a division by zero gives inf or NaN, with no check to branch on in the
# loop), cached (`kernel_ops.ENTRY`), releasing the GIL, and without reference counting
# (`kernel_ops.NO_NRT`: as a prange body's arrays have none).
KERNEL: dict[str, Any] = {**ENTRY, "nogil": True, "error_model": "numpy", **NO_NRT}
# A kernel that allocates scratch arrays (its loop a helper without reference counting)
KERNEL_NRT: dict[str, Any] = {**KERNEL, **WITH_NRT}

# Chunks per thread: enough that the last chunk's thread does not leave the other idle for long,
# few enough that dispatching a kernel (about 20-50 us for the tracer's 46 arguments) stays noise.
_CHUNKS_PER_THREAD = 8

_lock = threading.Lock()
_workers: list[_Worker] = []
_in_worker = threading.local()


class _Worker(threading.Thread):
    """One helper thread: runs the chunks of each call it claims (`_Claims`) and posts (results,
    error) to the call's own queue (a caller interrupted while waiting leaves nothing behind
    for the next call)."""

    def __init__(self, index: int) -> None:
        super().__init__(name=f"hairc-kernel-{index}", daemon=True)
        self.jobs: queue.SimpleQueue = queue.SimpleQueue()

    def run(self) -> None:
        _in_worker.flag = True
        while True:
            job = self.jobs.get()
            done = job[-1]
            outcome = _chunks(*job[:-1])
            # hold nothing of the call while waiting for the next, and let go of it before
            # the caller hears back: its arrays (a groom's 270 MB of points) are freed as soon
            # as the caller lets them go, and the next stage's arrays reuse their pages
            del job
            done.put(outcome)
            del outcome, done


def _chunks(kernel: Callable[..., Any], cut: np.ndarray, claim: _Claims, args: tuple) -> tuple:
    """A helper's part of a call: ([(chunk, value)], None), or (None, the error) after which
    the other threads start no chunk."""
    mine = []
    try:
        for k in claim:
            mine.append((k, kernel(int(cut[k]), int(cut[k + 1]), *args)))
    except BaseException as error:  # handed to the caller, raised there
        claim.stop = True
        return None, error
    return mine, None


class _Claims:
    """The chunk numbers 0..pieces-1, each handed to one thread, in order, as the threads ask
    (next() on an itertools.count is atomic under the GIL); after a failure (`stop`) no thread
    starts another chunk."""

    def __init__(self, pieces: int) -> None:
        self.pieces = pieces
        self.counter = itertools.count()
        self.stop = False

    def __iter__(self):
        while not self.stop:
            k = next(self.counter)
            if k >= self.pieces:
                return
            yield k


def _forget_workers() -> None:
    """In a forked child: the parent's threads do not exist there."""
    global _lock
    _workers.clear()
    _lock = threading.Lock()


os.register_at_fork(after_in_child=_forget_workers)


def _helpers(count: int) -> list[_Worker]:
    with _lock:
        while len(_workers) < count:
            worker = _Worker(len(_workers) + 1)
            worker.start()
            _workers.append(worker)
        return _workers[:count]


def threads() -> int:
    """numba's thread count for this thread (`numba.get_num_threads()`), without loading its
    threading layer (6-7 ms) where nothing set it yet: then it is NUMBA_NUM_THREADS."""
    if not getattr(_numba_parallel, "_is_initialized", True):
        return int(numba.config.NUMBA_NUM_THREADS)
    return int(numba.get_num_threads())


def bounds(n: int, pieces: int) -> np.ndarray:
    """int64 (pieces + 1,): [0, n) cut into `pieces` contiguous chunks of near-equal size."""
    return (np.arange(pieces + 1, dtype=np.int64) * n) // pieces


def over(n: int, kernel: Callable[..., Any], *args: Any, grain: int = 1) -> list[Any]:
    """kernel(lo, hi, *args) over chunks [lo, hi) covering range(n), in parallel; the chunks'
    return values in chunk order. A chunk holds at least `grain` indices (a kernel whose
    iteration is cheap asks for more); one thread, or one chunk, runs on the calling thread."""
    n = int(n)
    if n <= 0:
        return []
    count = threads()
    pieces = min(count * _CHUNKS_PER_THREAD, max(n // max(int(grain), 1), 1))
    if count <= 1 or pieces <= 1 or getattr(_in_worker, "flag", False):
        return [kernel(0, n, *args)]
    count = min(count, pieces)
    cut = bounds(n, pieces)
    done: queue.SimpleQueue = queue.SimpleQueue()
    helpers = _helpers(count - 1)
    claim = _Claims(pieces)
    for worker in helpers:
        worker.jobs.put((kernel, cut, claim, args, done))
    results: list[Any] = [None] * pieces
    failure: BaseException | None = None
    try:
        for k in claim:
            results[k] = kernel(int(cut[k]), int(cut[k + 1]), *args)
    except BaseException as error:
        claim.stop = True  # the helpers start no other chunk
        if not isinstance(error, Exception):
            raise  # Ctrl-C: at once (the helpers end after their current chunk)
        failure = error  # still wait for the helpers: none may write on after return
    for _ in helpers:
        theirs, error = done.get()
        if error is not None and failure is None:
            failure = error
        for k, value in theirs or ():
            results[k] = value
    if failure is not None:
        raise failure
    return results
