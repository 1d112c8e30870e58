"""The runtime's stages kept between builds of one style: `hairc watch` and `hairc view` grow
and render again on every save, and most edits touch one stage.

Each stage's output is stored under a key: the sha256 of the stage's name, the keys of the
stages whose outputs it reads, and the canonical JSON (`ir.to_json`) of exactly the `ir.Style`
fields it reads, with every file those fields name (a mesh, a sweep's strands, a painted map)
stood for by the sha256 of its bytes. A render setting then leaves every grow stage's key as
it was; a curl setting leaves the trace's; an edit of a field re-traces but keeps the head, the
roots and the depth map. The stages are pure functions of their inputs, so a cached output is
the output the stage would give again: the same bytes with or without the cache (tested).

The outputs are kept in memory, the last few of each stage (`per_stage`), so undoing an edit
finds the groom it had, while all of them together hold at most `budget` bytes of arrays (older
outputs go first; each stage's latest always stays). Outputs are shared, never copied: the
stages do not change their inputs in place."""

from __future__ import annotations

import dataclasses
import hashlib
import os
from collections import Counter, OrderedDict
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from .. import ir

T = TypeVar("T")

# stage: (the stages whose outputs it reads, the Style fields it reads), as runtime/pipeline.py
# runs them. A field read by a stage upstream is in that stage's key already.
STAGES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "head": ((), ("head",)),
    "scalp": (("head",), ("regions", "hairs", "seed", "density")),
    "collision": (("head",), ("collision",)),  # the scalp frame it reads is the head's alone
    "shearing": (("scalp",), ("length", "step", "max_steps")),
    "sweeps": (("scalp",), ("sweep",)),
    "trace": (
        ("head", "scalp", "collision", "shearing", "sweeps"),
        ("primitives", "pliability", "integrator", "step", "max_steps", "collision"),
    ),
    "offset+cluster": (("trace", "collision"), ("curl", "cluster", "seed", "collision")),
    "render": (("head", "scalp", "offset+cluster"), ("render", "hairs", "seed", "regions")),
}


def _files(value: Any) -> list[str]:
    """Every file path an IR value names (the `path` of a MeshHead, CurveSweep, ScalarMap)."""
    out: list[str] = []
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if f.name == "path" and isinstance(v, str):
                out.append(v)
            else:
                out += _files(v)
    elif isinstance(value, (tuple, list)):
        for v in value:
            out += _files(v)
    return out


class StageCache:
    """Stage outputs by the digest of their inputs (see the module's docstring). `runs` counts
    the stages that ran, `hits` those taken from the cache."""

    def __init__(self, per_stage: int = 2, budget: int = 1024**3):
        self.per_stage = per_stage
        self.budget = budget
        self._sizes: dict[tuple[str, str], int] = {}
        self._store: dict[str, OrderedDict[str, Any]] = {name: OrderedDict() for name in STAGES}
        self._file_digests: dict[tuple[str, int, int, int], str] = {}
        self.runs: Counter[str] = Counter()
        self.hits: Counter[str] = Counter()

    # ------------------------------------------------------------ keys
    def file_digest(self, path: str) -> str:
        """sha256 of a file's bytes, remembered by its size and times (`missing` when it cannot
        be read: the stage then raises the error it would without the cache)."""
        try:
            st = os.stat(path)
        except OSError:
            return "missing"
        stamp = (path, st.st_size, st.st_mtime_ns, st.st_ino)
        found = self._file_digests.get(stamp)
        if found is None:
            try:
                with open(path, "rb") as f:
                    found = hashlib.file_digest(f, "sha256").hexdigest()
            except OSError:
                return "missing"
            if len(self._file_digests) > 64:
                self._file_digests.clear()
            self._file_digests[stamp] = found
        return found

    def keys(self, style: ir.Style) -> dict[str, str]:
        """Every stage's key for `style`, in the order of STAGES."""
        return self._keys(style)[0]

    def _keys(self, style: ir.Style) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
        """The keys, and for each stage the digests of the files its key holds (its own and
        those of the stages upstream)."""
        keys: dict[str, str] = {}
        files: dict[str, dict[str, str]] = {}
        text: dict[str, bytes] = {}  # each field's canonical JSON, once
        for name, (after, fields) in STAGES.items():
            h = hashlib.sha256(name.encode())
            read: dict[str, str] = {}
            for upstream in after:
                h.update(keys[upstream].encode())
                read.update(files[upstream])
            for f in fields:
                value = getattr(style, f)
                if f not in text:
                    text[f] = ir.to_json(value).encode()
                h.update(f"\0{f}\0".encode() + text[f])
                for path in _files(value):
                    read[path] = self.file_digest(path)
                    h.update(f"\0{path}\0{read[path]}".encode())
            keys[name], files[name] = h.hexdigest(), read
        return keys, files

    # ------------------------------------------------------------ running
    def run(self, name: str, key: str, fn: Callable[[], T], files: dict[str, str]) -> T:
        """The output stored under `key`, or fn()'s; that is stored when the `files` (path:
        digest) the key holds still have those digests after the stage ran, so that a file
        that changed while the stage read it is not stored under its old contents."""
        store = self._store[name]
        if key in store:
            store.move_to_end(key)
            self.hits[name] += 1
            return store[key]
        value = fn()
        self.runs[name] += 1
        if all(self.file_digest(path) == digest for path, digest in files.items()):
            store[key] = value
            self._sizes[name, key] = _nbytes(value)
            while len(store) > self.per_stage:
                self._sizes.pop((name, store.popitem(last=False)[0]), None)
            self._trim()
        return value

    def _trim(self) -> None:
        """Drop outputs that are not their stage's latest while over the budget."""
        while sum(self._sizes.values()) > self.budget:
            older = [(n, k) for n, store in self._store.items() for k in list(store)[:-1]]
            if not older:
                return
            name, key = older[0]
            del self._store[name][key]
            self._sizes.pop((name, key), None)

    def runner(self, style: ir.Style) -> Callable[[str, Callable[[], T]], T]:
        """run(name, fn) for the stages of one build of `style`."""
        keys, files = self._keys(style)

        def run(name: str, fn: Callable[[], T]) -> T:
            return self.run(name, keys[name], fn, files[name])

        return run

    def clear(self) -> None:
        for store in self._store.values():
            store.clear()
        self._sizes.clear()


def _nbytes(value: Any, depth: int = 0) -> int:
    """The bytes of the numpy arrays an output holds (in tuples, dataclasses, objects)."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if depth > 3:
        return 0
    if isinstance(value, (tuple, list)):
        return sum(_nbytes(v, depth + 1) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return sum(_nbytes(getattr(value, f.name), depth + 1) for f in dataclasses.fields(value))
    if hasattr(value, "__dict__"):
        return sum(_nbytes(v, depth + 1) for v in vars(value).values())
    return 0


def run_uncached(name: str, fn: Callable[[], T]) -> T:
    """The runner without a cache: every stage runs."""
    return fn()


def runner(style: ir.Style, cache: StageCache | None) -> Callable[[str, Callable[[], Any]], Any]:
    return run_uncached if cache is None else cache.runner(style)


__all__ = ["STAGES", "StageCache", "runner"]
