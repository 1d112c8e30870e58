"""The whole runtime through the CLI: build, render, figures, determinism, failures."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from conftest import PONYTAIL_SIDE, RUBY, third_party
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.ir import content_hash
from hairc.runtime.formats.cyhair import read_cyhair
from hairc.runtime.image_io import read_image
from hairc.runtime.pipeline import grow
from meshes import vertices_inside

SMALL = ["--hairs", "1500", "--set", "render.size=(160, 160)", "--set", "render.supersample=2"]


def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_build_is_byte_identical_and_seeded(tmp_path: Path) -> None:
    """GIVEN the default style WHEN built twice with the same seed THEN the cyHair files are
    byte-identical; WHEN built with another seed THEN the roots differ."""
    a, b, c = (tmp_path / f"{n}.hair" for n in "abc")
    assert main(["build", "stdlib:default", "-o", str(a), *SMALL]) == 0
    assert main(["build", "stdlib:default", "-o", str(b), *SMALL]) == 0
    assert main(["build", "stdlib:default", "-o", str(c), *SMALL, "--seed", "8"]) == 0
    assert _digest(a) == _digest(b)
    (pa, oa, *_), (pc, oc, *_) = read_cyhair(a), read_cyhair(c)
    roots_a = pa[oa[:-1]]
    roots_c = pc[oc[:-1]]
    assert roots_a.shape[0] > 1000
    assert not np.array_equal(roots_a[:100], roots_c[:100])


def test_built_strands_have_their_cut_lengths(tmp_path: Path) -> None:
    """GIVEN a style with a fixed 12cm length and no curl WHEN built to cyHair THEN every
    strand's arc length is 12cm to within one step, and it has thickness and colour arrays."""
    script = tmp_path / "s.hair"
    script.write_text(
        "style s {\n hairs = 800\n length = 12cm\n step = 2mm\n"
        " field g = uniform_field(direction: (0, -1, 0))\n}\n"
    )
    out = tmp_path / "s.hair.out.hair"
    assert main(["build", str(script), "-o", str(out)]) == 0
    points, offsets, thickness, _, colour = read_cyhair(out)
    seg = np.linalg.norm(np.diff(points.astype(np.float64), axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    lengths = cum[offsets[1:] - 1] - cum[offsets[:-1]]
    assert len(lengths) == 800
    assert np.all(np.abs(lengths - 0.12) <= 0.002 + 1e-4)
    assert thickness is not None and colour is not None


def test_every_export_format_is_written(tmp_path: Path) -> None:
    """GIVEN the default style WHEN built to each supported extension THEN each file exists
    and is non-empty; an unknown extension is an input/output error (exit 3)."""
    for ext in ("hair", "glb", "gltf", "usda", "usdc", "obj"):
        out = tmp_path / f"g.{ext}"
        assert main(["build", "stdlib:bob", "-o", str(out), "--hairs", "300"]) == 0, ext
        assert out.stat().st_size > 1000
    assert main(["build", "stdlib:bob", "-o", str(tmp_path / "g.xyz"), "--hairs", "10"]) == 3
    assert not (tmp_path / "g.xyz").exists()


def test_render_writes_a_picture_with_metadata(tmp_path: Path) -> None:
    """GIVEN the default style WHEN rendered to PNG THEN the picture has the requested size,
    hair-coloured pixels over the head, and metadata naming the version, IR hash and seed."""
    out = tmp_path / "d.png"
    assert main(["render", "stdlib:default", "-o", str(out), *SMALL]) == 0
    rgba, meta = read_image(out)
    assert rgba.shape[:2] == (160, 160)
    style = compile_target("stdlib:default", settings=["hairs=1500", "render.size=(160, 160)",
                                                       "render.supersample=2"]).style  # fmt: skip
    assert meta["hairc:script_hash"] == content_hash(style)
    assert meta["hairc:seed"] == "7"
    background = np.array([0.94, 0.94, 0.94])
    differs = np.abs(rgba[..., :3] - background[None, None]).sum(axis=2) > 0.1
    assert differs.mean() > 0.15  # head and hair cover a good part of the frame


def test_figures(tmp_path: Path) -> None:
    """GIVEN the default style WHEN each figure is drawn THEN a picture is written, its
    panels the render's 160 pixels tall with legends beside them."""
    for what in ("field", "lengths", "regions"):
        out = tmp_path / f"{what}.png"
        assert main(["viz", what, "stdlib:default", "-o", str(out), *SMALL]) == 0
        rgba, _ = read_image(out)
        assert rgba.shape[0] > 160 and rgba.shape[1] > 2 * 160
        assert rgba[..., :3].std() > 0.01  # not a blank image


def test_groom_on_a_real_head_stays_outside_it(tmp_path: Path) -> None:
    """GIVEN hair grown with gravity, curl and clustering on the Ruby head (a real, open,
    quad mesh in centimetres) WHEN every vertex is compared with the exact outermost surface
    along its ray from the scalp centroid THEN none lies inside the head."""
    ruby = third_party(*RUBY)
    script = tmp_path / "ruby.hair"
    script.write_text(
        f'style ruby {{\n head = mesh("{ruby}", scale: 1cm)\n hairs = 3000\n length = 25cm\n'
        " field g = uniform_field(direction: (0, -1, 0))\n"
        " curl = helix(magnitude: 3mm, period: 2cm)\n cluster = cluster(strength: 40%)\n}\n"
    )
    result = compile_target(str(script))
    assert result.ok, result.diagnostics
    groom = grow(result.style)
    assert groom.strands.count > 2500
    assert vertices_inside(groom) == 0


def test_tressfx_ponytail_sweep_on_the_ruby_head(tmp_path: Path) -> None:
    """GIVEN the Ruby head and the TressFX ponytail's side strands (centimetres, z negated onto
    that head) as imported sweeps, matched to the nearest root, with pliability 0
    WHEN grown THEN each strand's first centimetre runs along its matched curve's first
    centimetre (median cosine > 0.9), and no vertex lies inside the head."""
    side = third_party(*PONYTAIL_SIDE)
    ruby = third_party(*RUBY)
    script = tmp_path / "pony.hair"
    script.write_text(
        f'style pony {{\n head = mesh("{ruby}", scale: 1cm, fit: false)\n hairs = 2000\n'
        f' length = 20cm\n pliability = 0\n sweep = curves("{side}", scale: 1cm, flip: [z])\n}}\n'
    )
    result = compile_target(str(script))
    assert result.ok, result.diagnostics
    groom = grow(result.style)
    from hairc.runtime.sweeps import load_sweep_curves, match_nearest

    curves = load_sweep_curves(result.style.sweep)
    s = groom.strands
    roots = s.points[s.offsets[:-1]].astype(np.float64)
    k = 10  # 1 cm at the default 1 mm step
    chord = s.points[s.offsets[:-1] + k].astype(np.float64) - roots
    chord /= np.linalg.norm(chord, axis=1, keepdims=True)
    matched = match_nearest(roots, curves.roots)
    expect = np.empty_like(chord)
    for i, j in enumerate(matched):
        a, b = curves.offsets[j], curves.offsets[j + 1]
        pts, arc = curves.points[a:b], curves.arc[a:b]
        expect[i] = [np.interp(0.01, arc, pts[:, d]) - pts[0, d] for d in range(3)]
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    cos = np.sum(chord * expect, axis=1)
    assert np.median(cos) > 0.9
    assert vertices_inside(groom) == 0


def test_runtime_failures_exit_3_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """GIVEN a mesh file that is garbage, and a BSP cut longer than max_steps allows WHEN built
    THEN hairc exits 3 with an error message and no traceback, and writes no output."""
    bad = tmp_path / "bad.obj"
    bad.write_text("v 1 2\nf 1 2 3\n")
    s1 = tmp_path / "s1.hair"
    s1.write_text('style s { head = mesh("bad.obj") }\n')
    out = tmp_path / "o.hair"
    assert main(["build", str(s1), "-o", str(out)]) == 3
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
    s2 = tmp_path / "s2.hair"
    s2.write_text(
        "style s {\n hairs = 50\n step = 1cm\n max_steps = 5\n"
        " length = bsp(cut(normal: (0, -1, 0), point: (0, -1m, 0)))\n}\n"
    )
    assert main(["build", str(s2), "-o", str(out)]) == 3
    err = capsys.readouterr().err
    assert "max_steps" in err and "Traceback" not in err
    assert not out.exists()


def test_a_groom_moves_its_points_in_place_after_the_trace() -> None:
    """GIVEN a style with curls, clustering and collision (three steps after the trace that
    each move a groom's points) WHEN it grows without a stage cache THEN, from the trace's end
    on, the memory in use never rises by as much as half an array of its points: the traced
    strands are nobody else's, and each step moves their points in place (before: a new array
    a step, all alive at once, three arrays more; then one at a time, 1.3 more), and at the
    end only the final points are left. (Through a cache each step writes a new array, the
    cached trace unchanged: test_stage_cache.py.)"""
    import gc
    import tracemalloc

    style = compile_target("stdlib:default", settings=["hairs=3000"]).style
    assert style.curl is not None and style.cluster is not None and style.collision.enabled
    grow(style)  # kernels loaded, the built-in head kept: only the groom's arrays are new
    gc.collect()
    marks: dict[str, int] = {}

    def on_stage(name: str, seconds: float) -> None:
        if name == "trace":
            marks["trace"] = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()

    tracemalloc.start()
    try:
        groom = grow(style, on_stage=on_stage)
        gc.collect()
        now, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    points = groom.strands.points.nbytes
    assert points > 3_000_000  # large enough that the stages' small arrays do not count
    assert peak - marks["trace"] < 0.5 * points  # 0.30 here
    assert now - marks["trace"] < 0.2 * points  # the final points are the trace's own


def test_the_offset_stage_times_its_parts_within_it():
    """GIVEN a style with curls, clustering and collision
    WHEN it is grown, then grown again through a stage cache that holds every stage
    THEN the offset stage's parts (offsets, cluster, collision pass) are timed, each at least
    0 and together within the stage's own seconds; a stage taken from the cache has none."""
    from hairc.runtime.stage_cache import StageCache

    style = compile_target("stdlib:bob", settings=["hairs=300"]).style
    assert style is not None and style.curl is not None and style.cluster is not None
    groom = grow(style)
    assert set(groom.parts) == {"offsets", "cluster", "collision pass"}
    assert all(t >= 0.0 for t in groom.parts.values())
    assert sum(groom.parts.values()) <= groom.timings["offset+cluster"]
    cache = StageCache()
    grow(style, cache=cache)
    again = grow(style, cache=cache)
    assert again.parts == {} and np.array_equal(again.strands.points, groom.strands.points)
