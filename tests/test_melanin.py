"""Hair colour by melanin (Chiang et al. 2016): the language, the IR, the colour mapping, and
the readers of the IR's colour (the built-in renderer, the exporters)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from hairc import codes, ir
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.ir.melanin import (
    absorption_colour,
    colour_absorption,
    melanin_absorption,
    melanin_colour,
)
from hairc.runtime.colour import (
    absorption_colours,
    colour_absorptions,
    hair_absorption,
    srgb_to_linear,
)
from hairc.runtime.image_io import read_image


def _style(tmp_path: Path, render: str, hairs: int = 20) -> ir.Style:
    path = tmp_path / "m.hair"
    path.write_text(f"style m {{\n    hairs = {hairs}\n    render {{ {render} }}\n}}\n")
    result = compile_target(str(path))
    assert result.style is not None, result.diagnostics
    return result.style


# ---------------------------------------------------------------- the mapping
def test_more_eumelanin_is_darker_in_every_channel() -> None:
    """GIVEN eumelanin concentrations 0, 0.3 (blonde), 1.3 (brown), 3, 8 (black)
    WHEN mapped to sRGB hair colours THEN every channel falls as the concentration rises,
    zero melanin is white and 8 is near black."""
    colours = [melanin_colour(e, 0.0) for e in (0.0, 0.3, 1.3, 3.0, 8.0)]
    for darker, lighter in zip(colours[1:], colours[:-1], strict=True):
        assert all(d < c for d, c in zip(darker, lighter, strict=True))
    assert colours[0] == (1.0, 1.0, 1.0)
    assert max(colours[-1]) < 0.01


def test_pheomelanin_reddens() -> None:
    """GIVEN a fixed eumelanin and rising pheomelanin WHEN mapped THEN red gains on green and
    blue (pheomelanin absorbs blue most), and the hair never gets brighter."""
    reds = []
    for p in (0.0, 0.5, 1.0, 2.0):
        r, g, b = absorption_colour(melanin_absorption(0.3, p))
        reds.append((r / g, r / max(b, 1e-300), r))
    for later, earlier in zip(reds[1:], reds[:-1], strict=True):
        assert later[0] > earlier[0] and later[1] > earlier[1] and later[2] <= earlier[2]


def test_the_colour_mapping_inverts_chiangs_fit() -> None:
    """GIVEN absorptions of melanin mixes WHEN mapped to a colour and back through Chiang et
    al.'s Eq. 9 (scalar and array forms) THEN the absorption comes back, and the scalar and
    array forms agree."""
    for e, p in ((0.0, 0.0), (0.3, 0.1), (1.3, 0.2), (2.5, 1.5)):
        sigma = melanin_absorption(e, p)
        colour = absorption_colour(sigma)
        np.testing.assert_allclose(colour_absorption(colour), sigma, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(absorption_colours(sigma), colour, rtol=1e-12)
        np.testing.assert_allclose(colour_absorptions(colour), sigma, rtol=1e-9, atol=1e-12)
    # the documented numbers: sigma_a = e (0.419, 0.697, 1.37) + p (0.187, 0.4, 1.05)
    np.testing.assert_allclose(melanin_absorption(1.0, 1.0), (0.606, 1.097, 2.42))


# ---------------------------------------------------------------- the language and the IR
def test_melanin_compiles_to_pigments_and_their_colour(tmp_path: Path) -> None:
    """GIVEN `hair_colour = melanin(eumelanin: 1.3, pheomelanin: 0.2)` WHEN compiled THEN the
    IR holds the pigments and their sRGB colour (so every reader has a colour), the scalp
    colour is derived from that colour, and the IR reads back equal from its JSON."""
    style = _style(tmp_path, "hair_colour = melanin(eumelanin: 1.3, pheomelanin: 0.2)")
    render = style.render
    assert render.hair_melanin == ir.Melanin(eumelanin=1.3, pheomelanin=0.2)
    assert render.hair_colour == melanin_colour(1.3, 0.2)
    expected_scalp = tuple(
        0.35 * h + 0.65 * c for h, c in zip(render.head_colour, render.hair_colour, strict=True)
    )
    assert render.scalp_colour == pytest.approx(expected_scalp)
    assert ir.from_json(ir.to_json(style)) == style
    hex_style = _style(tmp_path, "hair_colour = #5a3a22")
    assert hex_style.render.hair_melanin is None
    assert hex_style.render.hair_colour == (0x5A / 255, 0x3A / 255, 0x22 / 255)


def test_melanin_takes_positional_and_default_arguments(tmp_path: Path) -> None:
    """GIVEN melanin(1.3), melanin(1.3, 0.2) and a bare `melanin` WHEN compiled THEN a missing
    concentration is 0 (bare `melanin`: white hair)."""
    assert _style(tmp_path, "hair_colour = melanin(1.3)").render.hair_melanin == ir.Melanin(
        1.3, 0.0
    )
    two = _style(tmp_path, "hair_colour = melanin(1.3, 0.2)").render
    assert two.hair_melanin == ir.Melanin(1.3, 0.2)
    bare = _style(tmp_path, "hair_colour = melanin").render
    assert bare.hair_melanin == ir.Melanin(0.0, 0.0) and bare.hair_colour == (1.0, 1.0, 1.0)


@pytest.mark.parametrize(
    "value, code, column",
    [
        ("melanin(eumelanin: -1)", codes.VALUE_OUT_OF_RANGE, 47),
        ("melanin(pheomelanin: 2cm)", codes.WRONG_UNIT, 49),
        ("melanin(redness: 1)", codes.UNKNOWN_ARGUMENT, 36),
        ("melanin(1, 2, 3)", codes.TOO_MANY_POSITIONAL, 42),
        ("light(direction: (0, 1, 0))", codes.WRONG_TYPE, 28),
    ],
)
def test_bad_melanin_gets_a_positioned_diagnostic(tmp_path, value, code, column) -> None:
    """GIVEN a negative concentration, a unit, an unknown argument, too many positional ones,
    or another constructor WHEN checked THEN one error with its code, at the offending value
    on line 3 of the script."""
    path = tmp_path / "bad.hair"
    path.write_text(f"style m {{\n    hairs = 20\n    render {{ hair_colour = {value} }}\n}}\n")
    result = compile_target(str(path))
    assert result.style is None
    errors = [d for d in result.diagnostics if d.severity == "error"]
    assert [d.code for d in errors] == [code]
    assert (errors[0].span.line, errors[0].span.col) == (3, column)


def test_the_ir_reader_refuses_bad_melanin(tmp_path: Path) -> None:
    """GIVEN the IR of a melanin style WHEN its eumelanin is made negative, or its hair colour
    is changed so it is no longer the melanin's THEN from_json refuses it at that value."""
    style = _style(tmp_path, "hair_colour = melanin(1.3, 0.2)")
    data = json.loads(ir.to_json(style))
    data["render"]["hair_melanin"]["eumelanin"] = -0.5
    with pytest.raises(ir.IRError) as bad:
        ir.from_json(json.dumps(data, indent=2), "m.ir.json")
    assert "render.hair_melanin.eumelanin" in bad.value.diagnostic.message
    data = json.loads(ir.to_json(style))
    data["render"]["hair_colour"] = [0.5, 0.4, 0.3]
    with pytest.raises(ir.IRError) as bad:
        ir.from_json(json.dumps(data, indent=2), "m.ir.json")
    assert "render.hair_colour" in bad.value.diagnostic.message
    assert "hair_melanin" in bad.value.diagnostic.message


