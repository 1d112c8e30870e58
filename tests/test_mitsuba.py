"""The path-traced engine (`hairc render --engine mitsuba`, runtime/render/mitsuba.py): the
same framing, coverage and colours as the built-in renderer, determinism, atomic output, and
a one-line exit 3 when Mitsuba is not installed. Renders are tiny (64 x 64, a few hundred
hairs, a few samples per pixel); the tests that render skip, saying why, without Mitsuba."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from hairc import ir
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.errors import OutputError
from hairc.ir.melanin import absorption_colour
from hairc.runtime import image_io
from hairc.runtime import pipeline as runtime_pipeline
from hairc.runtime.camera import preset_camera
from hairc.runtime.colour import hair_absorption, srgb_to_linear
from hairc.runtime.pipeline import grow
from hairc.runtime.render import mitsuba as engine
from hairc.runtime.render import render as render_builtin
from hairc.runtime.strands import Strands
from hairc.runtime.streams import stage

HAS_MITSUBA = importlib.util.find_spec("mitsuba") is not None
needs_mitsuba = pytest.mark.skipif(
    not HAS_MITSUBA,
    reason="Mitsuba 3 is not installed (pip install 'hairc[mitsuba]'); the path tracer's "
    "rendering tests need it",
)

SCRIPT = """style tiny {{
    seed = 3
    hairs = {hairs}
    length = 12cm
    render {{
        size = (64, 64)
        supersample = 2
        hair_colour = {colour}
        hair_colour_variation = {variation}
        root_width = 1.5mm
        tip_width = 1.5mm
        coverage_hairs = 0
        shadows = false
        background = {background}
    }}
}}
"""


def _script(
    folder: Path,
    *,
    hairs: int = 300,
    colour: str = "melanin(1.3, 0.2)",
    variation: float = 0.0,
    transparent: bool = True,
) -> Path:
    path = folder / "tiny.hair"
    background = "transparent" if transparent else "#f0f0f0"
    text = SCRIPT.format(hairs=hairs, colour=colour, variation=variation, background=background)
    path.write_text(text)
    return path


def _style(path: Path) -> ir.Style:
    result = compile_target(str(path))
    assert result.style is not None, result.diagnostics
    return result.style


@pytest.fixture(scope="module")
def groom(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mitsuba")
    return grow(_style(_script(folder)))


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


# ---------------------------------------------------------------- without Mitsuba
def test_missing_mitsuba_exits_3_with_one_line_naming_the_extra(tmp_path, monkeypatch, capsys):
    """GIVEN Mitsuba that cannot be imported WHEN `hairc render --engine mitsuba` runs
    THEN it exits 3 before growing any hair, with one line on stderr that names the extra to
    install and code E9004, no traceback, and no picture."""
    monkeypatch.setitem(sys.modules, "mitsuba", None)  # `import mitsuba` raises ImportError

    def no_growing(*args, **kwargs):
        raise AssertionError("grew hair before finding that Mitsuba is missing")

    monkeypatch.setattr(runtime_pipeline, "grow", no_growing)
    out = tmp_path / "x.png"
    code = main(["render", str(_script(tmp_path)), "--engine", "mitsuba", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "pip install 'hairc[mitsuba]'" in err and "[E9004]" in err
    assert not out.exists()


def test_spp_without_the_path_tracer_is_a_usage_error(tmp_path, capsys):
    """GIVEN `--spp` with the built-in engine WHEN run THEN exit 2 naming the setting that
    the built-in renderer's samples are, and no picture."""
    out = tmp_path / "x.png"
    assert main(["render", str(_script(tmp_path)), "--spp", "8", "-o", str(out)]) == 2
    assert "render.supersample" in capsys.readouterr().err
    assert not out.exists()
    assert main(["render", str(_script(tmp_path)), "--engine", "cycles", "-o", str(out)]) == 2


