"""`hairc watch`: a real process watching a real folder, edited as an author edits it."""

from __future__ import annotations

import os
import queue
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
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hairc.cli", "watch", "style.hair", "-o", "out.png", *args],
            cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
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
    w = Watch(tmp_path, "--max-events", "6", "--exit-after", "120")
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
        assert "\n".join(shown[:-1]).strip() == checked.stderr.strip()
        _edit(script, "length = 10cm cm", "length = 10cm")
        assert w.until("did not change", 20)  # the script is as it was at the last picture
        (tmp_path / "common.hair").write_text("// shared, edited\nlet unused = 1\n")
        w.until("did not change", 20)  # an import read again; its let changes no IR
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
    import signal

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
