"""`hairc watch`: a real process watching a real folder, edited as an author edits it."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.runtime.pipeline import render_to_file

SCRIPT = """\
import "common.hair"
style w {
    seed = 3
    hairs = 300
    length = 10cm
    field gravity = uniform_field(direction: (0, -1, 0), strength: 0.6)
    curl = uniplanar(magnitude: 2mm, period: 4cm)
    render {
        size = (96, 96)
        supersample = 1
        hair_colour = #3b2417
    }
}
"""


class Watch:
    """`hairc watch` in a child process, its output lines read as they come."""

    def __init__(self, folder: Path, *args: str):
        env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
        # Ctrl-C as a terminal sends it: a process started in the background of a shell
        # without job control (`make test &`) has SIGINT ignored, its children too, and Python
        # then installs no KeyboardInterrupt for it
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hairc.cli", "watch", "style.hair", "-o", "out.png", *args],
            cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )  # fmt: skip
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def until(self, needle: str, timeout: float) -> list[str]:
        """The lines up to the first holding `needle` (fails after `timeout` seconds)."""
        got: list[str] = []
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            got.append(line)
            self.seen.append(line)
            if needle in line:
                return got
        raise AssertionError(f"no {needle!r} within {timeout} s; output: {self.seen}")

    def close(self) -> int:
        try:
            return self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            while not self.lines.empty():
                self.seen.append(self.lines.get())
            raise AssertionError(f"the watch did not end; its output: {self.seen}") from None
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


def test_watch_renders_again_on_each_save_running_only_what_changed(tmp_path):
    """GIVEN a script that imports another, watched by `hairc watch`
    WHEN the author saves a render setting, a curl setting, a field, then an error, then the
    fix, then the imported file
    THEN each save renders again, running only the render, the offsets and render, or the
    trace on; the error prints the diagnostics `hairc check` prints and the watch goes on; the
    last picture is byte for byte `hairc render`'s of the final script; the status is 0."""
    (tmp_path / "common.hair").write_text("// shared\n")
    script = tmp_path / "style.hair"
    script.write_text(SCRIPT)
    w = Watch(tmp_path, "--exit-after", "120")
    try:
        first = w.until("hairs in", 120)
        assert "ran: head, scalp, collision" in first[-1]
        w.until("watching 2 file(s)", 10)
        _edit(script, "#3b2417", "#a02020")
        assert w.until("hairs in", 20)[-1].endswith("ran: render")
        _edit(script, "magnitude: 2mm", "magnitude: 3mm")
        assert w.until("hairs in", 20)[-1].endswith("ran: offset+cluster, render")
        _edit(script, "strength: 0.6", "strength: 0.8")
        assert w.until("hairs in", 20)[-1].endswith("ran: trace, offset+cluster, render")
        _edit(script, "length = 10cm", "length = 10cm cm")
        shown = w.until("errors; the picture is left as it was", 20)
        checked = subprocess.run(
            [sys.executable, "-m", "hairc.cli", "check", "style.hair"], cwd=tmp_path,
            capture_output=True, text=True, env=dict(os.environ),
        )  # fmt: skip
        assert checked.returncode == 1
        assert checked.stderr.strip() in "\n".join(shown)
        _edit(script, "length = 10cm cm", "length = 10cm")
        assert w.until("did not change", 20)  # the script is as it was at the last picture
        (tmp_path / "common.hair").write_text("// shared, edited\nlet unused = 1\n")
        w.until("did not change", 20)  # an import read again; its let changes no IR
        w.proc.send_signal(signal.SIGINT)
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
    style = compile_target(str(script)).style
    render_to_file(style, str(tmp_path / "fresh.png"))
    assert (tmp_path / "out.png").read_bytes() == (tmp_path / "fresh.png").read_bytes()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".out.png")]  # no torn files


def test_an_editor_that_saves_by_renaming_is_seen(tmp_path):
    """GIVEN a watched script
    WHEN it is replaced by renaming a new file over it (as vim and many editors save)
    THEN the picture is rendered again."""
    (tmp_path / "common.hair").write_text("")
    script = tmp_path / "style.hair"
    script.write_text(SCRIPT)
    w = Watch(tmp_path, "--max-events", "1", "--exit-after", "120")
    try:
        w.until("watching", 120)
        before = (tmp_path / "out.png").stat().st_mtime_ns
        tmp = tmp_path / ".style.hair.swp"
        tmp.write_text(SCRIPT.replace("#3b2417", "#2050a0"))
        os.replace(tmp, script)
        assert w.until("hairs in", 20)[-1].endswith("ran: render")
        assert (tmp_path / "out.png").stat().st_mtime_ns != before
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()


