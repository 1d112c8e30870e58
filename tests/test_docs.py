"""The docs that cannot drift: the reference tables and the error codes' page are generated from
the registries, and the passes use the codes' constants, never their literal strings."""

from __future__ import annotations

import re
from pathlib import Path

from hairc import codes, reference

SRC = Path(__file__).resolve().parents[1] / "src" / "hairc"


def test_generated_docs_are_current() -> None:
    """GIVEN the registries WHEN the reference tables and docs/ERRORS.md are generated THEN the
    files in docs/ hold exactly that (`make docs` rewrites them)."""
    stale = [
        str(path) for path, text in reference.outputs().items()
        if not path.exists() or path.read_text(encoding="utf-8") != text
    ]  # fmt: skip
    assert not stale, f"stale generated docs, run `make docs`: {stale}"


def test_a_stale_block_is_rewritten() -> None:
    """GIVEN a doc whose generated block is out of date WHEN rendered THEN the block holds the
    registry's table again and the text around it is kept."""
    text = "intro\n<!-- generated: formats -->\nold\n<!-- end: formats -->\noutro\n"
    out = reference.rendered(text)
    assert out.startswith("intro\n") and out.endswith("outro\n")
    assert "old" not in out and "| `tfx` | .tfx |" in out


def test_every_code_is_documented() -> None:
    """GIVEN the table of codes WHEN docs/ERRORS.md is read THEN each has its heading and its
    explanation, and each has a unique name and a title."""
    page = (reference.DOCS / "ERRORS.md").read_text(encoding="utf-8")
    names = [c.name for c in codes.CODES.values()]
    assert len(set(names)) == len(names)
    for code in codes.CODES.values():
        assert f"## {code}\n" in page
        assert code.title and len(code.explanation) > 20
        assert getattr(codes, code.name) is code


def test_no_code_is_written_as_a_literal() -> None:
    """GIVEN every source file but the table WHEN searched for a quoted code ("E0201") THEN
    none is found: the passes name codes by their constants."""
    found = []
    for path in SRC.rglob("*.py"):
        if path.name == "codes.py":
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if re.search(r"[\"']E\d{4}[\"']", line):
                found.append(f"{path.relative_to(SRC)}:{n}: {line.strip()}")
    assert not found, "\n".join(found)


def test_every_hair_example_in_the_docs_compiles(tmp_path) -> None:
    """GIVEN every ```hair block of the docs and the README WHEN compiled THEN it has no
    error (the examples cannot drift from the language)."""
    import re

    from hairc.compiler.pipeline import compile_target

    blocks = []
    for path in [reference.DOCS.parent / "README.md", *sorted(reference.DOCS.glob("*.md"))]:
        text = path.read_text(encoding="utf-8")
        blocks += [(path.name, b) for b in re.findall(r"```hair\n(.*?)```", text, re.S)]
    assert len(blocks) >= 2
    (tmp_path / "common.hair").write_text("let parting = 12deg\n")  # what an example imports
    for name, block in blocks:
        script = tmp_path / "example.hair"
        script.write_text(block, encoding="utf-8")
        result = compile_target(str(script), all_styles=True)
        assert not result.diagnostics, (name, [d.message for d in result.diagnostics])
        assert result.styles, name


def test_every_primitive_has_its_picture(tmp_path) -> None:
    """GIVEN the registry of primitives WHEN tools/primitive_figures.py is checked THEN every
    kind has an example script and a picture, LANGUAGE.md shows them all, and a picture
    drawn again from its script is byte-identical to the committed one."""
    import importlib.util
    import os

    from hairc import ir
    from hairc.cli import main

    tool = reference.DOCS.parent / "tools" / "primitive_figures.py"
    spec = importlib.util.spec_from_file_location("primitive_figures", tool)
    assert spec is not None and spec.loader is not None
    figures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figures)
    assert figures.main(["--check"]) == 0
    page = (reference.DOCS / "LANGUAGE.md").read_text(encoding="utf-8")
    assert (reference.DOCS.parent / figures.GRID_IMAGE).is_file()
    assert "images/scalp-grid.png" in page
    for cls in ir.PRIMITIVES:
        assert (reference.DOCS / "images" / "primitives" / f"{cls.kind}.png").is_file()
        assert f"images/primitives/{cls.kind}.png" in page
    again = tmp_path / "again.png"
    here = os.getcwd()
    os.chdir(reference.DOCS.parent)
    try:
        assert main(figures.argv("plait", str(again))) == 0
    finally:
        os.chdir(here)
    committed = reference.DOCS / "images" / "primitives" / "plait.png"
    assert again.read_bytes() == committed.read_bytes()
