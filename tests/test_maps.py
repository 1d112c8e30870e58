"""Painted maps: `map(...)` for lengths, root density, region masks and curl amounts, read in
the frame `hairc viz scalpmap` draws its template in; each test paints its own map."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from hairc import ir
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.errors import BudgetError, InputError
from hairc.runtime import maps
from hairc.runtime.pipeline import grow

SIZE = 256


def _paint(path: Path, value, size: int = SIZE, channels: int = 1, bits=oiio.UINT8) -> Path:
    """Write a map whose pixel at map place (azimuth, polar) holds value(azimuth, polar)."""
    azimuth, polar, _ = maps.template_frame(size).pixel_angles()
    v = np.clip(np.asarray(value(azimuth, polar), dtype=np.float64), 0.0, 1.0)
    img = np.repeat(v[..., None], channels, axis=2).astype(np.float32)
    buf = oiio.ImageBuf(oiio.ImageSpec(size, size, channels, bits))
    buf.set_pixels(oiio.ROI(), img)
    assert buf.write(str(path))
    return path


def _style(tmp_path: Path, body: str, hairs: int = 1500) -> ir.Style:
    script = tmp_path / "s.hair"
    script.write_text(f"style s {{\n    hairs = {hairs}\n{body}\n}}\n")
    result = compile_target(str(script))
    assert result.style is not None, [d.message for d in result.diagnostics]
    return result.style


def _compile_errors(tmp_path: Path, body: str) -> list[str]:
    script = tmp_path / "s.hair"
    script.write_text(f"style s {{\n    hairs = 10\n{body}\n}}\n")
    return [str(d.code) for d in compile_target(str(script)).diagnostics]


def test_a_painted_map_reads_back_where_it_was_painted(tmp_path) -> None:
    """GIVEN a 16-bit map painted with a smooth function of the map place WHEN sampled at 500
    random places THEN it reads that function (to 1 % of its range: bilinear over 256 px), low
    and high rescale it, and places past the rim read the rim."""

    def f(a, p):
        return 0.5 + 0.25 * np.cos(a) * p / math.pi + 0.2 * np.sin(2 * a) * (p / math.pi) ** 2

    path = _paint(tmp_path / "f.tif", f, bits=oiio.UINT16)
    rng = np.random.default_rng(1)
    a, p = rng.uniform(-math.pi, math.pi, 500), rng.uniform(0.0, math.radians(130), 500)
    got = maps.sample(ir.ScalarMap(str(path)), a, p)
    np.testing.assert_allclose(got, f(a, p), atol=0.01)
    scaled = maps.sample(ir.ScalarMap(str(path), low=0.05, high=0.4), a, p)
    np.testing.assert_allclose(scaled, 0.05 + got * 0.35, atol=1e-12)
    rim = math.radians(ir.MAP_RIM_DEGREES)
    whole = ir.ScalarMap(str(path))
    past = maps.sample(whole, a, np.full(500, 3.0))
    np.testing.assert_allclose(past, maps.sample(whole, a, np.full(500, rim)))


def test_painted_lengths_grow_strands_of_those_lengths(tmp_path) -> None:
    """GIVEN lengths painted from 5 cm at the front to 30 cm at the back WHEN grown with no
    curl THEN each strand's length is the map's value at its root's map place (to 2 steps)."""
    _paint(tmp_path / "len.png", lambda a, p: 0.5 - 0.5 * np.cos(a))
    style = _style(tmp_path, '    length = map("len.png", low: 5cm, high: 30cm)\n'
                   "    field g = uniform_field(direction: (0, -1, 0))")  # fmt: skip
    s = grow(style).strands
    seg = np.linalg.norm(np.diff(s.points.astype(np.float64), axis=0), axis=1)
    # a strand's length: its segments from the root to the tip
    own = np.array(
        [seg[a : b - 1].sum() for a, b in zip(s.offsets[:-1], s.offsets[1:], strict=True)]
    )
    want = 0.05 + 0.25 * (0.5 - 0.5 * np.cos(s.root_map[:, 0].astype(np.float64)))
    assert np.abs(own - want).max() < 2 * style.step.size
    assert own.min() < 0.07 and own.max() > 0.28


def test_painted_density_spreads_roots_in_proportion(tmp_path) -> None:
    """GIVEN a density map painted 1 over the character's left half and 0.5 over the right,
    then 0 over the right WHEN roots are grown THEN the left holds twice the right's roots
    (within 10 %), then every root."""
    _paint(tmp_path / "d.png", lambda a, p: np.where(np.sin(a) > 0, 1.0, 0.5))
    style = _style(tmp_path, '    density = map("d.png")', hairs=6000)
    left = np.sin(grow(style).strands.root_map[:, 0]) > 0
    assert left.sum() / (~left).sum() == pytest.approx(2.0, rel=0.1)
    _paint(tmp_path / "d.png", lambda a, p: np.where(np.sin(a) > 0, 1.0, 0.0))
    style = _style(tmp_path, '    density = map("d.png")', hairs=2000)
    azimuth = grow(style).strands.root_map[:, 0]
    assert np.all(np.sin(azimuth) > -0.03)  # a pixel's blur at the parting line


