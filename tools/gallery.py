"""The standard library's gallery: every stdlib style rendered as shipped (its own hair count,
the three-quarter view) into docs/images/gallery/, and the README's gallery table.

    .venv/bin/python tools/gallery.py              # render every style, write the README table
    .venv/bin/python tools/gallery.py waves bob    # only these styles (and the table)
    .venv/bin/python tools/gallery.py --docs       # only the README table and docs/STYLES.md
    .venv/bin/python tools/gallery.py --check      # exit 1 when the README table is stale

`make gallery` runs the first. The list of styles is the standard library itself (every
src/hairc/stdlib_styles/*.hair, described by its first comment line, as `hairc styles` shows
it), so a new style joins the gallery by being added there. tools/paper_figures.py shows the
Fig. 6 styles beside §6's words from the same pictures. Each picture is one `hairc render`
command run in this process: the same bytes as that command line, the same script and seed
give the same bytes, and the pictures carry a content hash, so they reproduce from any clone.
"""

from __future__ import annotations

import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
STYLES_DIR = REPO / "src" / "hairc" / "stdlib_styles"
IMAGES = "docs/images/gallery"
README = "README.md"
SIZE = (560, 560)
BEGIN = "<!-- gallery: written by tools/gallery.py (make gallery) -->"
END = "<!-- end: gallery -->"
COLUMNS = 3
STYLES_DOC = "docs/STYLES.md"
# the six styles a newcomer asked for (issue 11), each under 25 lines, built from components
NEWCOMER = ("long_straight", "pixie", "ringlets", "high_ponytail", "waves_side_fringe", "afro")


@dataclass(frozen=True)
class Entry:
    name: str
    summary: str  # the style's first comment line
    panel: str | None  # "6(a)" for a style of the paper's Fig. 6

    @property
    def image(self) -> str:
        return f"{IMAGES}/{self.name}.png"

    def argv(self, image: str | None = None) -> list[str]:
        size = f"render.size=({SIZE[0]}, {SIZE[1]})"
        return ["render", f"stdlib:{self.name}", "-o", image or self.image, "--set", size]

    @property
    def shell(self) -> str:
        return f'hairc render stdlib:{self.name} -o {self.image} --set "render.size={SIZE}"'


def entries() -> tuple[Entry, ...]:
    """Every stdlib style, Fig. 6's first (in panel order), then the others by name."""
    out = []
    for path in sorted(STYLES_DIR.glob("*.hair")):
        first = path.read_text(encoding="utf-8").splitlines()[0].removeprefix("//").strip()
        found = re.match(r"Fig\. (6\([a-f]\)):", first)
        out.append(Entry(path.stem, first, found.group(1) if found else None))
    return tuple(sorted(out, key=lambda e: (e.panel is None, e.panel or "", e.name)))


def render(
    chosen: tuple[Entry, ...], folder: Path | None = None, verbose: bool = True
) -> list[Path]:
    """Run each entry's render (into `folder` instead of docs/images/gallery/ when given);
    returns the pictures written; RuntimeError naming a style whose render failed."""
    from hairc.cli import main

    out = folder if folder is not None else REPO / IMAGES
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for entry in chosen:
        image = out / f"{entry.name}.png"
        start = time.perf_counter()
        if main(entry.argv(str(image))) != 0:
            raise RuntimeError(f"stdlib:{entry.name}: `{entry.shell}` failed")
        written.append(image)
        if verbose:
            print(f"{entry.name:12} {time.perf_counter() - start:6.1f} s  {entry.image}")
    return written


def readme_table() -> str:
    """The README's gallery: a table of pictures, each with its style's name and summary."""
    rows = [BEGIN, "", "| " + " | ".join([" "] * COLUMNS) + " |", "|" + " --- |" * COLUMNS]
    items = entries()
    for start in range(0, len(items), COLUMNS):
        cells = []
        for e in items[start : start + COLUMNS]:
            text = e.summary.replace("|", "\\|")
            cells.append(
                f'<img src="{e.image}" width="260" alt="stdlib:{e.name}"><br>'
                f"**`stdlib:{e.name}`**: {text}"
            )
        cells += [" "] * (COLUMNS - len(cells))
        rows.append("| " + " | ".join(cells) + " |")
    rows += ["", END]
    return "\n".join(rows)


def styles_page() -> str:
    """docs/STYLES.md: the styles a newcomer asked for, each whole beside its picture."""
    out = [
        "# Six everyday styles, from components",
        "",
        "Six styles a new user asked for, each written from the standard library's components",
        "(`hairc components`; [LANGUAGE.md](LANGUAGE.md#components)) in under 25 lines. They",
        "ship in the standard library (`hairc render stdlib:NAME`); the pictures are the",
        "gallery's (`make gallery`, 50,000 hairs). This page is written by tools/gallery.py.",
        "",
    ]
    for name in NEWCOMER:
        entry = next(e for e in entries() if e.name == name)
        text = (STYLES_DIR / f"{name}.hair").read_text(encoding="utf-8").rstrip("\n")
        lines = len(text.splitlines())
        out += [
            f"## `stdlib:{name}`",
            "",
            f"{entry.summary} ({lines} lines)",
            "",
            f'<img src="{entry.image.removeprefix("docs/")}" width="360" alt="stdlib:{name}">',
            "",
            "```hair",
            text,
            "```",
            "",
        ]
    return "\n".join(out)


def updated_readme(text: str) -> str:
    """The README with its gallery section replaced (ValueError when the markers are gone)."""
    begin, end = text.find(BEGIN), text.find(END)
    if begin < 0 or end < begin:
        raise ValueError(f"{README} has no gallery section ({BEGIN} ... {END})")
    return text[:begin] + readme_table() + text[end + len(END) :]


def main(argv: list[str]) -> int:
    readme = REPO / README
    page = REPO / STYLES_DOC
    if "--check" in argv:
        text = readme.read_text(encoding="utf-8")
        stale = not page.is_file() or page.read_text(encoding="utf-8") != styles_page()
        if updated_readme(text) != text or stale:
            print(f"{README}'s gallery or {STYLES_DOC} is stale: run tools/gallery.py --docs",
                  file=sys.stderr)  # fmt: skip
            return 1
        return 0
    names = [a for a in argv if not a.startswith("-")]
    known = {e.name: e for e in entries()}
    unknown = sorted(set(names) - set(known))
    if unknown:
        print(f"unknown style(s): {', '.join(unknown)}", file=sys.stderr)
        return 2
    readme.write_text(updated_readme(readme.read_text(encoding="utf-8")), encoding="utf-8")
    page.write_text(styles_page(), encoding="utf-8")
    if "--docs" in argv:
        return 0
    chosen = tuple(known[n] for n in names) if names else entries()
    start = time.perf_counter()
    render(chosen)
    print(f"{len(chosen)} styles in {time.perf_counter() - start:.1f} s; wrote {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
