"""What a head gives whatever the style: kept by a digest of its inputs, in the process and on
disk beside the kernels.

The spherical depth map (§3.2) and the ray grid the root sampling casts against depend only on
the head mesh, a centre and a resolution; the same head gives the same ones in every process
(and in every frame of `hairc watch`). `arrays(kind, key, build)` returns `build()`'s arrays
from a small store in the process, else from `cache_root()/heads/KIND-DIGEST.npz`, else builds
them and stores them in both. The digest covers the key's arrays and numbers and the source of
the module that builds them (`code`), so a change to that code builds them anew. A torn,
foreign or unwritable file is only slower; the arrays returned are read-only, and every caller
gets the same values as from `build()` itself, byte for byte.

Before it builds them it looks in the store hairc ships (`SHIPPED`): the built-in head's depth
map and ray grid, whose builds compile kernels a first run would otherwise spend about 2 s on
(`tools/ship_head_memo.py` writes it, from `hairc.runtime.head.shipped_memo_entries`;
its entries are named by the same digest, so a change to the code that builds them, or to the
head, misses them and builds anew, and a test says the file is out of date)."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import tempfile
import zipfile
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path

import numpy as np


class Kept(OrderedDict):
    """What a process keeps of a few recent inputs, by key, the least recently used going
    first past `limit` (the renderer's head rasters, normals and shadow planes: too large for
    the disk, the same in the next frame)."""

    def __init__(self, limit: int):
        super().__init__()
        self.limit = limit

    def fetch(self, key: str) -> object | None:
        """The value kept for `key` (now the most recently used), or None."""
        found = self.get(key)
        if found is not None:
            self.move_to_end(key)
        return found

    def keep(self, key: str, value: object) -> object:
        """Keep `value` for `key` and return it."""
        self[key] = value
        self.move_to_end(key)
        while len(self) > self.limit:
            self.popitem(last=False)
        return value


SHIPPED = Path(__file__).with_name("builtin_head_memo.npz")
LIVE_ENTRIES = 24  # results kept in the process (a few heads' depth maps and grids)
DISK_ENTRIES = 64  # files kept on disk for each kind; the least recently used go first

_LIVE = Kept(LIVE_ENTRIES)


def digest(*parts: object) -> str:
    """A digest of arrays (their dtype, shape and bytes), numbers, strings and None."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            a = np.ascontiguousarray(part)
            h.update(f"a{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(f"{type(part).__name__}:{part!r};".encode())
    return h.hexdigest()[:32]


_CODE: dict[str, str] = {}


def _code_digest(code: str) -> str:
    if code not in _CODE:
        _CODE[code] = hashlib.sha256(Path(code).read_bytes()).hexdigest()[:16]
    return _CODE[code]


def arrays(
    kind: str, key: tuple, build: Callable[[], dict[str, np.ndarray]], code: str
) -> dict[str, np.ndarray]:
    """`build()`'s named arrays for `key` (see the module doc); `code` is the path of the
    module whose code `build` runs."""
    name = entry_name(kind, key, code)
    if _RECORD is not None and kind in _RECORD[0]:
        _RECORD[1][name] = found = {k: np.ascontiguousarray(v) for k, v in build().items()}
        return found
    found = _LIVE.fetch(name)
    if found is None:
        found = _read(name)
        if found is None:
            # the shipped file is compressed (3x slower to read): kept on disk after
            found = _shipped(name) or {k: np.ascontiguousarray(v) for k, v in build().items()}
            _write(name, kind, found)
        for part in found.values():
            part.flags.writeable = False
        _LIVE.keep(name, found)
    return found


def entry_name(kind: str, key: tuple, code: str) -> str:
    """The name `arrays` keeps `kind`'s arrays for `key` under (in the process, on disk and
    in `SHIPPED`)."""
    return f"{kind}-{digest(_code_digest(code), *key)}"


_RECORD: tuple[frozenset[str], dict[str, dict[str, np.ndarray]]] | None = None


@contextlib.contextmanager
def recording(kinds: tuple[str, ...]):
    """Within the block, `arrays` of these kinds builds its arrays anew (nothing read, nothing
    kept) and adds them to the dict yielded, by entry name: what `write_shipped` ships."""
    global _RECORD
    made: dict[str, dict[str, np.ndarray]] = {}
    outer, _RECORD = _RECORD, (frozenset(kinds), made)
    try:
        yield made
    finally:
        _RECORD = outer


def write_shipped(made: dict[str, dict[str, np.ndarray]], path: Path | None = None) -> None:
    """Write `recording`'s entries to `path` (default `SHIPPED`; compressed, whole or not at
    all)."""
    from hairc.files import atomic_path

    members = {f"{name}/{part}": a for name, parts in made.items() for part, a in parts.items()}
    with atomic_path(SHIPPED if path is None else path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **members)


def shipped_names() -> frozenset[str]:
    """The entries `SHIPPED` holds (none when it is missing or not whole)."""
    return _names(SHIPPED)


@functools.cache
def _names(path: Path) -> frozenset[str]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return frozenset(member.rsplit("/", 1)[0] for member in data.files)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return frozenset()


def _shipped(name: str) -> dict[str, np.ndarray] | None:
    if name not in shipped_names():
        return None
    try:
        with np.load(SHIPPED, allow_pickle=False) as data:
            prefix = name + "/"
            return {m.removeprefix(prefix): data[m] for m in data.files if m.startswith(prefix)}
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None


def clear() -> None:
    """Forget what the process keeps (the files stay)."""
    _LIVE.clear()


def _folder() -> Path:
    from .jit import KernelCacheLocator, cache_root

    return (KernelCacheLocator.root or cache_root()) / "heads"


def _read(name: str) -> dict[str, np.ndarray] | None:
    path = _folder() / f"{name}.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            found = {k: data[k] for k in data.files}
        os.utime(path)  # recently used
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    return found


def _write(name: str, kind: str, found: dict[str, np.ndarray]) -> None:
    folder = _folder()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz.tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **found)
        os.replace(tmp, folder / f"{name}.npz")
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        return
    with contextlib.suppress(OSError):
        mine = sorted(folder.glob(f"{kind}-*.npz"), key=lambda p: p.stat().st_mtime)
        for stale in mine[:-DISK_ENTRIES]:
            stale.unlink(missing_ok=True)
