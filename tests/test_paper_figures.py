"""The paper's figures (examples/paper/, docs/PAPER.md, `make figures`): one table,
tools/paper_figures.py's PANELS, drives the scripts, the images and the docs; these tests hold
the three to it and check that the scripts show what the captions say."""

from __future__ import annotations

import importlib.util
import math
import re
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import SHARED
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.runtime.pipeline import grow

REPO = Path(__file__).resolve().parents[1]


def _load_tool():
    spec = importlib.util.spec_from_file_location(
        "paper_figures", REPO / "tools" / "paper_figures.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


figures = _load_tool()
PANELS = figures.PANELS
FOLDER = REPO / figures.SCRIPTS
SCRIPTS = sorted(FOLDER.glob("*.hair"))
IMAGE_REF = re.compile(r'<img src="images/paper/([A-Za-z0-9_]+)\.png"')  # the pictures shown


def _grow(script: str, hairs: int):
    result = compile_target(str(FOLDER / script), settings=[f"hairs={hairs}"])
    assert result.ok, result.diagnostics
    return grow(result.style)


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is no PNG"
    return struct.unpack(">II", data[16:24])


# ---------------------------------------------------------------- the table and the folder
def test_every_script_is_a_panel_or_a_module() -> None:
    """GIVEN examples/paper/ and the table WHEN compared THEN every script there is a panel's
    script or a listed module, every panel's script exists and is named after its image, and
    the table has Figs. 1(a-b), 3(a-d), 4(a-d) and 5(a-d), each once."""
    on_disk = {p.name for p in SCRIPTS}
    drawn = {p.script for p in PANELS}
    assert on_disk == drawn | set(figures.MODULES)
    assert not drawn & set(figures.MODULES)
    for p in PANELS:
        assert p.script == f"{p.name}.hair"
        assert p.name.startswith(f"fig{p.figure}{p.letter}_")
    labels = [(p.figure, p.letter) for p in PANELS]
    expected = [(1, c) for c in "ab"] + [(f, c) for f in (3, 4, 5) for c in "abcd"]
    assert sorted(labels) == expected
    assert set(figures.CAPTIONS) == {1, 3, 4, 5}


def test_every_script_checks_and_is_formatted() -> None:
    """GIVEN every script in examples/paper/ WHEN `hairc check` and `hairc fmt --check` run
    THEN both exit 0: no errors, and the canonical layout."""
    paths = [str(p) for p in SCRIPTS]
    assert main(["check", *paths]) == 0
    assert main(["fmt", "--check", *paths]) == 0


def test_every_caption_is_the_papers() -> None:
    """GIVEN the paper WHEN each figure's caption in the table is looked up in it THEN it is
    there verbatim, and each panel's caption is a part of its figure's."""
    paper = SHARED / "paper" / "yu2001-modeling-realistic-virtual-hairstyles.md"
    if not paper.is_file():
        pytest.skip(f"needs the paper beside this clone (absent here: {paper})")
    text = " ".join(paper.read_text(encoding="utf-8").split())
    for number, caption in figures.CAPTIONS.items():
        assert f"Figure {number}. {caption}" in text
    for p in PANELS:
        assert p.caption in figures.CAPTIONS[p.figure], p.label


# ---------------------------------------------------------------- builds
@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_every_script_builds_at_a_small_hair_count(script: Path) -> None:
    """GIVEN a script of examples/paper/ WHEN grown with 40 hairs THEN it yields 40 strands of
    at least two finite vertices each, rooted where the style's head is."""
    groom = _grow(script.name, 40)
    strands = groom.strands
    assert strands.count == 40
    assert np.all(strands.counts >= 2)
    assert np.isfinite(strands.points).all()
    roots = strands.points[strands.offsets[:-1]]
    lo, hi = groom.head.vertices.min(axis=0), groom.head.vertices.max(axis=0)
    assert np.all((roots >= lo - 1e-4) & (roots <= hi + 1e-4))


# ---------------------------------------------------------------- what the pictures show
def test_fig1a_hairs_are_radial_field_lines() -> None:
    """GIVEN Fig. 1(a), a positive point charge at the centre of the sphere the hair grows on
    WHEN grown THEN every vertex lies on the ray from the charge through its root, and its
    distance from the charge grows along the strand: field lines of a point charge."""
    strands = _grow("fig1a_point_charge.hair", 60).strands
    for i in range(strands.count):
        s = strands.strand(i).astype(np.float64)
        ray = s[0] / np.linalg.norm(s[0])
        r = np.linalg.norm(s, axis=1)
        assert np.all(s @ ray > 0.9999 * r)
        assert np.all(np.diff(r) > 0)
        assert abs(s[0, 1]) < 0.05 * r[0]  # rooted in the band round the equator


def test_fig1b_field_lines_end_at_the_negative_charge() -> None:
    """GIVEN Fig. 1(b), hair rooted on the positive charge's sphere and a negative charge 8 cm
    to its right WHEN grown THEN every line that leaves at less than about 145 degrees from
    the direction of the negative charge ends at it, and those that leave backwards first
    swing out away from it: the field lines of a dipole."""
    strands = _grow("fig1b_two_charges.hair", 60).strands
    negative = np.array([0.04, 0.0, 0.0])
    ended = 0
    for i in range(strands.count):
        s = strands.strand(i).astype(np.float64)
        d = np.linalg.norm(s - negative, axis=1)
        leaving = (s[1] - s[0]) / np.linalg.norm(s[1] - s[0])
        if leaving[0] > -0.8:
            assert d[-1] < 0.002
            ended += 1
        if leaving[0] < -0.5:
            assert d.max() > d[0] + 0.05
    assert ended > strands.count // 2


def test_fig3b_hair_winds_round_the_roller() -> None:
    """GIVEN Fig. 3(b), a linear current across the back of the head (its axis along x
    through (0, 0, -12.5 cm)) WHEN grown THEN some strands turn a full circle and more about
    the axis: the hair is wrapped round the roller."""
    strands = _grow("fig3b_roller.hair", 400).strands
    wound = 0
    for i in range(strands.count):
        s = strands.strand(i).astype(np.float64)
        angle = np.unwrap(np.arctan2(s[:, 1], s[:, 2] + 0.125))
        if abs(angle[-1] - angle[0]) > 2 * math.pi:
            wound += 1
    assert wound >= 5


# ---------------------------------------------------------------- docs/PAPER.md and make
def test_paper_md_is_written_from_the_table() -> None:
    """GIVEN docs/PAPER.md and examples/paper/charge.obj WHEN compared with what
    tools/paper_figures.py writes THEN both are current (`--check` exits 0)."""
    for path, text in figures.written_files().items():
        assert (REPO / path).read_text(encoding="utf-8") == text, f"{path} is stale"
    assert figures.main(["--check"]) == 0


def test_paper_md_shows_every_panel_with_its_caption_and_command() -> None:
    """GIVEN docs/PAPER.md WHEN its image references are collected THEN they are exactly the
    panels' images, each once, each committed beside it, and each panel's caption and command
    are there; the README links the page."""
    doc = (REPO / figures.DOC).read_text(encoding="utf-8")
    referenced = IMAGE_REF.findall(doc)
    assert sorted(referenced) == sorted(p.name for p in PANELS)
    for p in PANELS:
        assert (REPO / p.image).is_file(), f"{p.image} is not committed: run make figures"
        assert p.caption in doc
        assert f"`{p.shell}`" in doc
    assert "docs/PAPER.md" in (REPO / "README.md").read_text(encoding="utf-8")


def test_make_figures_writes_every_image_the_docs_show(tmp_path: Path) -> None:
    """GIVEN the Makefile's `figures` target WHEN read THEN it runs tools/paper_figures.py;
    WHEN the tool's renderer runs every panel small into a folder THEN it writes exactly the
    images docs/PAPER.md references, the renders as PNGs of the size asked for (a `viz`
    figure lays out its panels and legends from a panel height of at least 160 pixels), and
    a second run of a panel gives the same bytes."""
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    target = re.search(r"^figures:.*\n((?:\t.*\n)+)", makefile, re.M)
    assert target is not None and "tools/paper_figures.py" in target.group(1)
    small = ("hairs=40", "render.size=(48, 40)")
    written = figures.render(PANELS, tmp_path, small, verbose=False)
    doc = (REPO / figures.DOC).read_text(encoding="utf-8")
    assert sorted(p.stem for p in written) == sorted(IMAGE_REF.findall(doc))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)
    for panel, path in zip(PANELS, written, strict=True):
        width, height = _png_size(path)
        if panel.command == ("render",):
            assert (width, height) == (48, 40), panel.label
        else:
            assert height >= 160 and width >= height, panel.label
    again = figures.render(PANELS[:1], tmp_path / "again", small, verbose=False)
    assert again[0].read_bytes() == written[0].read_bytes()
