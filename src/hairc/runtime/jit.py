"""numba's on-disk cache of compiled kernels, made safe to share kernels between modules and to
run from a read-only install.

numba keys a cached kernel on its own source file only, so a kernel that inlines another
module's kernel (the tracer calls the depth-map lookup of collision.py) would keep running the
old code after that module changed. `KernelCacheLocator` keys every hairc kernel on its file
and on every hairc module that file imports, transitively: change any of them and the kernel
compiles again. It keeps the cache out of the installed package, under the first writable of
$HAIRC_CACHE_DIR, $NUMBA_CACHE_DIR, $XDG_CACHE_HOME/hairc (~/.cache/hairc), or a folder in the
system's temporary directory (a service account with no home, a read-only container), so a
runtime command never fails for want of a writable cache.

`install()` runs once, when `hairc.runtime` is imported, before any kernel is defined; so does
`announce_compiles()`, which says once on a terminal's stderr that the kernels are compiling
(a first run, or the first after an update, spends 10-15 s there; loading them from the cache
is quiet). `compile_ahead(parts)` has a command compile the kernels of its later stages (the
curls' noise, the clustering's, the renderer's, the push out after the curls) in a second
process while it compiles the earlier ones (the scalp's, the tracer's) itself, and
`ahead(part)` has it wait for the second process's part before the stage that needs it, or
take the part itself when the second process has not begun it (`claim`: numba compiles on
one thread; `hairc.warmup` has the parts). The kernels' options and the intrinsics they call
instead of numba's compiled builtins are in `kernel_ops.py`.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from numba.core import caching, config, event

from hairc.cachedir import cache_root

PACKAGE = Path(__file__).resolve().parents[1]  # src/hairc


@functools.cache
def _imports(path: Path) -> tuple[Path, ...]:
    """The files of the hairc modules that `path` imports (absolute and relative imports),
    remembered on disk by the file's size and modification time (`_ImportsFile`): parsing
    hairc's sources costs a process a few tenths of a second, reading the answers a few ms."""
    st = path.stat()
    known = _IMPORTS.get(path, st)
    if known is not None:
        return known
    found = _parse_imports(path)
    _IMPORTS.put(path, st, found)
    return found


