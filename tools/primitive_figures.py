"""One picture per vector-field primitive (§3.3) for docs/LANGUAGE.md: a slice of its field
with field lines, drawn by `hairc viz field` from a small script, one primitive alone.

    .venv/bin/python tools/primitive_figures.py          # render every picture, write the doc
    .venv/bin/python tools/primitive_figures.py --docs   # only the doc's table
    .venv/bin/python tools/primitive_figures.py --check  # exit 1 when the doc's table is stale

`make figures` runs it after tools/paper_figures.py. EXAMPLES holds every registered kind
(tests/test_paper_figures.py checks that a kind registered tomorrow gets its picture): its
arguments and the slice that shows it. The scripts are written into examples/primitives/, so
each picture is the command line the doc shows."""

from __future__ import annotations

import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCRIPTS = "examples/primitives"
IMAGES = "docs/images/primitives"
DOC = "docs/LANGUAGE.md"
BEGIN = "<!-- primitive pictures: written by tools/primitive_figures.py (make figures) -->"
END = "<!-- end: primitive pictures -->"
SIZE = 300
COLUMNS = 4

# kind -> (its arguments in the script, the slice plane, what the picture shows)
EXAMPLES: dict[str, tuple[str, str, str]] = {
    "uniform_field": ("direction: (0, -1, 0.6)", "x", "one direction everywhere"),
    "point_charge": ("strength: 1", "x", "away from the charge"),
    "line_charge": (
        "length: 10cm, transform: look_at(position: (0, 4cm, 0), target: (0, 4cm, 1cm))",
        "x",
        "away from a segment (along z here)",
    ),
    "ellipsoid_charge": ("a: 1, b: 0.3, c: 1", "x", "the normals of flattened ellipsoids"),
    "linear_current": (
        "length: 12cm, twist: 15deg, transform: look_at(position: (0, 0, 0), target: (1cm, 0, 0))",
        "x",
        "circles about a segment (along x: out of the slice)",
    ),
    "arc_current": (
        "radius: 11cm, sweep: 180deg, transform: look_at(position: (0, 0, 0), target: (0, 0, 1cm))",
        "x",
        "circles about an arc (over the head, crossing the slice above it)",
    ),
    "comb": (
        "length: 8cm, transform: look_at(position: (0, 8cm, 4cm), target: (0, 4cm, -3cm))",
        "x",
        "parallel to a short segment, fading with distance",
    ),
    "volume_wave": (
        "width_x: 50deg, width_y: 50deg, period: 12deg, "
        "transform: look_at(position: (0, 0, 0), target: (0, -1cm, -1cm))",
        "x",
        "waves in a pyramid from the scalp centroid",
    ),
    "gather": (
        "radius: 1.5cm, reach: 3cm, transform: look_at(position: (0, 2cm, -11cm), "
        "target: (0, -10cm, -15cm))",
        "x",
        "drawn into a tube and on along it (a ponytail's tie)",
    ),
    "plait": (
        "strand: 0, amplitude: 1.5cm, period: 8cm, width: 4mm, reach: 5mm, "
        "transform: look_at(position: (0, 2cm, -11cm), target: (0, -10cm, -14cm))",
        "x",
        "one strand of a three-strand plait",
    ),
}

FALLOFF = "smooth(s0: 1, s1: 0, r0: 10cm, r1: 20cm)"
GRID_IMAGE = "docs/images/scalp-grid.png"  # the scalp map's grid drawn on the built-in head


def head_grid(path: Path, size: int = 420) -> None:
    """The built-in head from the three-quarter view and from behind, the scalp map's grid on
    it: rings of polar angle every 15 deg (blue, 90 deg thicker), spokes of azimuth every
    30 deg (red, 0 deg at the front), where the ray from the scalp centroid leaves the head."""
    import dataclasses
    import math

    import numpy as np

    from hairc import ir
    from hairc.runtime.figures.layout import head_view
    from hairc.runtime.figures.scalp_map import surface_on_map
    from hairc.runtime.head import builtin_head
    from hairc.runtime.image_io import write_image
    from hairc.runtime.scalp import scalp_frame

    head = builtin_head()
    centroid = scalp_frame(head).centroid
    a_ring = np.radians(np.arange(0.0, 360.0, 0.2))
    azimuth, polar, colour = [], [], []
    for deg in range(15, 136, 15):
        azimuth.append(a_ring)
        polar.append(np.full(a_ring.shape, math.radians(deg)))
        colour.append(np.tile((0.05, 0.2, 0.9) if deg != 90 else (0.0, 0.1, 0.6), (a_ring.size, 1)))
    p_spoke = np.radians(np.arange(0.0, 135.0, 0.2))
    for deg in range(0, 360, 30):
        azimuth.append(np.full(p_spoke.shape, math.radians(deg)))
        polar.append(p_spoke)
        colour.append(np.tile((0.85, 0.1, 0.1), (p_spoke.size, 1)))
    points, face = surface_on_map(head, centroid, np.concatenate(azimuth), np.concatenate(polar))
    colours = np.concatenate(colour)[face >= 0]
    points = points[face >= 0]
    from hairc.compiler.pipeline import compile_target

    style = compile_target("stdlib:default").style
    assert style is not None
    panels = []
    for view in ("three_quarter", "back"):
        camera = ir.presets.preset_camera(view)
        settings = dataclasses.replace(
            style.render, width=size, height=size, supersample=2, camera=camera, shadows=False
        )
        panels.append(head_view(head, points, colours, settings, 1.2))
    write_image(str(path), np.concatenate(panels, axis=1))