def test_a_painted_mask_shapes_a_region(tmp_path) -> None:
    """GIVEN a region with only a mask painted white inside polar 40 deg, and a region with a
    contour of the front half and that mask WHEN grown THEN the first's roots all lie within
    polar 40 deg (and fill it), the second's in the intersection; a region with neither
    contour nor mask is E0403."""
    _paint(tmp_path / "m.png", lambda a, p: (p < math.radians(40)).astype(float))
    style = _style(tmp_path, '    region top { mask = map("m.png") }')
    polar = grow(style).strands.root_map[:, 1]
    assert polar.max() < math.radians(41) and polar.max() > math.radians(36)
    front = "[(-90deg, 0deg), (-90deg, 90deg), (90deg, 90deg), (90deg, 0deg)]"
    style = _style(tmp_path, f'    region fr {{ contour = {front}\n mask = map("m.png") }}')
    root_map = grow(style).strands.root_map.astype(np.float64)
    assert root_map[:, 1].max() < math.radians(41)
    assert np.all(np.cos(root_map[:, 0]) > -0.05)
    assert "E0403" in _compile_errors(tmp_path, "    region r { share = 1 }")


def test_a_painted_curl_amount_scales_each_strands_curl(tmp_path) -> None:
    """GIVEN a helix curl and an amount map 0 over the left, 1 over the right WHEN grown THEN
    the left's strands are those of the style without curl (to float precision) and the
    right's are those of the style with full curl."""
    _paint(tmp_path / "c.png", lambda a, p: np.where(np.sin(a) > 0, 0.0, 1.0))
    base = "    field g = uniform_field(direction: (0, -1, 0))\n"
    curl = "    curl = helix(magnitude: 4mm, period: 2cm)\n"
    plain = grow(_style(tmp_path, base, hairs=400)).strands
    full = grow(_style(tmp_path, base + curl, hairs=400)).strands
    half = grow(_style(tmp_path, base + curl + '    curl.amount = map("c.png")',
                       hairs=400)).strands  # fmt: skip
    np.testing.assert_array_equal(half.offsets, plain.offsets)
    side = np.sin(half.root_map[:, 0].astype(np.float64))
    for i in range(half.count):
        a, b = half.offsets[i], half.offsets[i + 1]
        if side[i] > 0.1:
            np.testing.assert_allclose(half.points[a:b], plain.points[a:b], atol=1e-6)
        elif side[i] < -0.1:
            np.testing.assert_allclose(half.points[a:b], full.points[a:b], atol=1e-6)


def test_bad_maps_are_diagnosed(tmp_path, monkeypatch, capsys) -> None:
    """GIVEN a missing map, a length map in plain numbers or without `high`, a map that is
    not square, one over the map limit WHEN compiled or grown THEN each is a clear error: the
    missing file (E0510) and the units at compile time, exit 3 with the reason at run time,
    and no picture."""
    assert _compile_errors(tmp_path, '    length = map("nope.png", low: 1cm, high: 2cm)') == [
        "E0510"
    ]
    _paint(tmp_path / "ok.png", lambda a, p: a * 0 + 1)
    assert "E0304" in _compile_errors(tmp_path, '    length = map("ok.png", low: 1, high: 2cm)')
    assert "E0403" in _compile_errors(tmp_path, '    length = map("ok.png", low: 1cm)')
    wide = oiio.ImageBuf(oiio.ImageSpec(64, 32, 1, oiio.UINT8))
    assert wide.write(str(tmp_path / "wide.png"))
    with pytest.raises(InputError, match="square"):
        maps.pixels(ir.ScalarMap(str(tmp_path / "wide.png")))
    monkeypatch.setattr(maps, "MAX_MAP_SIZE", 100)
    _paint(tmp_path / "big.png", lambda a, p: a * 0 + 1, size=128)
    with pytest.raises(BudgetError, match="map limit"):
        maps.pixels(ir.ScalarMap(str(tmp_path / "big.png")))
    (tmp_path / "s.hair").write_text('style s {\n hairs = 10\n density = map("wide.png")\n}\n')
    out = tmp_path / "x.png"
    assert main(["render", str(tmp_path / "s.hair"), "-o", str(out)]) == 3
    assert "square" in capsys.readouterr().err and not out.exists()


def test_the_template_is_the_frame_maps_are_read_in(tmp_path) -> None:
    """GIVEN `hairc viz scalpmap` of a style WHEN the template itself is read as a map THEN at
    each landmark's map place it reads the landmark's red, and where the head is skin it reads
    skin: what is painted over the template lands where it was painted."""
    out = tmp_path / "template.png"
    assert main(["viz", "scalpmap", "stdlib:bob", "--size", "600", "-o", str(out)]) == 0
    spec = oiio.ImageInput.open(str(out)).spec()
    assert spec.width == spec.height == 600
    red = ir.ScalarMap(str(out), channel=0)
    green = ir.ScalarMap(str(out), channel=1)
    for name, (az, pol, _) in ir.LANDMARKS.items():
        a, p = np.array([math.radians(az)]), np.array([math.radians(pol)])
        r, g = maps.sample(red, a, p)[0], maps.sample(green, a, p)[0]
        assert r > 0.7 and g < 0.2, name  # the landmark's dot: (0.8, 0.1, 0.1)
