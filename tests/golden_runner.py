"""Golden tests as data: `tests/golden/<case>.hair` beside `<case>.ir.json` (it compiles, and
`hairc ir` prints exactly that) or `<case>.stderr` (it fails with exit 1 and exactly these
diagnostics). A first line `// args: ...` gives extra command-line arguments. The runner works
in the golden folder, so paths in the output are relative and stable across machines."""

from __future__ import annotations

import contextlib
import io
import os
import shlex
from dataclasses import dataclass
from pathlib import Path

from hairc.cli import main

GOLDEN = Path(__file__).resolve().parent / "golden"


@dataclass(frozen=True)
class Outcome:
    code: int
    stdout: str
    stderr: str

    @property
    def expected_path_suffix(self) -> str:
        return ".ir.json" if self.code == 0 else ".stderr"

    @property
    def text(self) -> str:
        return self.stdout if self.code == 0 else self.stderr


def cases(folder: Path = GOLDEN) -> list[Path]:
    return sorted(folder.glob("*.hair"))


def case_args(case: Path) -> list[str]:
    first = case.read_text(encoding="utf-8").splitlines()[:1]
    if first and first[0].startswith("// args:"):
        return shlex.split(first[0][len("// args:") :])
    return []


def run_case(case: Path) -> Outcome:
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(case.parent)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["ir", case.name, *case_args(case)])
    finally:
        os.chdir(cwd)
    return Outcome(code, out.getvalue(), err.getvalue())


def expectation(case: Path) -> tuple[Path, str] | None:
    for suffix in (".ir.json", ".stderr"):
        p = case.with_suffix(suffix)
        if p.exists():
            return p, p.read_text(encoding="utf-8")
    return None


def update_case(case: Path) -> bool:
    """Rewrite the case's expectation from the compiler; True when something changed."""
    outcome = run_case(case)
    target = case.with_suffix(outcome.expected_path_suffix)
    other = case.with_suffix(".stderr" if outcome.code == 0 else ".ir.json")
    changed = other.exists()
    if changed:
        other.unlink()
    if not target.exists() or target.read_text(encoding="utf-8") != outcome.text:
        target.write_text(outcome.text, encoding="utf-8")
        changed = True
    return changed