def script(kind: str) -> str:
    args, _, what = EXAMPLES[kind]
    return (
        f"// The {kind} primitive alone: {what} (tools/primitive_figures.py).\n"
        f"style {kind} {{\n"
        "    hairs = 100\n"
        f"    field {kind} = {kind}({args}, falloff: {FALLOFF})\n"
        "}\n"
    )


def argv(kind: str, image: str | None = None) -> list[str]:
    plane = EXAMPLES[kind][1]
    return ["viz", "field", f"{SCRIPTS}/{kind}.hair", "--plane", plane, "--lines", "--size",
            str(SIZE), "-o", image or f"{IMAGES}/{kind}.png"]  # fmt: skip


def table() -> str:
    from hairc import ir

    kinds = [cls.kind for cls in ir.PRIMITIVES]
    rows = [BEGIN, "", "| " + " | ".join([" "] * COLUMNS) + " |", "|" + " --- |" * COLUMNS]
    for start in range(0, len(kinds), COLUMNS):
        cells = [
            f'<img src="images/primitives/{k}.png" width="200" alt="{k}"><br>'
            f"**`{k}`**: {EXAMPLES[k][2]}"
            for k in kinds[start : start + COLUMNS]
        ]
        cells += [" "] * (COLUMNS - len(cells))
        rows.append("| " + " | ".join(cells) + " |")
    rows += [
        "",
        f"Each is `hairc viz field examples/primitives/KIND.hair --plane x --lines --size "
        f"{SIZE}`: the slice through the scalp centroid seen from the character's left (the "
        "face to the right), hue the direction in the slice, brightness the strength, with "
        "field lines.",
        "",
        END,
    ]
    return "\n".join(rows)


def updated_doc(text: str) -> str:
    begin, end = text.find(BEGIN), text.find(END)
    if begin < 0 or end < begin:
        raise ValueError(f"{DOC} has no primitive pictures section ({BEGIN} ... {END})")
    return text[:begin] + table() + text[end + len(END) :]


def write_scripts() -> None:
    folder = REPO / SCRIPTS
    folder.mkdir(parents=True, exist_ok=True)
    for kind in EXAMPLES:
        (folder / f"{kind}.hair").write_text(script(kind), encoding="utf-8")


def main(args: list[str]) -> int:
    sys.path.insert(0, str(REPO / "src"))
    from hairc import ir

    missing = sorted({cls.kind for cls in ir.PRIMITIVES} - set(EXAMPLES))
    if missing:
        print(f"no example for the primitive(s): {', '.join(missing)}", file=sys.stderr)
        return 2
    doc = REPO / DOC
    if "--check" in args:
        text = doc.read_text(encoding="utf-8")
        stale = updated_doc(text) != text or any(
            (REPO / SCRIPTS / f"{k}.hair").read_text(encoding="utf-8") != script(k)
            for k in EXAMPLES
        )
        if stale:
            print(f"{DOC}'s primitive pictures are stale: run tools/primitive_figures.py",
                  file=sys.stderr)  # fmt: skip
            return 1
        return 0
    write_scripts()
    doc.write_text(updated_doc(doc.read_text(encoding="utf-8")), encoding="utf-8")
    if "--docs" in args:
        return 0
    from hairc.cli import main as hairc

    (REPO / IMAGES).mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    import os

    here = os.getcwd()
    os.chdir(REPO)
    try:
        for kind in EXAMPLES:
            if hairc(argv(kind)) != 0:
                raise RuntimeError(f"`hairc {' '.join(argv(kind))}` failed")
    finally:
        os.chdir(here)
    head_grid(REPO / GRID_IMAGE)
    print(f"{len(EXAMPLES)} primitive pictures and the head's grid in "
          f"{time.perf_counter() - start:.1f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
