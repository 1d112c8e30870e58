"""Components: `component NAME(params) { ... }` and `use NAME(args) as ALIAS`, the standard
library's components, `hairc components` and `hairc explain`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hairc import codes
from hairc.cli import main
from hairc.compiler.components import stdlib_components
from hairc.compiler.fmt import format_source
from hairc.compiler.pipeline import compile_target
from hairc.runtime.fields import exclusive_group
from hairc.runtime.pipeline import grow

FIXTURES = Path(__file__).resolve().parent / "fixtures"

TIE = """
component tie(at: point = (0, 5cm, -11cm), pull = 1.5) {
    region nape { contour = [(150deg, 90deg), (210deg, 90deg), (180deg, 120deg)] }
    field pull = gather(radius: 1cm, strength: pull, transform: translate(at), domain: [nape])
    length = 30cm
}
"""


def _compile(tmp_path: Path, text: str, settings: list[str] | None = None):
    path = tmp_path / "s.hair"
    path.write_text(text)
    return compile_target(str(path), settings=settings)


def _style(tmp_path: Path, text: str, settings: list[str] | None = None):
    result = _compile(tmp_path, text, settings)
    assert result.style is not None, [d.message for d in result.diagnostics]
    return result.style


def _codes(result) -> list[str]:
    return [str(d.code) for d in result.diagnostics]


def test_a_use_names_its_parts_after_the_alias_and_binds_its_arguments(tmp_path) -> None:
    """GIVEN a component used twice, by name and by position, WHEN compiled THEN each use's
    field and region are named ALIAS.NAME, its domain names its own region, and each holds its
    own argument (or the default)."""
    style = _style(tmp_path, TIE + """
style s {
    hairs = 10
    use tie(pull: 2) as high
    use tie((0, 1cm, -11cm)) as low
}
""")  # fmt: skip
    prims = {p.name: p for p in style.primitives}
    assert set(prims) == {"high.pull", "low.pull"}
    assert [r.name for r in style.regions] == ["high.nape", "low.nape"]
    assert prims["high.pull"].domain == ("high.nape",)
    assert prims["low.pull"].domain == ("low.nape",)
    assert (prims["high.pull"].strength, prims["low.pull"].strength) == (2.0, 1.5)
    assert prims["high.pull"].transform[7] == pytest.approx(0.05)
    assert prims["low.pull"].transform[7] == pytest.approx(0.01)


def test_the_styles_own_setting_wins_wherever_it_stands(tmp_path) -> None:
    """GIVEN a component that sets length = 30cm WHEN a style sets length before the use, after
    it, or not at all THEN the style's own value wins in the first two and the component's
    holds in the third; of two uses that set it, the later wins."""
    for order in ("length = 25cm\n    use tie()", "use tie()\n    length = 25cm"):
        style = _style(tmp_path, TIE + f"style s {{\n    hairs = 10\n    {order}\n}}\n")
        assert style.length.length == pytest.approx(0.25), order
    style = _style(tmp_path, TIE + "style s {\n    hairs = 10\n    use tie()\n}\n")
    assert style.length.length == pytest.approx(0.30)
    text = TIE.replace("30cm", "40cm").replace("component tie(", "component tie2(")
    style = _style(tmp_path, TIE + text + "style s {\n  hairs = 10\n  use tie()\n  use tie2()\n}\n")
    assert style.length.length == pytest.approx(0.40)


def test_a_component_inside_a_repeat_and_inside_a_component(tmp_path) -> None:
    """GIVEN a use inside a repeat and a component that uses another WHEN compiled THEN the
    repeat's index joins the name (low.0.pull, low.1.pull), the nested use joins its parent's
    (pair.left.pull), and the exclusive groups of the repeated copies are one."""
    style = _style(tmp_path, TIE + """