# ---------------------------------------------------------------- readers of the colour
def test_the_path_tracers_absorption_round_trips_through_the_ir_colour(tmp_path) -> None:
    """GIVEN a melanin style, and a #rrggbb style whose colour is that melanin's sRGB colour
    WHEN the runtime asks for the hair's absorption THEN the first is the melanin's exactly
    and the second the same to within the IR colour's 6 decimals."""
    melanin = _style(tmp_path, "hair_colour = melanin(1.3, 0.2)").render
    sigma = melanin_absorption(1.3, 0.2)
    np.testing.assert_array_equal(hair_absorption(melanin), sigma)
    plain = dataclasses.replace(melanin, hair_melanin=None)
    np.testing.assert_allclose(hair_absorption(plain), sigma, rtol=2e-3)


def test_the_builtin_renderer_draws_melanin_hair_darker_with_more_eumelanin(tmp_path) -> None:
    """GIVEN a style rendered with melanin 0.3 (blonde) and 8 (black), nothing else changed (no
    highlight, a fixed scalp colour) WHEN rendered by the built-in renderer THEN the hair
    pixels (where the two pictures differ) are darker with more eumelanin, and no pixel is
    lighter."""
    means = []
    pictures = []
    for e in (0.3, 8.0):
        out = tmp_path / f"m{e}.exr"
        script = tmp_path / f"m{e}.hair"
        script.write_text(
            "style m {\n    hairs = 400\n    render {\n"
            f"        hair_colour = melanin(eumelanin: {e})\n        size = (64, 64)\n"
            "        supersample = 1\n        root_width = 1mm\n        tip_width = 1mm\n"
            "        shadows = false\n        specular = 0\n        scalp_colour = #806050\n"
            "    }\n}\n"
        )
        assert main(["render", str(script), "-o", str(out)]) == 0
        pictures.append(read_image(out)[0][..., :3])
    blonde, black = pictures
    differ = np.abs(blonde - black).sum(axis=2) > 1e-3
    assert differ.sum() > 50
    assert np.all(black <= blonde + 1e-6)  # no pixel lighter, background and skin the same
    for picture in pictures:
        means.append(float(picture[differ].mean()))
    assert means[1] < means[0] and float(np.max(blonde - black)) > 0.05


def test_exports_colour_melanin_hair_with_its_colour(tmp_path: Path) -> None:
    """GIVEN a melanin style without colour jitter WHEN built to .glb THEN every hair vertex's
    COLOR_0 is the linear colour of that melanin."""
    script = tmp_path / "m.hair"
    script.write_text(
        "style m {\n    hairs = 20\n    render {\n"
        "        hair_colour = melanin(0.3, 0.5)\n        hair_colour_variation = 0\n    }\n}\n"
    )
    out = tmp_path / "m.glb"
    assert main(["build", str(script), "-o", str(out)]) == 0
    doc = pygltflib.GLTF2().load(str(out))
    blob = doc.binary_blob()
    hair = next(m for m in doc.meshes if m.name == "hair").primitives[0]
    acc = doc.accessors[hair.attributes.COLOR_0]
    view = doc.bufferViews[acc.bufferView]
    rgba = np.frombuffer(blob, np.uint16, acc.count * 4, view.byteOffset).reshape(-1, 4)
    expected = srgb_to_linear(melanin_colour(0.3, 0.5))
    np.testing.assert_allclose(rgba[:, :3] / 65535.0, np.tile(expected, (acc.count, 1)),
                               atol=1 / 65535)  # fmt: skip
    assert math.isclose(rgba[0, 3] / 65535.0, 1.0)
