"""The six hairstyles of the paper's Fig. 6 (§6) in the standard library: what §6 says of each,
checked on the built grooms."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from hairc import ir
from hairc.compiler.pipeline import compile_target
from hairc.runtime.metrics import curliness, influence_counts
from hairc.runtime.pipeline import Groom, grow

# name: (figure panel, primitive instances, §6's words)
FIG6 = {
    "waves": ("6(a)", 13, "waves of 5 mm average magnitude"),
    "ponytail": ("6(b)", 12, "twelve instances"),
    "sleek": ("6(c)", 12, "1 mm average magnitude, a smoother look"),
    "rollers": ("6(d)", 273, "273 mutually exclusive linear currents"),
    "tousled": ("6(e)", 2, "5 mm, a much shorter period, a large phase deviation"),
    "curly_tips": ("6(f)", 11, "eleven instances and an imported curved sweep"),
}
HAIRS = 3000  # the grooms are measured at a preview's density: the measures are per strand


def style_of(name: str, *settings: str) -> ir.Style:
    result = compile_target(f"stdlib:{name}", settings=list(settings))
    assert not result.diagnostics, result.diagnostics
    return result.styles[-1]


@functools.cache
def groom(name: str) -> Groom:
    return grow(style_of(name, f"hairs={HAIRS}"))


@functools.cache
def median_curliness(name: str) -> float:
    c = curliness(groom(name).strands)
    assert np.isfinite(c).mean() > 0.9  # nearly every strand is long enough to tell
    return float(np.nanmedian(c))


@pytest.mark.parametrize("name", FIG6)
def test_each_fig6_style_is_as_section_6_describes_it(name: str) -> None:
    """GIVEN a Fig. 6 style of the standard library
    WHEN it is compiled as shipped
    THEN its first comment line names its panel, it grows about 50,000 hairs, it has the
    number of primitive instances §6 gives for that panel, and its offsets vary at two noise
    scales (§6: "we use two levels of scales")."""
    panel, primitives, _ = FIG6[name]
    from hairc.compiler.resolve import stdlib_folder

    first = (stdlib_folder() / f"{name}.hair").read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith(f"// Fig. {panel}:"), first
    style = style_of(name)
    assert style.hairs == 50_000
    assert len(style.primitives) == primitives
    assert style.curl is not None and len(style.curl.noise) == 2


def test_the_wavy_styles_are_curly_and_the_smooth_one_is_not() -> None:
    """GIVEN the built grooms of Fig. 6(a), (c), (d) and (e)
    WHEN each strand's curliness is measured (its arc length over the arc length of its 2 cm
    moving average: about 1.0 for straight or merely bent hair)
    THEN the median is at least 1.15 for (a) and (e) (5 mm waves), at least 1.3 for (d)'s
    ringlets, and (c), with waves of 1 mm, is visibly smoother than (a): under 1.05, and
    at least 0.1 below it."""
    waves, sleek = median_curliness("waves"), median_curliness("sleek")
    assert waves >= 1.15
    assert median_curliness("tousled") >= 1.15
    assert median_curliness("rollers") >= 1.3
    assert sleek < 1.05 and waves - sleek >= 0.1


def test_the_273_rollers_are_mutually_exclusive() -> None:
    """GIVEN Fig. 6(d): 273 linear currents, placed at random over the scalp, all exclusive
    WHEN the primitives with a non-zero influence on each built strand are counted (its field
    non-zero at one of the strand's vertices, and felt by the strand)
    THEN every strand is influenced by exactly one of them (so the trace is O(N), §6), and
    together they steer hair from at least 250 different rollers; without exclusivity most
    strands would feel several."""
    style = style_of("rollers", f"hairs={HAIRS}")
    assert all(p.kind == "linear_current" and p.exclusive for p in style.primitives)
    g = groom("rollers")
    counts = influence_counts(style, g.strands, g.centroid)
    assert np.all(counts == 1), np.bincount(counts)
    from hairc.runtime.fields import exclusive_owners, pack_field

    packed = pack_field(style.primitives, g.centroid, [r.name for r in style.regions])
    roots = g.strands.points[g.strands.offsets[:-1]]
    owners = exclusive_owners(packed, roots, g.strands.region)[:, 0]
    assert len(np.unique(owners)) >= 250
    shared = ir.Style(**{**style.__dict__, "primitives": tuple(
        type(p)(**{**p.__dict__, "exclusive": False}) for p in style.primitives
    )})  # fmt: skip
    assert np.median(influence_counts(shared, g.strands, g.centroid)) > 1


def test_the_curly_tips_come_from_the_imported_sweep() -> None:
    """GIVEN Fig. 6(f), whose original sweeps are imported curves (straight, then a helix)
    WHEN its groom is built as shipped and with a straight sweep instead
    THEN the shipped sweep file is read, and its hair's last 8 cm are curlier (higher
    curliness of the tips) than with the straight sweep: the curl comes from the sweep."""
    style = style_of("curly_tips")
    assert isinstance(style.sweep, ir.CurveSweep)
    assert style.sweep.path.endswith("sweeps/curly_tips.obj")

    def tip_curliness(g: Groom) -> float:
        s = g.strands
        pts = s.points.astype(np.float64)
        arc = s.arc_length()
        tips = []
        for i in range(s.count):
            a, b = s.offsets[i], s.offsets[i + 1]
            keep = arc[a:b] >= arc[b - 1] - 0.08
            p = pts[a:b][keep]
            chord = np.linalg.norm(p[-1] - p[0])
            path = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
            if path > 0.05:
                tips.append(path / max(chord, 1e-9))
        return float(np.median(tips))

    curly = tip_curliness(groom("curly_tips"))
    straight = tip_curliness(grow(style_of("curly_tips", f"hairs={HAIRS}", "sweep=straight")))
    assert curly > straight + 0.1, (curly, straight)
