"""The paper's figures (Yu 2001, Figs. 1, 3, 4 and 5) as hairc scripts and pictures.

    .venv/bin/python tools/paper_figures.py               # render every panel, write the docs
    .venv/bin/python tools/paper_figures.py fig3b_roller  # only these panels (and the docs)
    .venv/bin/python tools/paper_figures.py --docs        # only the docs and the sphere
    .venv/bin/python tools/paper_figures.py --check       # exit 1 when a written file is stale

`make figures` runs the first. PANELS is the one list: the scripts in examples/paper/, the
images in docs/images/paper/, docs/PAPER.md (written from it) and tests/test_paper_figures.py
all read it, so they cannot disagree. Each panel is one `hairc` command, run in this process
(the numba kernels and the built-in head load once): the same bytes as the command line in the
docs, and the same script + seed give a byte-identical PNG. The tool also writes
examples/paper/charge.obj, the small sphere that Fig. 1's charges sit in.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCRIPTS = "examples/paper"
IMAGES = "docs/images/paper"
DOC = "docs/PAPER.md"
# scripts in examples/paper/ that are imported by the panels' scripts, not drawn themselves
MODULES = ("common.hair",)

# The paper's captions, verbatim (its figure list at the end of the paper).
CAPTIONS = {
    1: "(a) An electric field induced by a positive point charge; (b) an electric field "
    "induced by two opposite point charges.",
    3: "(a) As shown here, a thin ellipsoidal vector field primitive can be used for dividing "
    "hairs; (b) the magnetic field induced by a linear or arc current can be used as a perming "
    "roller to wrap hair around; (c) synchronous volumetric wave produced from the last "
    "primitive introduced in Section 3.3; (d) an imported curved hair sweep is integrated into "
    "a vector field to create a curly tip for the hairs.",
    4: "(a) A polygonal head model and the selected region on scalp for hair growth; (b) a "
    "length distribution represented with a BSP tree; (c) a visualization of a vector field "
    "generated from twelve field primitives. The orientation at each point is pseudo-colored "
    "with brightness indicating field strength; (d) the initial hair model extracted from the "
    "vector field in (c).",
    5: "(a) A simplistic initial hair model extracted from a vector field with only two "
    "primitives; (b) an improved version after modulating the initial model in (a) with random "
    "offset functions at a fine scale; (c) another version by modulating the model in (a) with "
    "random offset functions at a coarse scale. (b) and (c) look quite different because of "
    "different offset functions; (d) the appearance of the model in (b) is improved by further "
    "clustering nearby hairs;",
}


@dataclass(frozen=True)
class Panel:
    """One panel of a figure: `hairc COMMAND examples/paper/SCRIPT -o IMAGES/NAME.png`."""

    name: str  # the image's stem
    figure: int
    letter: str
    script: str  # in examples/paper/
    command: tuple[str, ...]  # ("render",) or ("viz", "field"), ...
    caption: str  # the panel's part of the paper's caption, verbatim
    how: str  # how hairc reproduces it (markdown)

    @property
    def label(self) -> str:
        return f"Fig. {self.figure}({self.letter})"

    @property
    def script_path(self) -> str:
        return f"{SCRIPTS}/{self.script}"

    @property
    def image(self) -> str:
        return f"{IMAGES}/{self.name}.png"

    def argv(self, image: str | None = None, settings: tuple[str, ...] = ()) -> list[str]:
        sets = [arg for s in settings for arg in ("--set", s)]
        return [*self.command, self.script_path, "-o", image or self.image, *sets]

    @property
    def shell(self) -> str:
        return "hairc " + " ".join(self.argv())


PANELS: tuple[Panel, ...] = (
    Panel(
        "fig1a_point_charge",
        1,
        "a",
        "fig1a_point_charge.hair",
        ("render",),
        "An electric field induced by a positive point charge",
        "Hairs are field lines (§3): rooted in a thin band round a small sphere (a mesh head) "
        "with a `point_charge` at its centre and no collision, they are traced straight out "
        "of the charge. Seen from above, the band is the plane of the textbook figure.",
    ),
    Panel(
        "fig1b_two_charges",
        1,
        "b",
        "fig1b_two_charges.hair",
        ("render",),
        "an electric field induced by two opposite point charges",
        "The same sphere is the positive charge; a `point_charge` of strength -1 sits 8 cm to "
        "its right, both falling off as 1/r^2 (`inverse_power(e: 2)`). Every line leaving the "
        "sphere bends round into the negative charge, where they all meet.",
    ),
    Panel(
        "fig3a_divider",
        3,
        "a",
        "fig3a_divider.hair",
        ("render",),
        "As shown here, a thin ellipsoidal vector field primitive can be used for dividing hairs",
        "An `ellipsoid_charge` flattened across x (`a: 0.3`) lies along the middle of the "
        "crown: its normals point away from the sagittal plane, so hair on each side is "
        "pushed to its own side and a parting opens down the middle.",
    ),
    Panel(
        "fig3b_roller",
        3,
        "b",
        "fig3b_roller.hair",
        ("render",),
        "the magnetic field induced by a linear or arc current can be used as a perming roller "
        "to wrap hair around",
        "A `linear_current` lies across the back of the head; its field circles the axis and, "
        "within 2.5 cm of it, outweighs gravity, so hair rooted there winds round the roller "
        "(the ring of hair, seen end on); its `twist` moves each turn along the rod.",
    ),
    Panel(
        "fig3c_volume_wave",
        3,
        "c",
        "fig3c_volume_wave.hair",
        ("render",),
        "synchronous volumetric wave produced from the last primitive introduced in Section 3.3",
        "A `volume_wave` pyramid with its apex at the scalp centroid points down the back; its "
        "field, along the ray from the centroid, changes sign with the angle, so every strand "
        "that crosses it waves in step: the crests line up on rays from the centroid.",
    ),
    Panel(
        "fig3d_curly_sweep",
        3,
        "d",
        "fig3d_curly_sweep.hair",
        ("render",),
        "an imported curved hair sweep is integrated into a vector field to create a curly tip "
        "for the hairs",
        "`sweep = curves(...)` imports the shipped `curly_tips.obj` (16 strands, straight and "
        "then helical) as original sweeps; with `pliability = 0.35` each strand follows its "
        "sweep's tangents blended with gravity and the face charge, so the tips curl and hang. "
        "Clustering keeps the strands of each ringlet together.",
    ),
    Panel(
        "fig4a_scalp_region",
        4,
        "a",
        "fig4a_scalp_region.hair",
        ("viz", "regions"),
        "A polygonal head model and the selected region on scalp for hair growth",
        "The built-in head (a polygon mesh of 49,152 triangles) with the scalp region of "
        "`common.hair`, a contour of ten (azimuth, polar) points in the flattened scalp map; "
        "`hairc viz regions` draws each root as a dot in its region's colour.",
    ),
    Panel(
        "fig4b_bsp_lengths",
        4,
        "b",
        "fig4b_bsp_lengths.hair",
        ("viz", "lengths"),
        "a length distribution represented with a BSP tree",
        "A `bsp(...)` of two splitting planes and three cut planes (front, crown, nape); "
        "`hairc viz lengths` colours each root by its strand's length, short dark blue to long "
        "yellow.",
    ),
    Panel(
        "fig4c_twelve_primitives",
        4,
        "c",
        "fig4c_twelve_primitives.hair",
        ("viz", "field"),
        "a visualization of a vector field generated from twelve field primitives. The "
        "orientation at each point is pseudo-colored with brightness indicating field strength",
        "Twelve primitives: gravity, a crown charge, a face charge, a parting ellipsoid, two "
        "temple combs and six rollers round the ends. `hairc viz field` draws the slice "
        "through the scalp centroid seen from the left: hue the direction, brightness the "
        "strength.",
    ),
    Panel(
        "fig4d_initial_model",
        4,
        "d",
        "fig4d_initial_model.hair",
        ("render",),
        "the initial hair model extracted from the vector field in (c)",
        "The style of (c), extended only by a camera: the field lines traced from the roots "
        "of (a), cut to the lengths of (b), with collision and no curl or clustering.",
    ),
    Panel(
        "fig5a_two_primitives",
        5,
        "a",
        "fig5a_two_primitives.hair",
        ("render",),
        "A simplistic initial hair model extracted from a vector field with only two primitives",
        "Gravity and a charge in front of the face: long straight hair. Panels (b) to (d) "
        "`extend` this style, so only the curl and the clustering change.",
    ),
    Panel(
        "fig5b_fine_offsets",
        5,
        "b",
        "fig5b_fine_offsets.hair",
        ("render",),
        "an improved version after modulating the initial model in (a) with random offset "
        "functions at a fine scale",
        "`curl = uniplanar(...)` (Eq. 4 and 5) with `curl.noise` on a fine 24 x 48 polar grid: "
        "phase, magnitude and period vary from cell to cell, so neighbouring strands wave out "
        "of step.",
    ),
    Panel(
        "fig5c_coarse_offsets",
        5,
        "c",
        "fig5c_coarse_offsets.hair",
        ("render",),
        "another version by modulating the model in (a) with random offset functions at a "
        "coarse scale",
        "Longer, deeper waves whose parameters vary over a coarse 2 x 4 grid: whole locks wave "
        "together.",
    ),
    Panel(
        "fig5d_clustered",
        5,
        "d",
        "fig5d_clustered.hair",
        ("render",),
        "the appearance of the model in (b) is improved by further clustering nearby hairs",
        "(b) with `cluster = cluster(strength: 60%, scale: 1, grow: true)` (§4.4): in each cell "
        "of the fine grid the strands are pulled towards its representative strand, more "
        "towards the tips.",
    ),
)


# ---------------------------------------------------------------- the charge's sphere (Fig. 1)
CHARGE_MESH = f"{SCRIPTS}/charge.obj"


def icosphere(subdivisions: int = 3) -> str:
    """A unit icosphere as OBJ text (642 vertices, 1280 outward-wound triangles at 3): each
    subdivision splits every triangle in four and pushes the new vertices onto the sphere.
    Fixed formatting, so the file is the same on every machine."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    corners = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
        (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    vertices = [_unit(c) for c in corners]
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
        (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
        (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    for _ in range(subdivisions):
        middle: dict[tuple[int, int], int] = {}  # edge -> its midpoint's vertex
        split = []
        for a, b, c in faces:
            ab, bc, ca = (_midpoint(vertices, middle, e) for e in ((a, b), (b, c), (c, a)))
            split += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = split
    lines = [
        "# a unit icosphere: the sphere Fig. 1's charges sit in; written by tools/paper_figures.py"
    ]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def _midpoint(
    vertices: list[tuple[float, float, float]],
    middle: dict[tuple[int, int], int],
    edge: tuple[int, int],
) -> int:
    """The vertex at the middle of `edge`, pushed onto the sphere; added once per edge."""
    key = (min(edge), max(edge))
    if key not in middle:
        pa, pb = vertices[edge[0]], vertices[edge[1]]
        vertices.append(_unit(tuple(x + y for x, y in zip(pa, pb, strict=True))))
        middle[key] = len(vertices) - 1
    return middle[key]


def _unit(p: tuple[float, ...]) -> tuple[float, float, float]:
    n = math.sqrt(sum(x * x for x in p))
    return (p[0] / n, p[1] / n, p[2] / n)


# ---------------------------------------------------------------- rendering
def render(
    panels: tuple[Panel, ...] = PANELS,
    folder: Path | None = None,
    settings: tuple[str, ...] = (),
    verbose: bool = True,
) -> list[Path]:
    """Run each panel's command (in `folder` instead of docs/images/paper/, with `settings`
    as extra --set overrides when given). Returns the images written; raises RuntimeError
    naming the panel whose command failed."""
    from hairc.cli import main

    out = folder if folder is not None else REPO / IMAGES
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for panel in panels:
        image = out / f"{panel.name}.png"
        start = time.perf_counter()
        argv = panel.argv(str(image), settings)
        argv[argv.index(panel.script_path)] = str(REPO / panel.script_path)
        code = main(argv)
        if code != 0:
            raise RuntimeError(f"{panel.label}: `{panel.shell}` exited {code}")
        written.append(image)
        if verbose:
            print(f"{panel.label:10} {time.perf_counter() - start:6.1f} s  {panel.image}")
    return written


# ---------------------------------------------------------------- docs/PAPER.md
def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown() -> str:
    """docs/PAPER.md: every panel's picture beside the paper's caption, how hairc makes it
    and the command."""
    lines = [
        "# The paper's figures",
        "",
        "<!-- written by tools/paper_figures.py (`make figures`); edit the table there -->",
        "",
        "Yu 2001, *Modeling Realistic Virtual Hairstyles*, illustrates its method with "
        "Figs. 1 to 6. Each panel of Figs. 1, 3, 4 and 5 is a script in "
        f"[`{SCRIPTS}/`](../{SCRIPTS}/) and a picture here; `make figures` renders them "
        f"all into `{IMAGES}/` (the same script and seed give the same bytes). The scripts "
        f"share the look of [`{SCRIPTS}/common.hair`](../{SCRIPTS}/common.hair); the "
        "pictures of Fig. 4(a) to (c) are `hairc viz` figures, the others `hairc render`. "
        "Fig. 2 is a diagram of the offset function's frame. Fig. 6 shows the paper's "
        "finished hairstyles: they are six styles of the standard library, shown below from "
        "the gallery (`make gallery`, tools/gallery.py) beside what §6 says of each.",
        "",
    ]
    for number, caption in CAPTIONS.items():
        lines += [f"## Figure {number}", "", f"> **Figure {number}.** {caption}", ""]
        lines += ["| picture | the paper, and how hairc makes it |", "| --- | --- |"]
        for p in (p for p in PANELS if p.figure == number):
            image = f"images/paper/{p.name}.png"
            picture = f'<img src="{image}" width="400" alt="{p.label}">'
            text = (
                f'**({p.letter})** "{p.caption}"<br><br>{p.how}<br><br>'
                f"[`{p.script}`](../{p.script_path}): `{p.shell}`"
            )
            lines.append(f"| {picture} | {_cell(text)} |")
        lines.append("")
    lines += fig6_markdown()
    return "\n".join(lines)


# §6 on each hairstyle of Fig. 6 (the paper gives the figure no caption of its own)
FIG6_TEXT = {
    "6(a)": "13 instances of field primitives; the final hair waves have an average magnitude "
    "of 5mm.",
    "6(b)": "12 instances of field primitives.",
    "6(c)": "12 instances; the hairs have an average magnitude of 1mm to give a smoother look.",
    "6(d)": "273 instances of the field primitive induced by a linear current, randomly "
    "generated and distributed over the scalp; mutually exclusive, with each hair influenced "
    "by only one primitive, which drops the time complexity to O(N).",
    "6(e)": "2 primitives; the same average magnitude as Fig. 6(a), 5mm, but the waves look "
    "more random because they have a much shorter period and a much larger standard deviation "
    "for the initial phases.",
    "6(f)": "11 instances, and an imported curved hair sweep for the curly tips (Fig. 3(d)).",
}


def fig6_markdown() -> list[str]:
    """The Fig. 6 section: the six stdlib styles' gallery pictures beside §6's words."""
    sys.path.insert(0, str(REPO / "tools"))
    import gallery

    lines = [
        "## Figure 6",
        "",
        '> **Figure 6.** The paper\'s results (§6): "about 50,000 hairs" each, "two levels '
        'of scales to generate the random parameters".',
        "",
        "| picture | the paper (§6), and the style |",
        "| --- | --- |",
    ]
    for e in (e for e in gallery.entries() if e.panel is not None):
        picture = f'<img src="images/gallery/{e.name}.png" width="400" alt="Fig. {e.panel}">'
        source = f"../src/hairc/stdlib_styles/{e.name}.hair"
        text = (
            f"**{e.panel[1:]}** {FIG6_TEXT[e.panel]}<br><br>"
            f"[`stdlib:{e.name}`]({source}): {e.summary.split(': ', 1)[1]}<br><br>`{e.shell}`"
        )
        lines.append(f"| {picture} | {_cell(text)} |")
    lines.append("")
    return lines


def written_files() -> dict[str, str]:
    """The text files the tool writes besides the images: path -> contents."""
    return {CHARGE_MESH: icosphere(), DOC: markdown()}


def main(argv: list[str]) -> int:
    if "--check" in argv:
        stale = [p for p, text in written_files().items() if (REPO / p).read_text() != text]
        for path in stale:
            print(f"{path} is stale: run tools/paper_figures.py (make figures)", file=sys.stderr)
        return 1 if stale else 0
    names = [a for a in argv if not a.startswith("-")]
    unknown = sorted(set(names) - {p.name for p in PANELS})
    if unknown:
        print(f"unknown panel(s): {', '.join(unknown)}", file=sys.stderr)
        return 2
    chosen = tuple(p for p in PANELS if not names or p.name in names)
    start = time.perf_counter()
    for path, text in written_files().items():
        (REPO / path).write_text(text)
    if "--docs" in argv:
        return 0
    render(chosen)
    print(f"{len(chosen)} panels in {time.perf_counter() - start:.1f} s; wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
