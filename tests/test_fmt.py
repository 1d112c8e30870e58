"""hairc fmt: canonical, idempotent, comment-preserving, IR-preserving."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from golden_runner import GOLDEN, cases
from hairc.cli import main
from hairc.compiler.fmt import format_source
from hairc.compiler.pipeline import compile_target
from hairc.compiler.resolve import stdlib_folder, stdlib_names
from hairc.ir import to_json

STDLIB = [stdlib_folder() / f"{n}.hair" for n in stdlib_names()]
SCRIPTS = [c for c in cases() if c.stem.startswith("ok_")] + STDLIB


def _ir(path: Path, text: str) -> str:
    cwd = os.getcwd()
    os.chdir(path.parent)
    try:
        result = compile_target(path.name, text=text)
    finally:
        os.chdir(cwd)
    assert result.ok, result.diagnostics
    return to_json(result.style)


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_fmt_is_idempotent_and_keeps_the_ir(script: Path) -> None:
    """GIVEN a valid script WHEN it is formatted twice THEN the second pass changes nothing,
    every comment survives, and the formatted script compiles to the same IR."""
    text = script.read_text(encoding="utf-8")
    once, _ = format_source(text, script.name)
    assert once is not None
    twice, _ = format_source(once, script.name)
    assert twice == once
    comments = re.findall(r"//[^\n]*|/\*.*?\*/", text, re.S)
    for c in comments:
        assert c.strip() in once
    assert _ir(script, once) == _ir(script, text)


def test_stdlib_styles_are_formatted() -> None:
    """GIVEN the standard library WHEN fmt --check runs on it THEN nothing would change."""
    assert main(["fmt", "--check", *map(str, STDLIB)]) == 0


def test_fmt_layout() -> None:
    """GIVEN a cramped script WHEN formatted THEN it has one statement per line, 4-space
    indentation, spaced operators, and a long call broken one argument per line."""
    text = (
        "style s{hairs=2*3 render{camera=front}"
        " field f=uniform_field(direction:(0,-1,0),strength:0.5,"
        "falloff:smooth(s0:1,s1:0,r0:5cm,r1:10cm),transform:translate((0,1cm,0)))}"
    )
    out, _ = format_source(text)
    assert out == (
        "style s {\n"
        "    hairs = 2 * 3\n"
        "    render {\n"
        "        camera = front\n"
        "    }\n"
        "    field f = uniform_field(\n"
        "        direction: (0, -1, 0),\n"
        "        strength: 0.5,\n"
        "        falloff: smooth(s0: 1, s1: 0, r0: 5cm, r1: 10cm),\n"
        "        transform: translate((0, 1cm, 0)),\n"
        "    )\n"
        "}\n"
    )


def test_fmt_check_and_rewrite(tmp_path: Path) -> None:
    """GIVEN an unformatted file WHEN `fmt --check` runs THEN it exits 1 and leaves the file;
    WHEN `fmt` runs THEN the file is rewritten and a second --check exits 0."""
    f = tmp_path / "a.hair"
    f.write_text("style a {hairs=1}\n")
    assert main(["fmt", "--check", str(f)]) == 1
    assert f.read_text() == "style a {hairs=1}\n"
    assert main(["fmt", str(f)]) == 0
    assert f.read_text() == "style a {\n    hairs = 1\n}\n"
    assert main(["fmt", "--check", str(f)]) == 0


def test_fmt_reports_syntax_errors(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """GIVEN a file with a syntax error WHEN fmt runs THEN it exits 1 with a diagnostic and
    does not touch the file."""
    f = tmp_path / "bad.hair"
    f.write_text("style a {\n")
    assert main(["fmt", str(f)]) == 1
    assert "[E0104]" in capsys.readouterr().err
    assert f.read_text() == "style a {\n"


def test_golden_folder_exists() -> None:
    """GIVEN the repository THEN the golden cases are where the runner looks."""
    assert GOLDEN.is_dir()
