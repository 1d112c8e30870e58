"""The golden cases of tests/golden (see golden_runner.py)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from golden_runner import GOLDEN, cases, expectation, run_case, update_case
from hairc.codes import CODES

CASES = cases()


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_golden_case(case: Path, update_goldens: bool) -> None:
    """GIVEN a golden script WHEN `hairc ir` runs on it THEN its exit code and output equal the
    stored expectation (an IR for ok_* cases, diagnostics for err_* cases)."""
    if update_goldens:
        update_case(case)
    expected = expectation(case)
    assert expected is not None, f"no expectation for {case.name}: run pytest --update-goldens"
    path, text = expected
    outcome = run_case(case)
    assert outcome.code in (0, 1, 2, 3), outcome.stderr
    assert path.suffix == (".json" if outcome.code == 0 else ".stderr"), outcome.text
    assert outcome.text == text
    if case.stem.startswith("ok_"):
        assert outcome.code == 0
    if case.stem.startswith("err_"):
        assert outcome.code in (1, 2, 3) and "Traceback" not in outcome.stderr


def test_there_are_enough_cases() -> None:
    """GIVEN the golden folder THEN it holds at least 40 cases, both successes and failures."""
    assert len(CASES) >= 40
    assert sum(c.stem.startswith("ok_") for c in CASES) >= 20
    assert sum(c.stem.startswith("err_") for c in CASES) >= 20


# Codes whose triggers are impractical as a golden file are covered by unit tests instead:
# E9004 (an optional extra missing) by test_mitsuba.py, which simulates the failed import.
UNIT_TESTED_CODES = {"E0202", "E0207", "E0209", "E9004"}


def test_every_error_code_has_a_golden_case() -> None:
    """GIVEN the table of stable error codes WHEN the golden .stderr files are read THEN every
    code appears in at least one of them (or in a named unit test), and no golden uses a code
    missing from the table."""
    seen: set[str] = set()
    for p in GOLDEN.glob("*.stderr"):
        seen |= set(re.findall(r"\[(E\d{4})\]", p.read_text(encoding="utf-8")))
    assert seen <= set(CODES), seen - set(CODES)
    missing = set(CODES) - seen - UNIT_TESTED_CODES
    assert not missing, f"codes without a golden case: {sorted(missing)}"


def test_updater_rewrites_a_wrong_expectation(tmp_path: Path) -> None:
    """GIVEN a copy of a golden case whose expectation is wrong, and one whose expectation is
    stale in kind (an .ir.json for a failing script) WHEN the updater runs THEN it rewrites the
    first to the compiler's output, replaces the second with a .stderr, and leaves a correct
    expectation untouched."""
    for name in ("ok_minimal", "err_unit_mismatch", "ok_units"):
        shutil.copy(GOLDEN / f"{name}.hair", tmp_path)
    (tmp_path / "ok_minimal.ir.json").write_text("{}\n")
    (tmp_path / "err_unit_mismatch.ir.json").write_text("{}\n")
    correct = (GOLDEN / "ok_units.ir.json").read_text()
    (tmp_path / "ok_units.ir.json").write_text(correct)

    assert update_case(tmp_path / "ok_minimal.hair")
    assert update_case(tmp_path / "err_unit_mismatch.hair")
    assert not update_case(tmp_path / "ok_units.hair")

    assert (tmp_path / "ok_minimal.ir.json").read_text() == (
        GOLDEN / "ok_minimal.ir.json"
    ).read_text()
    assert not (tmp_path / "err_unit_mismatch.ir.json").exists()
    assert "[E0301]" in (tmp_path / "err_unit_mismatch.stderr").read_text()
    assert (tmp_path / "ok_units.ir.json").read_text() == correct
