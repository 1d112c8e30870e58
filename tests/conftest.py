"""Shared test options (`pytest --update-goldens` rewrites the golden expectations) and the
third-party test data of ../shared/testdata, which tests reach through `third_party(...)`: a clone
with nothing beside it still passes, those tests skipping with what is missing."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
TESTDATA = SHARED / "testdata"


def third_party(*parts: str) -> Path:
    """A file of the third-party test data beside the clone (../shared/testdata); skips the
    calling test, saying what is missing, when it is not there (CI has it)."""
    path = TESTDATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(
            f"needs the third-party test data {'/'.join(('shared', 'testdata') + parts)} "
            f"beside this clone (absent here: {path})"
        )
    return path


RUBY = ("heads", "tressfx_ruby_head.obj")
PONYTAIL_SIDE = ("strands", "tressfx3_ponytail", "side.tfx")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-goldens",
        action="store_true",
        default=False,
        help="rewrite tests/golden/*.ir.json and *.stderr from the current compiler",
    )


@pytest.fixture
def update_goldens(request: pytest.FixtureRequest) -> bool:
    return bool(request.config.getoption("--update-goldens"))