@pytest.mark.parametrize(
    ("output", "code", "message"),
    [
        ("-", 2, "writes a binary file"),
        ("style.hair", 3, "cannot write a picture with extension '.hair'"),
        ("missing/out.png", 3, "does not exist"),
    ],
)
def test_a_wrong_output_stops_before_watching(tmp_path, capsys, monkeypatch, output, code, message):
    """GIVEN `hairc watch` with an output it cannot write (standard output, a script's name, a
    missing folder)
    WHEN it starts
    THEN it exits at once with the documented status and one line saying why, no traceback."""
    (tmp_path / "style.hair").write_text(SCRIPT.replace('import "common.hair"\n', ""))
    monkeypatch.chdir(tmp_path)
    assert main(["watch", "style.hair", "-o", output, "--exit-after", "5"]) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_an_output_that_is_an_input_is_refused(tmp_path, capsys, monkeypatch):
    """GIVEN a script whose head mesh is the file named as the watch's output
    WHEN `hairc watch` starts
    THEN it refuses with status 2 before writing anything."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "style.hair").write_text(
        'style s {\n    hairs = 10\n    head = mesh("out.obj")\n}\n'
    )
    assert main(["watch", "style.hair", "-o", "out.obj", "--exit-after", "5"]) in (2, 3)
    assert "Traceback" not in capsys.readouterr().err


def test_ctrl_c_stops_the_watch_cleanly(tmp_path):
    """GIVEN a running `hairc watch`
    WHEN it gets Ctrl-C (SIGINT)
    THEN it says it stopped and exits with the last build's status (0), without a traceback."""
    (tmp_path / "common.hair").write_text("")
    (tmp_path / "style.hair").write_text(SCRIPT)
    w = Watch(tmp_path, "--exit-after", "120")
    try:
        w.until("watching", 120)
        w.proc.send_signal(signal.SIGINT)
        w.until("stopped watching", 20)
        assert w.close() == 0
        assert not any("Traceback" in line for line in w.seen)
    finally:
        if w.proc.poll() is None:
            w.proc.kill()


def test_the_files_watched_are_the_script_its_imports_and_what_it_names(tmp_path, monkeypatch):
    """GIVEN a script that imports a module and names a head mesh
    WHEN the watch compiles it
    THEN it watches all three files (and the script alone while the script does not compile,
    with the files of the last good build kept)."""
    from hairc.author.watch import compile_script
    from hairc.cli import get_options

    monkeypatch.chdir(tmp_path)
    (tmp_path / "common.hair").write_text("// shared\n")
    (tmp_path / "head.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    script = tmp_path / "style.hair"
    script.write_text(
        'import "common.hair"\nstyle s {\n    head = mesh("head.obj")\n    length = 3cm\n}\n'
    )
    opts = get_options(["watch", "style.hair"])
    build = compile_script(opts, [], set())
    assert build.style is not None
    expected = {str(tmp_path / n) for n in ("style.hair", "common.hair", "head.obj")}
    assert build.inputs == expected
    script.write_text("style s {\n    length = \n}\n")
    broken = compile_script(opts, [], build.inputs)
    assert broken.style is None and broken.status == 1 and broken.inputs == expected


def test_a_saved_ir_is_watched_and_rendered_as_hairc_render_renders_it(tmp_path, monkeypatch):
    """GIVEN a style saved as IR (`hairc ir -o`)
    WHEN the watch builds it
    THEN the picture is `hairc render`'s of that IR, byte for byte; compile options are a
    command-line error for it (exit 2)."""
    from hairc.author.watch import Session
    from hairc.cli import get_options

    monkeypatch.chdir(tmp_path)
    (tmp_path / "style.hair").write_text(SCRIPT.replace('import "common.hair"\n', ""))
    assert main(["ir", "style.hair", "-o", "style.ir.json"]) == 0
    session = Session(get_options(["watch", "style.ir.json", "-o", "w.png"]))
    build = session.build()
    assert build.status == 0 and str(tmp_path / "style.ir.json") in build.inputs
    assert main(["render", "style.ir.json", "-o", "r.png"]) == 0
    assert (tmp_path / "w.png").read_bytes() == (tmp_path / "r.png").read_bytes()
    assert main(["watch", "style.ir.json", "--hairs", "10", "--exit-after", "1"]) == 2


def test_a_mesh_that_cannot_be_read_is_reported_as_check_reports_it(tmp_path, monkeypatch, capsys):
    """GIVEN a script naming a head mesh whose contents are not a mesh
    WHEN the watch builds it
    THEN it prints the diagnostic `hairc check` prints, at the string naming the file, writes
    no picture, and its status is 1 (a script's input error)."""
    from hairc.author.watch import Session
    from hairc.cli import get_options

    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.obj").write_text("this is not a mesh\n")
    (tmp_path / "style.hair").write_text('style s {\n    head = mesh("bad.obj")\n}\n')
    assert main(["check", "style.hair"]) == 1
    checked = capsys.readouterr().err
    assert "bad.obj" in checked
    build = Session(get_options(["watch", "style.hair", "-o", "w.png"])).build()
    assert build.status == 1 and not (tmp_path / "w.png").exists()
    assert capsys.readouterr().err == checked