def test_curve_file_holds_every_vertex_with_the_ends_doubled() -> None:
    """GIVEN strands of 2 and 3 vertices WHEN written as Mitsuba's curve text THEN each has
    its vertices with root and tip doubled (4 and 5 control points, the 4 a B-spline needs),
    a blank line after each, and positions and radii read back to 1e-8."""
    points = np.array([[0.1, -0.2, 0.3], [0.1, -0.25, 0.31], [-1.5, 2.0, 0.0],
                       [-1.5, 2.1, 0.0], [-1.5, 2.2, 1e-9]], dtype=np.float32)  # fmt: skip
    radii = np.array([4e-5, 1.5e-5, 5e-5, 4e-5, 3e-5], dtype=np.float32)
    offsets = np.array([0, 2, 5], dtype=np.int64)
    text = engine.curve_text(points, radii, offsets, np.array([0, 1], dtype=np.int64)).decode()
    strands = text.split("\n\n")
    assert strands[-1] == ""
    rows = [[[float(x) for x in line.split()] for line in s.splitlines()] for s in strands[:-1]]
    assert [len(r) for r in rows] == [4, 5]
    expect = [[0, 0, 1, 1], [2, 2, 3, 4, 4]]
    for got, index in zip(rows, expect, strict=True):
        want = np.concatenate([points[index], radii[index][:, None]], axis=1)
        np.testing.assert_allclose(np.array(got), want, atol=1e-8)
    assert len(set(len(line) for line in text.splitlines() if line)) == 1  # fixed width


def test_colour_groups_follow_the_builtin_jitter(groom) -> None:
    """GIVEN a groom whose colour has no jitter, then 20 % jitter WHEN grouped for the path
    tracer THEN no jitter is one group of exactly the hair's absorption; jitter gives 2..8
    groups whose colours lie within the jitter's reach of the hair colour (+-20 % brightness
    and +-10 % warmth, which moves the mean of a brown colour by at most 10 % of its red-blue
    spread), every strand in one."""
    settings = groom.style.render
    seeds = stage(groom.style.seed, "render")
    group, sigma = engine.colour_groups(groom.strands, settings, seeds)
    assert np.all(group == 0)
    np.testing.assert_array_equal(sigma, hair_absorption(settings)[None, :])
    jittered = dataclasses.replace(settings, hair_colour_variation=0.2)
    group, sigma = engine.colour_groups(groom.strands, jittered, seeds)
    assert 2 <= sigma.shape[0] <= engine.COLOUR_GROUPS
    assert group.shape == (groom.strands.count,) and set(group) == set(range(sigma.shape[0]))
    base = np.array(absorption_colour(tuple(hair_absorption(settings))))
    warmth = 0.1 * abs(base[0] - base[2]) / base.sum()
    low, high = 0.8 * (1.0 - warmth), 1.2 * (1.0 + warmth)
    for row in sigma:
        ratio = np.array(absorption_colour(tuple(row))) / base
        assert np.all(ratio > low - 1e-6) and np.all(ratio < high + 1e-6)
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-6)  # brightness only


# ---------------------------------------------------------------- with Mitsuba
def _both(groom, *, strands: bool = True, head: bool = True, spp: int = 16, settings=None):
    settings = settings or groom.style.render
    hair: Strands | None = groom.strands if strands else None
    body = groom.head if head else None
    seed = stage(groom.style.seed, "render")
    builtin = render_builtin(hair, body, settings, seed)
    traced = engine.render(hair, body, settings, seed, spp=spp)
    return builtin, traced


@needs_mitsuba
def test_the_head_is_framed_as_the_builtin_frames_it(groom) -> None:
    """GIVEN the head alone over a transparent background, seen from the three-quarter preset
    and in profile (the nose to one side) WHEN rendered by both engines THEN the silhouettes
    (alpha > 0.5) overlap with an IoU above 0.95: the same eye, target, up and vertical field
    of view; the profile's mirror image would not match."""
    for view in ("three_quarter", "left"):
        settings = dataclasses.replace(groom.style.render, camera=preset_camera(view))
        builtin, traced = _both(groom, strands=False, settings=settings)
        a, b = builtin[..., 3] > 0.5, traced[..., 3] > 0.5
        assert a.sum() > 400
        assert _iou(a, b) > 0.95, view
    assert _iou(a, b[:, ::-1]) < 0.85


