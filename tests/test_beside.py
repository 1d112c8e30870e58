"""beside.py: a runtime command compiles its script in a forked child while it imports the
runtime; the child's value is the one this process would compute, and failures fall back."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hairc import beside

ROOT = Path(__file__).resolve().parent.parent
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux")
NO_CHILD_LEFT = """
    import os
    try:
        os.waitpid(-1, os.WNOHANG)
    except ChildProcessError:
        print("no child left")
"""


def python(code: str, *args: str, reaped: bool = False) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter (this one has numba imported: it never forks); `reaped`:
    then it prints "no child left" if it has no child process, reaped or running."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    code = textwrap.dedent(code) + (textwrap.dedent(NO_CHILD_LEFT) if reaped else "")
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True, text=True, env=env, timeout=300, check=False,
    )  # fmt: skip


def prints(code: str, reaped: bool = False) -> tuple[str, str]:
    """(stdout stripped, stderr) of `code` run by `python`, which must exit 0."""
    out = python(code, reaped=reaped)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip(), out.stderr


def test_no_fork_once_numba_is_imported():
    import numba  # noqa: F401 - what a process with the runtime has

    assert not beside.can_fork()
    ran = []
    assert beside.run_beside(lambda: 1, lambda: ran.append(True)) is None
    assert ran == []  # the caller computes work() and goes on as without a child


@linux_only
def test_work_runs_in_a_child_while_meanwhile_runs_here():
    said, _ = prints("""
        import os, time
        from hairc.beside import run_beside
        here = os.getpid()
        marks = []
        def work():
            time.sleep(0.3)
            return os.getpid(), os.getppid(), [1.5, "x"]
        def meanwhile():
            marks.append(time.perf_counter())
            time.sleep(0.3)
        t = time.perf_counter()
        pid, parent, value = run_beside(work, meanwhile)
        took = time.perf_counter() - t
        assert pid != here and parent == here, (pid, parent, here)
        assert value == [1.5, "x"] and marks
        assert took < 0.55, took  # the two sleeps overlapped
        print("ok")
    """)
    assert said == "ok"


@linux_only
@pytest.mark.parametrize("sigchld", ["default", "ignored"])
def test_a_failing_child_gives_none_and_leaves_no_process(sigchld):
    """With SIGCHLD ignored too (children reaped by the system): a value still arrives."""
    said, err = prints(f"""
        import os, signal
        from hairc.beside import run_beside
        if {sigchld == "ignored"}:
            signal.signal(signal.SIGCHLD, signal.SIG_IGN)
        assert run_beside(lambda: {{"style": 3}}, lambda: None) == {{"style": 3}}
        def boom():
            raise RuntimeError("in the child")
        assert run_beside(boom, lambda: None) is None
        assert run_beside(lambda: os._exit(7), lambda: None) is None  # sent nothing
        assert run_beside(lambda: lambda: 0, lambda: None) is None  # cannot be pickled
    """, reaped=True)  # fmt: skip
    assert said == "no child left"
    assert "in the child" not in err  # the child says nothing


@linux_only
def test_meanwhile_raising_kills_the_child():
    said, _ = prints("""
        import os, time
        from hairc.beside import run_beside
        def slow():
            time.sleep(30)
            return 1
        def fail():
            raise KeyError("meanwhile")
        t = time.perf_counter()
        try:
            run_beside(slow, fail)
        except KeyError:
            pass
        assert time.perf_counter() - t < 5
    """, reaped=True)  # fmt: skip
    assert said == "no child left"


CLI = """
    import sys
    import hairc.beside as b
    b.ENABLED = sys.argv[1] == "fork"
    seen = []
    run = b.run_beside
    b.run_beside = lambda work, meanwhile: seen.append(b.can_fork()) or run(work, meanwhile)
    from hairc.cli import main
    code = main(sys.argv[2:])
    sys.stderr.write(f"forked={seen}\\n")
    sys.exit(code)
"""


@linux_only
def test_build_forked_and_serial_write_the_same_bytes(tmp_path):
    outs = {}
    for mode in ("fork", "serial"):
        out = tmp_path / f"{mode}.hair"
        done = python(CLI, mode, "build", "stdlib:braid", "--hairs", "300", "-q", "-o", str(out))
        assert done.returncode == 0, done.stderr
        assert f"forked=[{mode == 'fork'}]" in done.stderr
        outs[mode] = out.read_bytes()
    assert outs["fork"] == outs["serial"]


@linux_only
def test_a_script_error_reads_the_same_forked_and_serial(tmp_path):
    script = tmp_path / "bad.hair"
    script.write_text("style s {\n  lenght = 30cm\n}\n", encoding="utf-8")
    results = {}
    for mode in ("fork", "serial"):
        done = python(CLI, mode, "build", str(script), "-o", str(tmp_path / "x.hair"))
        assert f"forked=[{mode == 'fork'}]" in done.stderr
        results[mode] = (done.returncode, done.stderr.replace(f"forked=[{mode == 'fork'}]", ""))
    assert results["fork"] == results["serial"]
    code, err = results["fork"]
    assert code == 1 and "bad.hair:2:" in err and "^" in err
    assert not (tmp_path / "x.hair").exists()
    bad_set = {}
    for mode in ("fork", "serial"):
        done = python(CLI, mode, "build", "stdlib:braid", "--set", "nosuch=1", "-o",
                      str(tmp_path / "y.hair"))  # fmt: skip
        bad_set[mode] = (done.returncode, done.stderr.replace(f"forked=[{mode == 'fork'}]", ""))
    assert bad_set["fork"] == bad_set["serial"] and bad_set["fork"][0] == 2


def test_the_modules_imported_beside_the_compile_exist():
    """The commands' preload lists name modules that import (a preload skips one that fails,
    so a misspelt name would only make the commands slower, silently)."""
    import importlib

    from hairc import cli

    for name in {*cli.GROW_MODULES, *cli.RENDER_MODULES}:
        importlib.import_module(name)
