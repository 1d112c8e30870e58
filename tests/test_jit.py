"""The kernel cache: keyed on every module a kernel's file imports, and placed where it can be
written (runtime/jit.py)."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
from pathlib import Path

from hairc import cachedir
from hairc.runtime import collision, jit, trace


def test_a_kernel_depends_on_the_modules_it_inlines() -> None:
    """GIVEN the tracer's module WHEN its dependencies are listed THEN they hold the depth-map
    kernels it inlines (collision.py) and the registry whose codes it reads."""
    deps = {p.relative_to(jit.PACKAGE).as_posix() for p in jit.dependencies(Path(trace.__file__))}
    assert {"runtime/trace.py", "runtime/collision.py", "ir/primitives.py"} <= deps
    assert "compiler/lower.py" not in deps


def test_a_change_to_a_dependency_changes_the_stamp(monkeypatch) -> None:
    """GIVEN the tracer's cache stamp WHEN collision.py's contents change (its hash) THEN the
    stamp differs, so numba recompiles the tracer instead of running stale inlined code."""
    before = jit._stamp(Path(trace.__file__))
    real = jit.caching._hash_source_file
    target = str(Path(collision.__file__).resolve())

    def changed(path, mtime, size):
        return b"edited" if path == target else real(path, mtime, size)

    monkeypatch.setattr(jit.caching, "_hash_source_file", changed)
    assert jit._stamp(Path(trace.__file__)) != before


def test_kernels_are_cached_outside_the_package() -> None:
    """GIVEN a compiled tracer kernel WHEN its cache is located THEN it lies under the cache root,
    not beside the installed code."""
    path = Path(trace._trace_range._cache.cache_path)
    assert jit.KernelCacheLocator.root is not None
    assert jit.KernelCacheLocator.root in path.parents
    assert jit.PACKAGE not in path.parents


def _no_home(tmp_path: Path) -> str:
    """A HOME no account can write under, even root: a regular file."""
    home = tmp_path / "home-is-a-file"
    home.write_text("")
    return str(home)


def _only_the_temporary_folder(tmp_path: Path, monkeypatch) -> Path:
    """No cache settings, a HOME that cannot be written, and a temporary directory of the
    test's own (returned): the cache root can only be in the temporary directory."""
    for name in ("HAIRC_CACHE_DIR", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", _no_home(tmp_path))
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(jit.tempfile, "tempdir", str(temp))
    return temp


def test_no_writable_home_falls_back_to_the_temporary_folder(tmp_path, monkeypatch) -> None:
    """GIVEN no writable home and no cache settings WHEN the cache root is chosen THEN it is a
    folder in the temporary directory; HAIRC_CACHE_DIR, when writable, comes first."""
    temp = _only_the_temporary_folder(tmp_path, monkeypatch)
    assert jit.cache_root().parent == temp
    monkeypatch.setenv("HAIRC_CACHE_DIR", str(tmp_path / "mine"))
    assert jit.cache_root() == tmp_path / "mine"


def test_a_temporary_cache_folder_someone_else_can_write_is_passed_over(
    tmp_path, monkeypatch
) -> None:
    """GIVEN no writable home and no cache settings, and the temporary directory's hairc cache
    folder made first by another account, or writable by every account
    WHEN the cache root is chosen THEN it is a new private folder instead (the cache holds
    pickles that are loaded as code)."""
    temp = _only_the_temporary_folder(tmp_path, monkeypatch)
    shared = temp / f"hairc-cache-{os.getuid()}"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setattr(cachedir, "_made_here", functools.cache(cachedir._made_here.__wrapped__))
    chosen = jit.cache_root()
    assert chosen != shared and chosen.parent == temp and not chosen.stat().st_mode & 0o077
    assert jit.cache_root() == chosen  # one a process, not one a call
    shared.chmod(0o700)
    assert jit.cache_root() == shared
    if os.getuid() == 0:  # only root can give a folder to another account
        os.chown(shared, 12345, 12345)
        assert jit.cache_root() == chosen


def test_a_build_runs_for_an_account_without_a_home(tmp_path) -> None:
    """GIVEN a HOME that cannot be written and no cache settings (a service account, a
    read-only container)
    WHEN `hairc build` runs THEN it succeeds, with no traceback (the kernels come from the
    temporary folder, here pre-filled with this run's compiled kernels)."""
    root = jit.KernelCacheLocator.root or jit.cache_root()
    (tmp_path / f"hairc-cache-{os.getuid()}").symlink_to(root, target_is_directory=True)
    env = {k: v for k, v in os.environ.items()
           if k not in ("HAIRC_CACHE_DIR", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}  # fmt: skip
    env.update(HOME=_no_home(tmp_path), TMPDIR=str(tmp_path))
    out = tmp_path / "x.hair"
    command = ["build", "stdlib:bob", "--hairs", "200", "-o", str(out)]
    done = subprocess.run(
        [sys.executable, "-m", "hairc.cli", *command],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and out.stat().st_size > 0


def test_a_compiling_kernel_is_announced_once() -> None:
    """GIVEN the compile announcer on a stream WHEN numba reports compiles of a hairc kernel
    twice, and of a kernel outside hairc THEN one line says the kernels are compiling and
    where they are cached; a foreign kernel says nothing; stderr that is no terminal gets no
    announcer at all."""
    import io

    from numba import njit
    from numba.core import event

    from hairc.runtime import jit
    from hairc.runtime.collision import depth_lookup

    out = io.StringIO()
    listener = jit.CompileAnnouncer(out)

    @njit
    def foreign(x):
        return x + 1

    listener.on_start(event.Event("numba:compile", event.EventStatus.START,
                                  data={"dispatcher": foreign}))  # fmt: skip
    assert out.getvalue() == ""
    for _ in range(2):
        listener.on_start(event.Event("numba:compile", event.EventStatus.START,
                                      data={"dispatcher": depth_lookup}))  # fmt: skip
    text = out.getvalue()
    assert text.count("\n") == 1 and "compiling" in text and "numba" in text
    assert jit.announce_compiles(io.StringIO()) is not None  # an explicit stream: installed
    assert jit.announce_compiles() is None or __import__("sys").stderr.isatty()


def test_the_remembered_imports_follow_the_sources(tmp_path, monkeypatch) -> None:
    """GIVEN the imports file that spares a process parsing hairc's sources WHEN it is torn,
    or holds a foreign answer for a file whose size or time has changed THEN the imports are
    parsed again and equal the parser's own answer."""
    monkeypatch.setattr(jit.KernelCacheLocator, "root", tmp_path)
    path = Path(trace.__file__).resolve()
    truth = jit._parse_imports(path)
    (fresh_file := jit._ImportsFile()._file()).parent.mkdir(parents=True, exist_ok=True)
    fresh_file.write_text("{torn")
    fresh = jit._ImportsFile()
    monkeypatch.setattr(jit, "_IMPORTS", fresh)
    jit._imports.cache_clear()
    assert jit._imports(path) == truth  # parsed, and written back whole
    assert jit._ImportsFile().get(path, path.stat()) == truth
    st = path.stat()
    wrong = [st.st_mtime_ns - 1, st.st_size, [str(path)]]  # an older version's answer
    fresh.entries = {str(path): wrong}
    jit._imports.cache_clear()
    assert jit._imports(path) == truth
    jit._imports.cache_clear()


def test_compiling_ahead_starts_one_second_process_and_ends_it(tmp_path, monkeypatch) -> None:
    """GIVEN a CompileAhead whose second process is a stand-in (it writes a file, then waits
    a minute) WHEN numba reports compiles of a kernel outside hairc, then of hairc kernels
    twice THEN one process starts, at the first hairc kernel only; `close()` ends it at once
    (nothing outlives the command) and stops listening; a warm cache (no compile event) or a
    machine of one core starts nothing."""
    import time

    from numba import njit
    from numba.core import event

    from hairc.runtime.collision import depth_lookup

    started = tmp_path / "started"
    code = f"import pathlib, time; pathlib.Path({str(started)!r}).touch(); time.sleep(60)"
    stand_in = [sys.executable, "-c", code]

    @njit
    def foreign(x):
        return x + 1

    def compiling(dispatcher):
        return event.Event("numba:compile", event.EventStatus.START,
                           data={"dispatcher": dispatcher})  # fmt: skip

    quiet = jit.CompileAhead("render", stand_in)
    quiet.close()
    assert quiet.child is None  # no compile: nothing started
    ahead = jit.CompileAhead("render", stand_in)
    event.register("numba:compile", ahead)
    ahead.on_start(compiling(foreign))
    assert ahead.child is None
    ahead.on_start(compiling(depth_lookup))
    first = ahead.child
    assert first is not None
    ahead.on_start(compiling(depth_lookup))
    assert ahead.child is first
    deadline = time.monotonic() + 30
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert started.exists()
    t = time.monotonic()
    ahead.close()
    assert first.poll() is not None and time.monotonic() - t < 10
    assert ahead not in event._registered["numba:compile"]
    assert jit.CompileAhead("render").argv[-3:] == ["hairc.warmup", "--part", "render"]
    one_core = jit.CompileAhead("render", stand_in)
    monkeypatch.setattr(jit.os, "cpu_count", lambda: 1)
    one_core.on_start(compiling(depth_lookup))
    assert one_core.child is None  # one core: nothing to gain


def test_a_stage_waits_for_the_second_process_part_it_needs() -> None:
    """GIVEN a CompileAhead for parts "curl,render,shadows" whose second process is a stand-in
    that takes "curl" and "render" (as the warm-up takes each part before it begins it),
    finishes "curl" after half a second and then works on WHEN the command's stages ask for
    their parts THEN "curl" waits until the second process has finished it (not longer),
    "render", begun there, waits until the stage's limit, "shadows", not begun there, waits not
    at all and is taken by the command (the second process will skip it), a part it does not
    compile and any part outside a `with` block wait not at all; `close()` removes the
    progress file and the parts' claims."""
    import time

    from numba.core import event

    from hairc.runtime.collision import depth_lookup

    code = ("import sys, time; sys.path.insert(0, sys.argv[1]); from hairc.runtime import jit; "
            "from pathlib import Path; p = Path(sys.argv[sys.argv.index('--progress') + 1]); "
            "assert jit.claim(p, 'curl') and jit.claim(p, 'render'); time.sleep(0.5); "
            "open(p, 'a').write('curl\\n'); time.sleep(60)")  # fmt: skip
    src = str(Path(jit.__file__).resolve().parents[2])
    stand_in = [sys.executable, "-c", code, src]
    with jit.CompileAhead("curl,render,shadows", stand_in) as ahead:
        assert jit._AHEAD is ahead
        jit.ahead("curl")  # nothing started yet: a warm cache
        ahead.on_start(event.Event("numba:compile", event.EventStatus.START,
                                   data={"dispatcher": depth_lookup}))  # fmt: skip
        assert ahead.child is not None and ahead.progress is not None
        deadline = time.monotonic() + 30  # the stand-in's claims, before its part is done
        while not jit.claim_path(ahead.progress, "render").exists():
            assert time.monotonic() < deadline
            time.sleep(0.01)
        t = time.monotonic()
        jit.ahead("curl")
        waited = time.monotonic() - t
        assert 0.2 < waited < 20, waited
        assert ahead.done() == ("curl",)
        assert ahead.wait_for("curl") < 0.1  # done: at once
        assert 0.25 < ahead.wait_for("render", limit=0.3) < 5  # in progress: up to the limit
        assert ahead.wait_for("shadows") < 0.1  # not begun there: taken here
        assert not jit.claim(ahead.progress, "shadows")  # so the second process skips it
        assert ahead.wait_for("export") == 0.0  # not one of its parts
        progress = ahead.progress
    assert jit._AHEAD is None and not progress.exists()
    assert not list(progress.parent.glob(progress.name + ".*"))  # the claims too
    assert ahead.child.poll() is not None  # ended with the command
    t = time.monotonic()
    jit.ahead("render")
    assert time.monotonic() - t < 0.1


def test_the_warm_up_skips_the_parts_the_command_took(tmp_path, monkeypatch) -> None:
    """GIVEN the warm-up run as a command's second process (`--progress FILE`) for parts
    "a,b,c", the command having taken "b" WHEN it runs THEN it runs "a" and "c" only, in
    order, names each in the progress file when done, and takes each before it begins it;
    run as `make`'s warm-up (no progress file) it runs every part."""
    from hairc import warmup

    ran: list[str] = []
    monkeypatch.setattr(warmup, "_PART", {k: (lambda folder, k=k: ran.append(k)) for k in "abc"})
    progress = tmp_path / "progress.txt"
    progress.touch()
    assert jit.claim(progress, "b")
    assert warmup.main(["--part", "a,b,c", "--progress", str(progress)]) == 0
    assert ran == ["a", "c"]
    assert progress.read_text().split() == ["a", "c"]
    assert not jit.claim(progress, "a") and not jit.claim(progress, "c")
    ran.clear()
    assert warmup.main(["--part", "a,b,c"]) == 0
    assert ran == ["a", "b", "c"]


_TRACE_ONCE = r"""
import numpy as np
from numba.core import event

compiled = []


class Count(event.Listener):
    def on_start(self, ev):
        if ev.data["dispatcher"].py_func.__name__ == "_trace_one":
            compiled.append(str(ev.data["args"]))

    def on_end(self, ev):
        pass


event.register("numba:compile", Count())
from hairc.compiler.pipeline import compile_target
from hairc.runtime.trace import trace_strands

style = compile_target("stdlib:buzz_cut", settings=["collision.enabled=false"]).style
d = np.random.default_rng(0).normal(size=(8, 3))
d /= np.linalg.norm(d, axis=1, keepdims=True)
result = trace_strands(0.09 * d, d, np.full(8, 0.01), np.zeros(8, np.int64), style, np.zeros(3))
assert result.strands.count == 8
print(len(compiled))
"""


def test_the_tracer_compiles_its_strand_function_once(tmp_path) -> None:
    """GIVEN an empty kernel cache
    WHEN a process traces strands (the first trace on a fresh machine)
    THEN the per-strand function `trace._trace_one` compiles once (a prange kernel typed its
    index int64 while inferring its types and uint64 while lowering its parallel loop, and so
    compiled the 10-12 s function twice; the tracer is now a serial kernel over chunks of
    strands, runtime/parallel.py)."""
    env = dict(os.environ, HAIRC_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", _TRACE_ONCE], env=env, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-1] == "1", out.stdout


_LOAD_BOUNDS = """
import json, numpy as np
import numba.core.base as base
refreshes = []
real = base.BaseContext.refresh
base.BaseContext.refresh = lambda self: (refreshes.append(1), real(self))[1]
from hairc.runtime import bounds
lo, hi = bounds.bounds(np.array([[0.0, 1.0, 2.0], [3.0, -4.0, 5.0], [-1.0, 0.5, 9.0]]))
hits = sum(bounds._bounds.stats.cache_hits.values())
print(json.dumps([lo.tolist(), hi.tolist(), hits, len(refreshes)]))
"""


def test_a_cached_kernel_loads_and_runs_without_numbas_compiler_refresh(tmp_path) -> None:
    """GIVEN an empty kernel cache WHEN a process compiles a kernel that allocates its arrays
    in numba and returns them (bounds._bounds: numba's runtime, boxing), and a second process
    loads it from the cache THEN the second never runs numba's compiler refresh (the first,
    compiling, does) and both give the points' bounding box."""
    env = {**os.environ, "HAIRC_CACHE_DIR": str(tmp_path / "cache")}
    runs = []
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", _LOAD_BOUNDS], env=env,
                              capture_output=True, text=True, timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        runs.append(json.loads(done.stdout))
    for lo, hi, _, _ in runs:
        assert lo == [-1.0, -4.0, 2.0] and hi == [3.0, 1.0, 9.0]
    (_, _, hits_first, refreshes_first), (_, _, hits_second, refreshes_second) = runs
    assert hits_first == 0 and refreshes_first > 0  # compiled
    assert hits_second == 1 and refreshes_second == 0  # loaded: no refresh


def test_every_part_a_stage_waits_for_is_a_warm_up_part() -> None:
    """GIVEN the runtime's `jit.ahead(part)` calls (a stage waiting for the second process)
    and the parts the commands' second processes and `make`'s warm-up are given THEN each of
    them names a warm-up part, a render's second process has every part a stage waits for, a
    build's every part but the renderer's, and the warm-up's second half every part but the
    grow (a part missing from a list is compiled in the command's own process, not ahead)."""
    import ast
    import inspect

    from hairc import cli, warmup

    waited = set()
    for path in (jit.PACKAGE / "runtime").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Call)
                and ast.unparse(node.func) in ("jit.ahead", "ahead")
                and node.args
                and isinstance(node.args[0], ast.Constant)
            ):
                waited.add(node.args[0].value)
    assert {"noise", "curl", "cluster", "collide", "render"} <= waited
    assert inspect.signature(jit.compile_ahead).parameters["part"].default == cli.AHEAD_RENDER
    renders = (cli.AHEAD_RENDER, cli.AHEAD_RENDER_BUILTIN_HEAD)
    for parts in (*renders, cli.AHEAD_BUILD, *warmup.PARTS):
        assert set(parts.split(",")) <= set(warmup._PART), parts
    for render in renders:
        assert set(render.split(",")) == waited
        assert len(render.split(",")) == len(waited)
    assert set(cli.AHEAD_BUILD.split(",")) == waited - {"render"}
    assert set(warmup.PARTS[1].split(",")) >= waited