@needs_mitsuba
def test_hair_is_hair_coloured_where_the_builtin_draws_hair(groom) -> None:
    """GIVEN the hair alone (brown melanin 1.3, 0.2), over a transparent background
    WHEN rendered by both engines THEN their coverage masks (alpha > 0.1) overlap with an
    IoU above 0.8 (0.95 here; the mirror image of one gives 0.47), and the path tracer's hair
    pixels are brown: red over green over blue."""
    builtin, traced = _both(groom, head=False, spp=32)
    a, b = builtin[..., 3] > 0.1, traced[..., 3] > 0.1
    assert a.sum() > 200
    assert _iou(a, b) > 0.8
    strong = traced[..., 3] > 0.3
    rgb = traced[strong, :3] / traced[strong, 3:4]
    r, g, b_ = rgb.mean(axis=0)
    assert r > g > b_ > 0.0


@needs_mitsuba
def test_more_eumelanin_is_darker_in_the_path_tracer(groom) -> None:
    """GIVEN the same groom with melanin 0.3 (blonde) and 4 (dark brown), head included
    WHEN path-traced THEN the hair pixels are darker with more eumelanin."""
    means = []
    for e in (0.3, 4.0):
        settings = dataclasses.replace(
            groom.style.render,
            hair_melanin=ir.Melanin(e, 0.0),
            hair_colour=ir.melanin.melanin_colour(e, 0.0),
        )
        traced = engine.render(groom.strands, None, settings, 1, spp=16)
        hair = traced[..., 3] > 0.3
        means.append(float((traced[hair, :3] / traced[hair, 3:4]).mean()))
    assert means[1] < 0.6 * means[0]


@needs_mitsuba
def test_same_groom_same_seed_same_picture(groom) -> None:
    """GIVEN the groom and head WHEN path-traced twice with one seed, and once with another
    THEN the first two are bit-identical and the third differs (noise is seeded)."""
    settings = groom.style.render
    one = engine.render(groom.strands, groom.head, settings, 5, spp=4)
    two = engine.render(groom.strands, groom.head, settings, 5, spp=4)
    other = engine.render(groom.strands, groom.head, settings, 6, spp=4)
    np.testing.assert_array_equal(one, two)
    assert not np.array_equal(one, other)


@needs_mitsuba
def test_the_cli_writes_the_picture_atomically_with_its_engine(tmp_path, monkeypatch) -> None:
    """GIVEN `hairc render --engine mitsuba --spp 4` of hair coloured #5a3a22 with a 10 %
    jitter (absorptions from the colour, in brightness groups), on an opaque background
    WHEN it succeeds THEN the PNG is opaque with the background's colour in its corner, has
    hair darker than the background, and names its engine and spp in its metadata; WHEN the
    write fails THEN exit 3 and neither the picture nor a temporary file is left behind."""
    script = _script(tmp_path, hairs=60, colour="#5a3a22", variation=0.1, transparent=False)
    out = tmp_path / "p.png"
    args = ["render", str(script), "--engine", "mitsuba", "--spp", "4", "-o", str(out)]
    assert main(args) == 0
    rgba, meta = image_io.read_image(out)
    assert rgba.shape == (64, 64, 4) and np.all(rgba[..., 3] == 1.0)
    background = srgb_to_linear((0xF0 / 255,) * 3)
    np.testing.assert_allclose(rgba[0, 0, :3], background, atol=2e-3)
    assert float(rgba[..., :3].min()) < 0.5 * float(background[0])
    assert meta["hairc:engine"] == "mitsuba" and meta["hairc:spp"] == "4"

    def broken(tmp, spec, data, ext, target):
        with open(tmp, "wb") as f:
            f.write(b"half a picture")
        raise OutputError("disk full", path=str(target))

    monkeypatch.setattr(image_io, "_write_oiio", broken)
    failed = tmp_path / "q.png"
    assert main([*args[:-1], str(failed)]) == 3
    assert not failed.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.png", "tiny.hair"]