component pair(gap: length = 2cm) {
    use tie(at: (gap, 5cm, -11cm)) as left
    use tie(at: (-gap, 5cm, -11cm)) as right
}
style s {
    hairs = 10
    use pair(gap: 3cm)
    repeat 2 as i { use tie(at: (0, 2cm - i * 1cm, -11cm)) as low }
}
""")  # fmt: skip
    names = [p.name for p in style.primitives]
    assert names == ["pair.left.pull", "pair.right.pull", "low.0.pull", "low.1.pull"]
    assert style.primitives[0].transform[3] == pytest.approx(0.03)
    assert style.primitives[3].transform[7] == pytest.approx(0.01)
    assert {exclusive_group(n) for n in names[2:]} == {"low.pull"}
    assert exclusive_group("roller.12") == "roller"
    assert exclusive_group("pair.left.pull") == "pair.left.pull"


def test_set_reaches_a_components_parts(tmp_path) -> None:
    """GIVEN a style using a component WHEN --set names the part by its dotted name THEN that
    part changes; a name the style has not is E0501 with a did-you-mean."""
    text = TIE + "style s {\n    hairs = 10\n    use tie() as high\n}\n"
    style = _style(tmp_path, text, ["fields.high.pull.strength=3"])
    assert style.primitives[0].strength == 3.0
    result = _compile(tmp_path, text, ["fields.hihg.pull.strength=3"])
    assert codes.UNKNOWN_SETTING in _codes(result)


@pytest.mark.parametrize(
    ("body", "code"),
    [
        ("use tie(at: 30deg)", codes.WRONG_TYPE),
        ("use tie(pull: 2cm)", codes.WRONG_UNIT),  # typed by its default, a plain number
        ("use tie(colour: 1)", codes.UNKNOWN_ARGUMENT),
        ("use tie(pull: 1, pull: 2)", codes.DUPLICATE_ARGUMENT),
        ("use tie(1, 2, 3)", codes.TOO_MANY_POSITIONAL),
        ("use tye()", codes.UNKNOWN_COMPONENT),
        ("use tie()\n    use tie()", codes.DEFINED_TWICE),  # two uses need two aliases
    ],
)
def test_bad_uses_are_diagnosed(tmp_path, body: str, code: str) -> None:
    """GIVEN a use with a bad argument WHEN compiled THEN the named code is reported (at the
    use) with no style, and the definition is pointed at where it helps."""
    result = _compile(tmp_path, TIE + f"style s {{\n    hairs = 10\n    {body}\n}}\n")
    assert result.style is None
    assert code in _codes(result), _codes(result)


def test_a_missing_argument_and_a_cycle(tmp_path) -> None:
    """GIVEN a parameter without default left out, and components that use each other WHEN
    compiled THEN E0403 names the parameter with a note at its declaration, and E0214 names
    the chain."""
    result = _compile(tmp_path, "component c(at: point) {}\nstyle s { use c() }\n")
    [d] = result.diagnostics
    assert d.code == codes.MISSING_ARGUMENT and "'at'" in d.message and d.notes
    result = _compile(tmp_path, "component a() { use b() }\ncomponent b() { use a() }\n"
                      "style s { use a() }\n")  # fmt: skip
    assert _codes(result) == [codes.COMPONENT_CYCLE]
    assert "a -> b -> a" in result.diagnostics[0].message


def test_an_error_in_a_body_points_at_the_definition_and_the_use(tmp_path) -> None:
    """GIVEN a component whose body is wrong for the argument it is given WHEN compiled THEN
    the error is at the body, with a note at the use."""
    text = "component c(s = 1) {\n    field f = gather(strength: s * 1cm)\n}\n"
    result = _compile(tmp_path, text + "style st {\n    use c(s: 2)\n}\n")
    [d] = result.diagnostics
    assert (d.span.line, d.code) == (2, codes.WRONG_UNIT)
    assert [(n.line, msg) for n, msg in d.notes] == [(5, "in this use of the component")]


def test_the_ponytail_component_is_fig_6b_written_out(tmp_path) -> None:
    """GIVEN stdlib:ponytail (one `use ponytail(...)`) and the same style written out by hand,
    primitive by primitive WHEN both are compiled THEN the twelve primitives are the same:
    kinds, strengths, falloffs and domains equal, transforms to 1e-9 m."""
    by_hand = compile_target(str(FIXTURES / "ponytail_by_hand.hair")).style
    used = compile_target("stdlib:ponytail").style
    assert by_hand is not None and used is not None

    def key(p) -> str:
        d = json.loads(json.dumps(p.__dict__, default=lambda o: o.__dict__))
        d.pop("name")
        d["transform"] = [round(x, 9) for x in d["transform"]]
        return json.dumps({"kind": p.kind, **d}, sort_keys=True, default=str)

    assert len(used.primitives) == 12
    assert sorted(map(key, used.primitives)) == sorted(map(key, by_hand.primitives))
    assert all(p.name.startswith("ponytail.") for p in used.primitives)


def test_every_stdlib_component_grows_hair_it_shapes(tmp_path) -> None:
    """GIVEN each of the standard library's components used with its defaults in a small
    style WHEN compiled and grown THEN it adds at least one field named after it, and its
    strands differ from those of the same style without it (it shapes the hair)."""
    found = stdlib_components()
    assert {c.name for c in found} >= {
        "parting", "roller", "roller_set", "wave_zone", "ponytail", "fringe", "side_sweep", "bun",
        "scalp", "drape",
    }  # fmt: skip
    base = "style s {\n    hairs = 60\n    length = 20cm\n    max_steps = 400\n    %s\n}\n"
    plain_style = _style(tmp_path, base % "")
    plain = grow(plain_style)
    default_regions = set(plain_style.regions)  # one scalp region when the style has none
    for c in found:
        style = _style(tmp_path, base % f"use {c.name}()")
        regions = [r.name for r in style.regions if r not in default_regions]
        parts = [p.name for p in style.primitives] + regions
        assert parts and all(n == c.name or n.startswith(c.name + ".") for n in parts), parts
        strands = grow(style).strands
        assert strands.count == plain.strands.count
        n = min(strands.points.shape[0], plain.strands.points.shape[0])
        moved = np.abs(strands.points[:n] - plain.strands.points[:n]).max()
        assert moved > 1e-3 or strands.points.shape != plain.strands.points.shape, c.name


def test_the_ponytails_tail_is_a_tail_of_hair(tmp_path) -> None:
    """GIVEN a high ponytail made with the component WHEN grown THEN nearly every strand passes
    within 2.5 cm of the tie's axis, and 8 cm down the tail the hair is a bundle a few cm
    across, not a rod (its spread across the tail is over 5 mm) nor a curtain (under 5 cm)."""
    style = _style(tmp_path, """
