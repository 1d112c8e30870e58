"""Golden tests as data: `tests/golden/<case>.hair` beside `<case>.ir.json` (it compiles, and
`hairc ir` prints exactly that) or `<case>.stderr` (it fails with exit 1, 2 for a wrong
command line, 3 for the runtime, and exactly these diagnostics). A first line `// args: ...`
gives extra command-line arguments; a first line `// run: COMMAND ...` runs that command
instead of `hairc ir` (`{case}` is the case's file name, `{tmp}` a fresh empty folder, shown
as `<tmp>`), for the errors of IR files and of the runtime. The runner works in the golden
folder, so paths in diagnostics are relative; the IR holds absolute paths, and the runner
writes the case's folder in them as `<golden>`, so expectations are the same on every
machine."""

from __future__ import annotations

import contextlib
import io
import os
import shlex
import tempfile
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


def case_command(case: Path, tmp: str) -> list[str]:
    """The command line a case runs: `// run: ...`, else `ir CASE ARGS`."""
    first = case.read_text(encoding="utf-8").splitlines()[:1]
    if first and first[0].startswith("// run:"):
        text = first[0][len("// run:") :].replace("{case}", case.name).replace("{tmp}", tmp)
        return shlex.split(text)
    return ["ir", case.name, *case_args(case)]


def run_case(case: Path) -> Outcome:
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(case.parent)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(case_command(case, tmp))
        finally:
            os.chdir(cwd)
    folder = str(case.parent.resolve())
    shown = [(folder, "<golden>"), (tmp, "<tmp>")]
    stdout, stderr = out.getvalue(), err.getvalue()
    for real, placeholder in shown:
        stdout, stderr = stdout.replace(real, placeholder), stderr.replace(real, placeholder)
    return Outcome(code, stdout, stderr)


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
