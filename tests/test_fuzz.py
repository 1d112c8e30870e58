"""A seeded sample of the fuzz campaign (bench/fuzz.py; its full figures are in
docs/RELIABILITY.md): generated scripts and mutations of every real script through check, fmt
and ir, and a few builds; no traceback, no hang, every exit code in the contract."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import fuzz  # noqa: E402


def test_a_seeded_fuzz_sample_finds_no_traceback_hang_or_stray_exit_code():
    """GIVEN 150 generated scripts, 2 mutations of each of the project's scripts and 3 builds
    of mutated scripts that compile WHEN each runs through the CLI in-process with a time limit
    THEN none raises, hangs or exits outside the contract (check/fmt/ir: 0 or 1; build: 0,
    1 or 3)."""
    counts, failures = fuzz.campaign(generated=150, mutations=2, builds=3, seed=7, workers=1)
    assert not failures, "\n\n".join(failures[:3])
    runs = sum(v for (c, o), v in counts.items() if o == "ok")
    assert runs >= 3 * (150 + 2 * len(fuzz.real_scripts())) + 3
    assert counts["build", "ok"] == 3
