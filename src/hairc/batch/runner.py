"""The batch's client: items to Dask workers, rows to disk.

Without a client or `scheduler`, a LocalCluster of `workers` processes with one thread each
(numba's kernels single-threaded in them: one item a core). The client keeps a window of
items in flight (a few per worker) and submits the next as each ends, so neither it nor the
scheduler holds the whole dataset; each row goes to the journal as it comes. A worker that
dies in the middle of an item (killed, out of memory) loses nothing written: the item's files
are written atomically, its row is not written, and the scheduler gives the item to another
worker; one that kills its workers again and again (Dask's allowed failures) becomes a failed
row, retried by the next run. Each item's key is unique to the run, so every item ends once."""

from __future__ import annotations

import contextlib
import logging
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import codes
from ..errors import OutputError
from .item import INTERNAL, LOST, base_row, failed, run_item
from .manifest import Folder, write_card
from .spec import BatchSpec, Item

ITEMS_PER_WORKER = 3  # in flight per worker: enough to keep one queued while one runs


@dataclass
class Outcome:
    total: int
    kept: int  # from an earlier run
    built: int
    failed: int  # in this run
    seconds: float
    summary: dict[str, Any]
    timings: dict[str, float]  # seconds per stage, summed over this run's items

    @property
    def rate(self) -> float:
        ran = self.built + self.failed
        return ran / self.seconds if self.seconds > 0 else 0.0


def base_inputs(spec: BatchSpec) -> dict[str, str]:
    """The files the base styles read (scripts, imports, meshes, sweeps) and their sha256."""
    from ..compiler.pipeline import compile_target
    from .item import sha256_file

    out: dict[str, str] = {}
    for style in spec.styles:
        for path in compile_target(style).inputs:
            with contextlib.suppress(OSError):
                out[path] = sha256_file(path)
    return dict(sorted(out.items()))


def local_cluster(workers: int):
    """A LocalCluster of `workers` processes, one thread each, quiet, with no dashboard."""
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: another cluster may hold 8787
        silence_logs=logging.ERROR,
        env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
    )


def _todo(spec: BatchSpec, folder: Folder, counts: list[int], stale: bool) -> Iterator[Item]:
    """The items a run must do: every item but those a rerun keeps (`Folder.reusable`; none
    when the rows are `stale`); counts[0] counts the kept ones."""
    refs = {} if stale else folder.rows()
    for index in range(spec.count):
        item = spec.item(index)
        ref = refs.get(index)
        if ref is not None and folder.reusable(folder.read(ref), item):
            counts[0] += 1
            continue
        folder.make_folders(item)
        yield item


def lost_row(item: Item, exc: BaseException) -> dict[str, Any]:
    """The row of an item whose worker died (Dask's KilledWorker) or whose task failed."""
    if type(exc).__name__ != "KilledWorker":  # run_item returns rows: a bug, or a broken worker
        return failed(base_row(item), "", f"internal error: {type(exc).__name__}: {exc}",
                      INTERNAL)  # fmt: skip
    return failed(
        base_row(item),
        codes.RESOURCE_LIMIT,
        f"error: the item's worker died while building it, too often to retry "
        f"({type(exc).__name__}: {exc}); is it out of memory?  [{codes.RESOURCE_LIMIT}]",
        LOST,
    )


def run_batch(
    spec: BatchSpec,
    out: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    client: Any = None,
    force: bool = False,
    show_progress: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> Outcome:
    """Build the dataset of `spec` into `out` (resuming what is there), on `client`, or an
    existing cluster's `scheduler`, or a LocalCluster of `workers` processes."""
    folder = Folder(out)
    stale = folder.prepare(spec, base_inputs(spec), force)  # and holds DIR until the end
    try:
        return _build(spec, folder, stale, workers, scheduler, client, show_progress, on_row)
    finally:
        folder.unlock()


def _build(spec, folder, stale, workers, scheduler, client, show_progress, on_row) -> Outcome:
    from ..progress import Items

    folder.clean_temporaries()
    counts = [0]
    todo = _todo(spec, folder, counts, stale)
    first = next(todo, None)  # the scan of kept items runs up to the first item to do
    start = time.perf_counter()
    timings: dict[str, float] = {}
    progress = Items(spec.count, counts[0], show_progress)
    try:
        if first is not None:
            with contextlib.ExitStack() as stack:
                if client is None:
                    client = stack.enter_context(_client(workers, scheduler))
                with progress:
                    _run(client, folder, first, todo, progress, timings, on_row)
    finally:
        summary = folder.compact(spec.count)
        write_card(folder.root, spec, summary)
        folder.clean_temporaries()
    seconds = time.perf_counter() - start
    return Outcome(spec.count, counts[0], progress.built, progress.failed, seconds, summary,
                   timings)  # fmt: skip


@contextlib.contextmanager
def _client(workers: int, scheduler: str | None):
    from distributed import Client

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise OutputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def _workers(client: Any) -> int:
    try:
        return max(1, len(client.scheduler_info().get("workers", {})))
    except Exception:  # a scheduler that does not answer yet: plan for one
        return 1


def _run(client, folder: Folder, first: Item, todo: Iterator[Item], progress, timings,
         on_row) -> None:  # fmt: skip
    from distributed import as_completed

    run_id = uuid.uuid4().hex[:8]
    pending: dict[str, Item] = {}
    window = ITEMS_PER_WORKER * _workers(client)
    queue = iter([first])

    def submit() -> Any:
        item = next(queue, None) or next(todo, None)
        if item is None:
            return None
        key = f"hairc-item-{item.index:06d}-{run_id}"
        pending[key] = item
        return client.submit(run_item, item, str(folder.root), key=key, pure=False)

    flying = as_completed()
    for _ in range(window):
        future = submit()
        if future is None:
            break
        flying.add(future)
    try:
        _collect(flying, pending, submit, folder, progress, timings, on_row)
    finally:
        flying.clear()  # after an error: nothing of this run left in flight on the client


def _collect(flying, pending: dict[str, Item], submit, folder: Folder, progress, timings,
             on_row) -> None:  # fmt: skip
    """Each finished item's row appended as it comes, the next item submitted in its place."""
    for future in flying:
        item = pending.pop(future.key)
        if future.status in ("lost", "pending"):
            # it finished on a worker that died before its result was read: the scheduler
            # computes it again elsewhere, and it comes round once more
            pending[future.key] = item
            flying.add(future)
            continue
        if future.status == "finished":
            row = future.result()
        elif future.status == "error":
            row = lost_row(item, future.exception())
        else:  # cancelled: the scheduler went away
            raise OutputError(f"the Dask scheduler cancelled item {item.index}; the batch stops")
        future.release()
        folder.append(row)
        for name, seconds in row.get("timings", {}).items():
            timings[name] = timings.get(name, 0.0) + float(seconds)
        progress.item(row["status"] == "done")
        if on_row is not None:
            on_row(row)
        nxt = submit()
        if nxt is not None:
            flying.add(nxt)
