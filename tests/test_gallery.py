"""The standard library's gallery (tools/gallery.py, `make gallery`): the README's table, the
committed pictures, and the Fig. 6 section of docs/PAPER.md."""

from __future__ import annotations

import importlib.util
import re
import struct
import sys
from pathlib import Path

from hairc.cli import main

REPO = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


gallery = _load("gallery")


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is no PNG"
    return struct.unpack(">II", data[16:24])


def test_the_gallery_shows_every_stdlib_style_and_the_six_of_fig_6() -> None:
    """GIVEN the standard library and the README
    WHEN the gallery's entries are listed and the README's table is written again
    THEN there is one entry per stdlib style, Fig. 6(a) to (f) each exactly once and first,
    the README's table is current (tools/gallery.py --docs writes nothing new) and shows at
    least six pictures, and every picture it shows is committed, at the gallery's size."""
    entries = gallery.entries()
    stdlib = sorted(p.stem for p in gallery.STYLES_DIR.glob("*.hair"))
    assert sorted(e.name for e in entries) == stdlib
    panels = [e.panel for e in entries if e.panel is not None]
    assert panels == [f"6({c})" for c in "abcdef"]
    assert entries[: len(panels)] == tuple(e for e in entries if e.panel is not None)
    readme = (REPO / gallery.README).read_text(encoding="utf-8")
    assert gallery.updated_readme(readme) == readme, "run tools/gallery.py --docs"
    shown = re.findall(r'<img src="(docs/images/gallery/[a-z_]+\.png)"', readme)
    assert len(shown) >= 6 and sorted(shown) == sorted(e.image for e in entries)
    for image in shown:
        assert _png_size(REPO / image) == gallery.SIZE, f"{image}: run make gallery"
    styles = (REPO / gallery.STYLES_DOC).read_text(encoding="utf-8")
    assert styles == gallery.styles_page(), "run tools/gallery.py --docs"
    for name in gallery.NEWCOMER:  # each of the six newcomer styles whole, with its picture
        assert f"images/gallery/{name}.png" in styles and f"style {name} {{" in styles


def test_make_gallery_runs_the_tool_and_a_picture_reproduces(tmp_path: Path) -> None:
    """GIVEN the Makefile and one gallery entry
    WHEN the `gallery` target is read, and the entry's command is run twice at a preview's
    hair count
    THEN the target runs tools/gallery.py, and both runs write the same bytes, a PNG of the
    gallery's size."""
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    target = re.search(r"^gallery:.*\n((?:\t.*\n)+)", makefile, re.M)
    assert target is not None and "tools/gallery.py" in target.group(1)
    entry = next(e for e in gallery.entries() if e.name == "waves")
    outputs = []
    for k in range(2):
        image = tmp_path / f"{k}.png"
        assert main([*entry.argv(str(image)), "--hairs", "400"]) == 0
        outputs.append(image.read_bytes())
    assert outputs[0] == outputs[1]
    assert _png_size(tmp_path / "0.png") == gallery.SIZE


def test_the_paper_page_shows_fig_6_from_the_gallery() -> None:
    """GIVEN docs/PAPER.md WHEN read THEN its Figure 6 section shows the six Fig. 6 styles'
    gallery pictures in panel order, each with §6's words for its panel."""
    figures = _load("paper_figures")
    doc = (REPO / figures.DOC).read_text(encoding="utf-8")
    section = doc[doc.index("## Figure 6") :]
    picture = r'<img src="images/gallery/([a-z_]+)\.png" width="400" alt="Fig\. (6\([a-f]\))"'
    shown = re.findall(picture, section)
    assert [panel for _, panel in shown] == [f"6({c})" for c in "abcdef"]
    for name, panel in shown:
        assert figures.FIG6_TEXT[panel] in section
        assert f"stdlib:{name}" in section