style s {
    hairs = 600
    length = 40cm
    max_steps = 6000
    region scalp { contour = [(0deg, 48deg), (90deg, 90deg), (180deg, 110deg), (270deg, 90deg)] }
    use ponytail(tie: (0, 7cm, -10cm), hang: (0, -1, -0.4))
}
""")  # fmt: skip
    strands = grow(style).strands
    tie = np.array([0.0, 0.07, -0.10])
    axis = np.array([0.0, -1.0, -0.4]) / np.linalg.norm([0.0, -1.0, -0.4])
    near, below = [], []
    for i in range(strands.count):
        p = strands.points[strands.offsets[i] : strands.offsets[i + 1]].astype(np.float64)
        rel = p - tie
        along = rel @ axis
        across = np.linalg.norm(rel - along[:, None] * axis, axis=1)
        near.append(across.min())
        at = np.flatnonzero((along > 0.07) & (along < 0.09))
        if at.size:
            below.append(p[at[0]])
    assert np.mean(np.array(near) < 0.025) > 0.9
    below_arr = np.array(below)
    assert len(below_arr) > 0.8 * strands.count
    spread = np.linalg.norm(below_arr - below_arr.mean(axis=0), axis=1)
    assert 0.005 < np.percentile(spread, 90) < 0.05


def test_fmt_keeps_components_and_uses(tmp_path) -> None:
    """GIVEN components with typed, defaulted and long parameter lists and uses with aliases
    WHEN formatted THEN the text is canonical, idempotent, and compiles to the same IR."""
    text = (
        TIE + "component long_one(a_very_long_name: length = 10cm, another_long_name: angle = "
        "30deg, third: number = 1) {}\nstyle s { hairs = 10\nuse tie( pull : 2 ) as  x }\n"
    )
    out, diags = format_source(text)
    assert out is not None and not diags.items
    assert "    use tie(pull: 2) as x\n" in out
    assert "component long_one(\n    a_very_long_name: length = 10cm,\n" in out
    again, _ = format_source(out)
    assert again == out
    a = _style(tmp_path, text)
    b = _style(tmp_path, out)
    assert a.primitives == b.primitives and a.regions == b.regions


def test_hairc_components_lists_and_shows(capsys) -> None:
    """GIVEN the standard library WHEN `hairc components` runs THEN each component is listed
    with its summary; `hairc components NAME` prints its source; an unknown one exits 2."""
    assert main(["components"]) == 0
    out = capsys.readouterr().out
    for c in stdlib_components():
        assert c.name in out and c.summary[:40] in out
    assert main(["components", "fringe"]) == 0
    assert "component fringe(" in capsys.readouterr().out
    assert main(["components", "frnge"]) == 2
    assert "fringe" in capsys.readouterr().err


def test_hairc_explain_prints_a_codes_documentation(capsys) -> None:
    """GIVEN an error code WHEN `hairc explain` runs THEN it prints the code's name, title and
    explanation (also for e0211 and 211); an unknown code exits 2 with a did-you-mean."""
    for spelling in ("E0211", "e0211", "211"):
        assert main(["explain", spelling]) == 0
        out = capsys.readouterr().out
        assert out.startswith("E0211 RECURSIVE_LET: ") and "refers to itself" in out
    assert main(["explain", "E0299"]) == 2
    assert "E0299" in capsys.readouterr().err


NEWCOMER = ("long_straight", "pixie", "ringlets", "high_ponytail", "waves_side_fringe", "afro")
EVERYDAY = NEWCOMER + (
    "side_part",
    "buzz_cut",
    "bob",
    "chin_bob",
    "beach_waves",
    "low_bun",
    "braid",
)


def test_the_everyday_styles_are_short_and_built_from_components() -> None:
    """GIVEN the six styles a newcomer asked for and the rest of the everyday library WHEN read
    THEN each of the six is under 25 lines with at least one `use`, and every one compiles
    with 50,000 hairs or fewer into primitives named after the components it uses."""
    from hairc.compiler.resolve import stdlib_folder

    for name in EVERYDAY:
        text = (stdlib_folder() / f"{name}.hair").read_text(encoding="utf-8")
        style = compile_target(f"stdlib:{name}").style
        assert style is not None and style.hairs <= 50_000, name
        if name in NEWCOMER:
            assert len(text.splitlines()) < 25 and "    use " in text, name
        if "    use " in text:
            used = {line.split("use ")[1].split("(")[0] for line in text.splitlines()
                    if line.startswith("    use ")}  # fmt: skip
            named = {p.name.split(".")[0] for p in style.primitives}
            assert named <= used | {p.name for p in style.primitives}, (name, named, used)


def test_three_plaits_are_a_plait() -> None:
    """GIVEN the three strands of a plait (the same axis, strands 0, 1, 2) WHEN a field line of
    each is traced from the tie THEN past the first half period each runs within its strand's
    width of its centre curve, the three never come within a width of each other, and their
    order across the plait changes: each crosses over the others in turn."""
    from hairc import ir

    def line(strand: int) -> np.ndarray:
        p = ir.PRIMITIVES["plait"](
            name="p", strength=1.0, falloff=ir.ConstantFalloff(), transform=ir.IDENTITY,
            domain=("all",), strand=strand, amplitude=0.012, period=0.05, width=0.003,
            reach=0.004,
        )  # fmt: skip
        x = np.array([[0.004 * (strand - 1), 0.002, -0.01]])
        out = [x[0].copy()]
        for _ in range(3000):  # 0.1 mm steps: 30 cm along the plait
            o, _r = p.local_field(x)
            x = x + 1e-4 * o
            out.append(x[0].copy())
        return np.array(out)

    lines = [line(k) for k in range(3)]
    order = []
    for z in np.linspace(0.05, 0.25, 41):
        at = [ln[np.argmin(np.abs(ln[:, 2] - z))] for ln in lines]
        for k, q in enumerate(at):
            t = 2 * np.pi * q[2] / 0.05 + 2 * np.pi * k / 3
            centre = np.array([0.012 * np.sin(t), 0.006 * np.sin(2 * t)])
            assert np.linalg.norm(q[:2] - centre) < 0.0035, (k, z)
        gaps = [np.linalg.norm(at[a] - at[b]) for a, b in ((0, 1), (1, 2), (0, 2))]
        assert min(gaps) > 0.003
        order.append(tuple(np.argsort([q[0] for q in at])))
    assert len(set(order)) >= 3  # the strands take turns across the plait


def test_the_braid_style_is_three_interleaved_strands() -> None:
    """GIVEN stdlib:braid WHEN grown THEN below the tie its hair runs in three bundles, one per
    part of the scalp: at each depth the three bundles' centres are apart, each bundle is
    tight (a strand, not a curtain), and their side-to-side order changes down the braid."""
    style = compile_target("stdlib:braid", settings=["hairs=900"]).style
    assert style is not None
    s = grow(style).strands
    names = [r.name for r in style.regions]
    parts = [names.index(f"braid.{n}") for n in ("left", "middle", "right")]
    tie = np.array([0.0, 0.01, -0.11])
    axis = np.array([0.0, -1.0, -0.35]) / np.linalg.norm([0.0, -1.0, -0.35])
    orders = []
    for depth in np.linspace(0.06, 0.16, 11):
        centres, spreads = [], []
        for part in parts:
            pts = []
            for i in np.flatnonzero(s.region == part):
                p = s.points[s.offsets[i] : s.offsets[i + 1]].astype(np.float64) - tie
                along = p @ axis
                j = np.flatnonzero(np.abs(along - depth) < 0.002)
                if j.size:
                    pts.append(p[j[0]])
            pts = np.array(pts)
            assert len(pts) > 50, (part, depth)
            centres.append(np.median(pts, axis=0))
            spreads.append(np.median(np.linalg.norm(pts - centres[-1], axis=1)))
        assert max(spreads) < 0.01
        assert (
            min(np.linalg.norm(centres[a] - centres[b]) for a, b in ((0, 1), (1, 2), (0, 2)))
            > 0.003
        )
        orders.append(tuple(np.argsort([c[0] for c in centres])))
    assert len(set(orders)) >= 2
