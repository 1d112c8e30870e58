"""Progress on a terminal for the long commands (`build`, `render`, `batch`), through rich: a
bar over the stages (or the items), shown only when standard error is a terminal and the
command is not `--quiet`, drawn on standard error and cleared when done, so a pipe or a log
sees none of it. The stage timings are kept either way, for `--verbose`."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

GROW_STAGES = ("head", "scalp", "collision", "shearing", "sweeps", "trace", "offset+cluster")


def wanted(quiet: bool) -> bool:
    """Whether to draw progress: a terminal on standard error, and not --quiet."""
    try:
        return not quiet and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class Stages:
    """A bar over `stages` (the names, in order); `done(name, seconds)` as each ends, or
    `timed(name)` around one. `timings` holds every stage's seconds, `parts` a stage's own
    parts' seconds where it has them (the render's: `--verbose` lists them under it)."""

    def __init__(self, title: str, stages: Sequence[str], show: bool):
        self.title = title
        self.stages = list(stages)
        self.timings: dict[str, float] = {}
        self.parts: dict[str, dict[str, float]] = {}
        self._bar: Any = None
        self._task: Any = None
        self._show = show

    def __enter__(self) -> Stages:
        if self._show:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.completed}/{task.total}"),
                TimeElapsedColumn(),
                console=Console(file=sys.stderr),
                transient=True,
            )
            self._bar.start()
            self._task = self._bar.add_task(self._label(0), total=len(self.stages))
        return self

    def _label(self, k: int) -> str:
        upcoming = self.stages[k] if k < len(self.stages) else "done"
        return f"{self.title}: {upcoming}"

    def done(self, name: str, seconds: float) -> None:
        self.timings[name] = seconds
        if self._bar is not None:
            if name not in self.stages:  # a stage this style has beyond the usual (fit)
                self.stages.append(name)
            k = sum(1 for s in self.stages if s in self.timings)
            self._bar.update(self._task, completed=k, total=len(self.stages),
                             description=self._label(k))  # fmt: skip

    def timed(self, name: str) -> _Timed:
        return _Timed(self, name)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()

    def report(self) -> str:
        """The stages' seconds, one a line, each stage's parts indented under it (within its
        seconds: the total counts the stages alone) (`--verbose`)."""
        total = sum(self.timings.values())
        width = max((len(n) for n in self.timings), default=5)
        part_width = max((len(n) for p in self.parts.values() for n in p), default=0)
        width = max(width, part_width + 2)
        lines = []
        for name, t in self.timings.items():
            lines.append(f"  {name:<{width}} {t:8.3f} s")
            for part, seconds in self.parts.get(name, {}).items():
                lines.append(f"    {part:<{width - 2}} {seconds:8.3f} s")
        return "\n".join([*lines, f"  {'total':<{width}} {total:8.3f} s"]) + "\n"


class _Timed:
    def __init__(self, stages: Stages, name: str):
        self.stages, self.name = stages, name

    def __enter__(self) -> None:
        self.start = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        if exc[0] is None:
            self.stages.done(self.name, time.perf_counter() - self.start)


class Items:
    """A bar over a batch's items: done (of the total, counting those kept from an earlier
    run), failed, and items per second of this run."""

    def __init__(self, total: int, kept: int, show: bool):
        self.total, self.kept = total, kept
        self.built = self.failed = 0
        self.start = time.perf_counter()
        self._bar: Any = None
        self._show = show

    def __enter__(self) -> Items:
        if self._show:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("batch"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("failed {task.fields[failed]}  {task.fields[rate]:.2f} items/s"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=Console(file=sys.stderr),
                transient=True,
            )
            self._bar.start()
            self._task = self._bar.add_task("batch", total=self.total, completed=self.kept,
                                            failed=0, rate=0.0)  # fmt: skip
        return self

    @property
    def rate(self) -> float:
        elapsed = time.perf_counter() - self.start
        return (self.built + self.failed) / elapsed if elapsed > 0 else 0.0

    def item(self, ok: bool) -> None:
        if ok:
            self.built += 1
        else:
            self.failed += 1
        if self._bar is not None:
            done = self.kept + self.built + self.failed
            self._bar.update(self._task, completed=done, failed=self.failed, rate=self.rate)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()