def _module_level(tree: ast.Module):
    """The statements a module runs when imported: not the bodies of its functions (a kernel
    sees only the module's globals, so what a function imports when called cannot reach it:
    `hairc/__init__.py` loads the whole API that way) nor `if TYPE_CHECKING:` blocks."""
    stack: list[ast.AST] = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            continue
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def _parse_imports(path: Path) -> tuple[Path, ...]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1]
    if path.name == "__init__.py":
        package = path.relative_to(PACKAGE.parent).parts[:-1]
    names: list[tuple[str, ...]] = []
    for node in _module_level(tree):
        if isinstance(node, ast.Import):
            names += [tuple(a.name.split(".")) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = tuple(node.module.split(".")) if node.module else ()
            if node.level:
                base = package[: len(package) - node.level + 1] + base
            names.append(base)
            names += [(*base, a.name) for a in node.names]
    out = []
    for parts in names:
        if not parts or parts[0] != "hairc":
            continue
        for candidate in (PACKAGE.joinpath(*parts[1:]).with_suffix(".py"),
                          PACKAGE.joinpath(*parts[1:], "__init__.py")):  # fmt: skip
            if candidate.is_file():
                out.append(candidate)
    return tuple(sorted(set(out)))


@functools.cache
def _scan_id() -> str:
    """This module's source digest: another version of the scan keeps its own answers."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


class _ImportsFile:
    """`_parse_imports`'s answers, by file, in `cache_root()/numba/imports-*.json`: {path:
    [mtime_ns, size, [imported paths]]}. A torn, foreign or unwritable file is only slower
    (the answer is parsed again); writes are atomic, so processes may share it."""

    def __init__(self) -> None:
        self.entries: dict[str, list] | None = None

    def _file(self) -> Path:
        return (KernelCacheLocator.root or cache_root()) / "numba" / f"imports-{_scan_id()}.json"

    def _load(self) -> dict[str, list]:
        if self.entries is None:
            try:
                data = json.loads(self._file().read_text(encoding="utf-8"))
                self.entries = data if isinstance(data, dict) else {}
            except (OSError, ValueError):
                self.entries = {}
        return self.entries

    def get(self, path: Path, st: os.stat_result) -> tuple[Path, ...] | None:
        entry = self._load().get(str(path))
        if (
            isinstance(entry, list) and len(entry) == 3 and entry[0] == st.st_mtime_ns
            and entry[1] == st.st_size and isinstance(entry[2], list)
            and all(isinstance(x, str) for x in entry[2])
        ):  # fmt: skip
            return tuple(Path(x) for x in entry[2])
        return None

    def put(self, path: Path, st: os.stat_result, found: tuple[Path, ...]) -> None:
        entries = self._load()
        entries[str(path)] = [st.st_mtime_ns, st.st_size, [str(x) for x in found]]
        target = self._file()
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".json.tmp")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(entries, f, sort_keys=True)
            os.replace(tmp, target)
            for stale in target.parent.glob("imports-*.json"):  # other versions' answers
                if stale != target:
                    stale.unlink(missing_ok=True)
        except OSError:
            pass


_IMPORTS = _ImportsFile()


def dependencies(path: Path) -> tuple[Path, ...]:
    """`path` and every hairc source file it imports, transitively."""
    seen: set[Path] = set()
    stack = [path.resolve()]
    while stack:
        p = stack.pop()
        if p not in seen:
            seen.add(p)
            stack.extend(_imports(p))
    return tuple(sorted(seen))


def _stamp(path: Path) -> str:
    """The digest of `path`'s dependencies' sources (their paths, sizes and times)."""
    digest = hashlib.sha256()
    for dep in dependencies(path):
        st = dep.stat()
        digest.update(str(dep.relative_to(PACKAGE)).encode())
        digest.update(caching._hash_source_file(str(dep), st.st_mtime, st.st_size))
    return digest.hexdigest()


_STAMPS: dict[Path, str] = {}
_ENSURED: set[str] = set()  # cache folders found writable in this process


class KernelCacheLocator(caching._CacheLocator):
    """Caches hairc's kernels under `cache_root()`, stamped with their dependencies' sources."""

    root: Path | None = None

    def __init__(self, py_func, places: tuple[Path, str]):
        self._py_file, self._cache_path = places
        self._lineno = py_func.__code__.co_firstlineno

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        # once a file a process: numba asks for every kernel, and the running code is what
        # was imported, so the stamp it was compiled or loaded under holds all along
        if self._py_file not in _STAMPS:
            _STAMPS[self._py_file] = _stamp(self._py_file)
        return _STAMPS[self._py_file]

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        places = _places(py_file)
        if places is None:
            return None  # not hairc's: numba's own locators take it
        self = cls(py_func, places)
        if self._cache_path not in _ENSURED:  # once a folder a process (a file made and removed)
            try:
                self.ensure_cache_path()
            except OSError:
                return None
            _ENSURED.add(self._cache_path)
        return self


@functools.cache
def _places(py_file: str) -> tuple[Path, str] | None:
    """(the resolved source file, its kernels' cache folder), None for a file not hairc's:
    once a file a process, as numba asks for every kernel."""
    path = Path(py_file).resolve()
    if not path.is_file() or PACKAGE not in path.parents:
        return None
    root = KernelCacheLocator.root or cache_root()
    KernelCacheLocator.root = root
    return path, str(root / "numba" / KernelCacheLocator.get_suitable_cache_subpath(py_file))


_NUMBA_LOCATORS = "UserProvidedCacheLocator, InTreeCacheLocator, UserWideCacheLocator, " \
                  "IPythonCacheLocator, ZipCacheLocator"  # fmt: skip


def _load_kernel(self, sig, target_context):
    """`caching.Cache.load_overload` for hairc's kernels: the cached machine code loaded with
    only what running it needs (`_ready_to_run`), not numba's whole `refresh()` of its
    compiler, which imports and registers every typing and lowering module numba has (0.3-0.4
    s, a runtime command's first kernel; compiling a kernel runs it, as numba's compiler
    calls it itself). Another library's kernels load as numba loads them."""
    if not isinstance(self._impl.locator, KernelCacheLocator):
        return _NUMBA_LOAD(self, sig, target_context)
    _ready_to_run(target_context)
    with self._guard_against_spurious_io_errors():
        return self._load_overload(sig, target_context)


def _ready_to_run(target_context) -> None:
    """What compiled code finds at run time that numba sets up in `refresh()`: the runtime's
    (NRT) functions and symbols, and the hash secret's symbols (numba.cpython.hashing, on
    import). The C helpers, Python's symbols and the maths functions come with the target
    context itself."""
    from numba.core.runtime import rtsys
    from numba.cpython import hashing  # noqa: F401

    rtsys.initialize(target_context)


_NUMBA_LOAD = caching.Cache.load_overload
_LOAD_PARTS = ("_guard_against_spurious_io_errors", "_load_overload")


def install() -> None:
    """Make numba find hairc's kernels with `KernelCacheLocator` (other code keeps numba's):
    through numba's NUMBA_CACHE_LOCATOR_CLASSES setting where it has one, else first in its
    list of locators; and load them with `_load_kernel` (where numba's cache has the parts it
    uses; else as numba loads them)."""
    if all(hasattr(caching.Cache, part) for part in _LOAD_PARTS):
        caching.Cache.load_overload = _load_kernel
    if hasattr(config, "CACHE_LOCATOR_CLASSES"):
        ours = f"{__name__}.KernelCacheLocator"
        current = config.CACHE_LOCATOR_CLASSES or _NUMBA_LOCATORS
        if ours not in current:
            config.CACHE_LOCATOR_CLASSES = f"{ours}, {current}"
    elif KernelCacheLocator not in caching._CacheImpl._locator_classes:
        caching._CacheImpl._locator_classes.insert(0, KernelCacheLocator)


class CompileAnnouncer(event.Listener):
    """Writes one line to `stream` when the first hairc kernel of the process starts
    compiling (numba's "numba:compile" event; a kernel loaded from the cache sends none)."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.said = False

    def on_start(self, ev: event.Event) -> None:
        if self.said or not _hairc_kernel(ev):
            return
        self.said = True
        root = KernelCacheLocator.root or cache_root()
        self.stream.write(
            "hairc: compiling its kernels for this machine (a first run, or the first after an "
            f"update: about 15 s, once; then cached in {root / 'numba'})\n"
        )
        self.stream.flush()

    def on_end(self, ev: event.Event) -> None:
        pass


def announce_compiles(stream=None) -> CompileAnnouncer | None:
    """Install a `CompileAnnouncer` on `stream` (default: stderr, and only when it is a
    terminal: scripts and tests that read stderr see no extra line). Returns it, or None."""
    import sys

    if stream is None:
        stream = sys.stderr
        if not (hasattr(stream, "isatty") and stream.isatty()):
            return None
    listener = CompileAnnouncer(stream)
    event.register("numba:compile", listener)
    return listener


def _hairc_kernel(ev: event.Event) -> bool:
    """Whether a "numba:compile" event is for a kernel of hairc's own."""
    dispatcher = (ev.data or {}).get("dispatcher")
    code = getattr(getattr(dispatcher, "py_func", None), "__code__", None)
    return PACKAGE in Path(getattr(code, "co_filename", "") or ".").resolve().parents


AHEAD_POLL = 0.02  # seconds between looks at the second process's progress
AHEAD_WAIT_LIMIT = 300.0  # the most a stage waits for it (it compiles for well under a minute)


class CompileAhead(event.Listener):
    """When the first hairc kernel of the process starts compiling (the cache lacks it: a
    fresh machine, or the first run after an update), starts `python -m hairc.warmup --part
    PARTS --progress FILE` in a second process: it compiles those parts' kernels, in order,
    into the shared cache while this process compiles the ones it needs first, and names each
    part in FILE when it is done. Before a stage that needs a part's kernels, the command calls
    `jit.ahead(part)`: while the second process is still on that part (or one before it), it
    waits for it rather than compile the same kernels beside it, then loads them from the
    cache. `close()` ends it: nothing outlives the command. A warm cache starts nothing, nor
    does a machine of one core (the second process would only take turns with this one)."""

    def __init__(self, part: str, argv: list[str] | None = None) -> None:
        self.parts = tuple(part.split(","))
        self.argv = argv or [sys.executable, "-m", "hairc.warmup", "--part", part]
        self.child: subprocess.Popen | None = None
        self.progress: Path | None = None
        self.started = False

    def on_start(self, ev: event.Event) -> None:
        if self.started or not _hairc_kernel(ev):
            return
        self.started = True
        if (os.cpu_count() or 1) < 2:
            return
        argv = self.argv
        with contextlib.suppress(OSError):
            fd, name = tempfile.mkstemp(prefix="hairc-ahead-", suffix=".txt")
            os.close(fd)
            self.progress = Path(name)
            argv = [*argv, "--progress", name]
        with contextlib.suppress(OSError):  # none: this process compiles everything itself
            self.child = subprocess.Popen(
                argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )  # fmt: skip

    def on_end(self, ev: event.Event) -> None:
        pass

    def done(self) -> tuple[str, ...]:
        """The parts the second process has finished."""
        if self.progress is None:
            return ()
        try:
            return tuple(self.progress.read_text(encoding="utf-8").split())
        except OSError:
            return ()

    def wait_for(self, part: str, limit: float = AHEAD_WAIT_LIMIT) -> float:
        """Wait, at most `limit` seconds, until the second process has finished `part` (or
        ended); at once when it has none, or none runs, or when it has not begun `part`:
        this process then takes the part (`claim`), and the second skips it when it gets
        there. Returns the seconds waited."""
        if self.child is None or part not in self.parts or self.progress is None:
            return 0.0
        if part not in self.done() and claim(self.progress, part):
            return 0.0  # not begun there: compiled here, as the stage runs
        start = time.monotonic()
        while self.child.poll() is None and part not in self.done():
            if time.monotonic() - start > limit:
                break
            time.sleep(AHEAD_POLL)
        return time.monotonic() - start

    def close(self) -> None:
        """Stop listening and end the second process if it still runs (what it compiled so
        far stays cached: numba writes each kernel's files whole, then renames them)."""
        global _AHEAD
        if _AHEAD is self:
            _AHEAD = None
        with contextlib.suppress(ValueError):  # not registered (a caller's own listener)
            event.unregister("numba:compile", self)
        if self.child is not None and self.child.poll() is None:
            self.child.terminate()
            try:
                self.child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.child.kill()
                self.child.wait()
        if self.progress is not None:
            for path in (self.progress, *(claim_path(self.progress, p) for p in self.parts)):
                with contextlib.suppress(OSError):
                    path.unlink()

    def __enter__(self) -> CompileAhead:
        global _AHEAD
        event.register("numba:compile", self)
        _AHEAD = self
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_AHEAD: CompileAhead | None = None  # the command's, while its `with` block runs


def claim_path(progress: Path, part: str) -> Path:
    """The file whose making takes `part` of a compile-ahead whose progress file is
    `progress` (`claim`)."""
    return progress.with_name(f"{progress.name}.{part}")


def claim(progress: Path, part: str) -> bool:
    """Take `part` for this process: True when no process took it before (the file is made
    with O_EXCL, so of the command and its second process exactly one gets it), False when
    one did. A folder that cannot be written takes nothing: False."""
    try:
        os.close(os.open(claim_path(progress, part), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except OSError:
        return False
    return True


def ahead(part: str) -> None:
    """Before a stage that needs the kernels of the warm-up's `part`: wait for the command's
    second process to compile them, when it is doing so (`CompileAhead.wait_for`); else
    nothing (a warm cache, a library caller, `hairc watch`)."""
    if _AHEAD is not None:
        _AHEAD.wait_for(part)


def compile_ahead(part: str = "noise,cluster,render,collide,curl") -> CompileAhead:
    """A `CompileAhead` for the warm-up's parts `part` (joined by commas, in the order the
    command needs them), listening while its `with` block runs."""
    return CompileAhead(part)
