"""`hairc snapshot FILE...` / `--check`: golden tests of a user's own styles, run as a user
runs them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from hairc.author.snapshot import compare_stats

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(REPO / "src"))

SHARED = "let pull = 1.5\nlet len = 12cm\n"


def _style(name: str, shared: bool) -> str:
    length = "shared.len" if shared else "15cm"
    strength = "shared.pull" if shared else "1"
    head = 'import "shared.hair" as shared\n' if shared else ""
    return f"""{head}style {name} {{
    hairs = 200
    length = {length}
    field pull = gather(radius: 1cm, strength: {strength}, transform: translate((0, 5cm, -11cm)))
}}
"""


def hairc(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hairc.cli", *args], cwd=cwd, capture_output=True, text=True,
        env=ENV,
    )  # fmt: skip


def _report(out: str) -> dict[str, list[str]]:
    """`--check`'s report: each file's status line and the lines under it."""
    files: dict[str, list[str]] = {}
    current = None
    for line in out.splitlines():
        if line.startswith("  ") and current:
            files[current].append(line.strip())
        elif ": " in line and line.split(": ")[0].endswith(".hair"):
            current = line.split(": ")[0]
            files[current] = [line.split(": ", 1)[1]]
    return files


def test_a_shared_import_moves_every_style_that_imports_it(tmp_path):
    """GIVEN three styles, two of which import one shared file, snapshotted
    WHEN the snapshots are checked unchanged, then after the shared file's length changes
    THEN the first check passes (exit 0); the second fails (exit 1) and reports the two
    importing styles as moved, each with the IR change (length 12 cm -> 10 cm) and the
    statistics that moved, and the third as ok; the snapshot files are beside the styles."""
    (tmp_path / "shared.hair").write_text(SHARED)
    for name, shared in (("a", True), ("b", True), ("c", False)):
        (tmp_path / f"{name}.hair").write_text(_style(name, shared))
    files = ["a.hair", "b.hair", "c.hair"]
    done = hairc("snapshot", *files, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    snaps = tmp_path / "__snapshots__"
    for name in "abc":
        assert (snaps / f"{name}.ir.json").is_file() and (snaps / f"{name}.png").is_file()
        stats = json.loads((snaps / f"{name}.stats.json").read_text())
        assert stats["strands"] == 200
    assert json.loads((snaps / "a.stats.json").read_text())["length"]["p50"] == 0.12  # 1 um

    ok = hairc("snapshot", "--check", *files, cwd=tmp_path)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert ok.stdout.splitlines()[-1] == "3 of 3 snapshots match"

    (tmp_path / "shared.hair").write_text(SHARED.replace("12cm", "10cm"))
    moved = hairc("snapshot", "--check", *files, cwd=tmp_path)
    assert moved.returncode == 1
    report = _report(moved.stdout)
    assert report["c.hair"] == ["ok"]
    for name in ("a.hair", "b.hair"):
        assert report[name][0] == "moved"
        assert "IR: length: 12 cm -> 10 cm" in report[name]
        assert any(ln.startswith("statistics: length p5 12 cm -> 10 cm") for ln in report[name])
        assert (snaps / f"{name[0]}.new.png").is_file()
    assert not (snaps / "c.new.png").exists()
    assert "1 of 3 snapshots match; 2 moved or missing" in moved.stdout

    # accepting the new state makes the check pass again
    assert hairc("snapshot", "a.hair", "b.hair", cwd=tmp_path).returncode == 0
    assert hairc("snapshot", "--check", *files, cwd=tmp_path).returncode == 0
    assert not (snaps / "a.new.png").exists()


def test_missing_snapshots_errors_and_arguments(tmp_path):
    """GIVEN a style never snapshotted, a style with an error and a bad argument
    THEN --check fails for the first (exit 1, saying how to write one), reports the error at
    file:line:col (exit 1), and refuses the command line (exit 2), with no traceback."""
    (tmp_path / "new.hair").write_text(_style("n", False))
    missing = hairc("snapshot", "--check", "new.hair", cwd=tmp_path)
    assert missing.returncode == 1
    assert "no snapshot" in missing.stdout and "hairc snapshot FILE" in missing.stdout
    (tmp_path / "bad.hair").write_text("style x {\n    hairs = 2cm\n}\n")
    bad = hairc("snapshot", "bad.hair", cwd=tmp_path)
    assert bad.returncode == 1 and "bad.hair:2:" in bad.stderr and "error" in bad.stderr
    usage = hairc("snapshot", "--tolerance", "2", "new.hair", cwd=tmp_path)
    assert usage.returncode == 2
    assert hairc("snapshot", "stdlib:bob", cwd=tmp_path).returncode == 2
    for d in (missing, bad, usage):
        assert "Traceback" not in d.stderr


def test_statistics_pass_within_the_tolerance_only():
    """GIVEN stored statistics
    THEN a 1% change of a length quantile passes at the 2% tolerance and a 5% one fails,
    naming the quantile with both values; a change of the strand count always fails."""
    old = {"strands": 100, "vertices": 1000, "length": {"p50": 0.2}, "curliness": {"p50": 1.5}}
    small = {**old, "length": {"p50": 0.202}}
    assert compare_stats(old, small, 0.02) == []
    large = {**old, "length": {"p50": 0.21}}
    assert compare_stats(old, large, 0.02) == ["statistics: length p50 20 cm -> 21 cm (+5.0%)"]
    assert compare_stats(old, {**old, "strands": 99}, 0.5) == ["statistics: strands 100 -> 99"]
    curlier = {**old, "curliness": {"p50": 1.8}}
    assert compare_stats(old, curlier, 0.02) == ["statistics: curliness p50 1.5 -> 1.8 (+20.0%)"]
