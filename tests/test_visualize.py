"""The paper's figures: a field slice (Fig. 4(c)), the length map (Fig. 4(b)), the regions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hairc import ir
from hairc.runtime import camera as cam
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.visualize import (
    NO_HAIR_COLOUR,
    field_slice_image,
    figure,
    length_map_image,
    palette,
    regions_image,
    viridis,
)
from meshes import uv_sphere


def figure_settings() -> ir.Render:
    return ir.Render(
        width=64,
        height=64,
        supersample=2,
        camera=cam.preset_camera("front"),
        lights=(ir.Light((0.0, 0.0, 1.0), (1.0, 1.0, 1.0), 0.7),),
        ambient=0.3,
        background=(1.0, 1.0, 1.0),
        transparent=False,
        hair_colour=(0.3, 0.2, 0.1),
        hair_colour_variation=0.0,
        root_width=80e-6,
        tip_width=30e-6,
        specular=0.0,
        shininess=10.0,
        head_colour=(0.8, 0.6, 0.5),
        scalp_colour=(0.8, 0.6, 0.5),
        shadows=True,
        shadow_resolution=128,
        coverage_hairs=0,
        tinted_specular=0.0,
        tinted_shift=0.0,
    )


# ---------------------------------------------------------------- field slices
def test_uniform_field_slice_is_one_colour_at_full_brightness():
    """GIVEN the uniform field (2, 0, 0)
    WHEN sliced over any plane
    THEN every pixel shows 0.5 + 0.5 x = (1, 0.5, 0.5) in display space at full brightness
    (the strength is everywhere the maximum), i.e. its sRGB decoding in linear RGB."""
    img = field_slice_image(
        lambda p: np.tile([2.0, 0.0, 0.0], (len(p), 1)),
        origin=(0, 0, 0),
        axis_u=(0, 0, 1),
        axis_v=(0, 1, 0),
        size=(0.4, 0.2),
        resolution=(20, 10),
    )
    assert img.shape == (10, 20, 3) and img.dtype == np.float32
    np.testing.assert_allclose(img, np.broadcast_to(srgb_to_linear([1, 0.5, 0.5]), img.shape))


def test_point_charge_slice_is_radial_and_fades_with_distance():
    """GIVEN the field of a point charge at the origin, p / |p|^3
    WHEN the plane z = 0 is sliced (u = x right, v = y up) at an odd resolution
    THEN right of the centre the hue is +x (1, .5, .5), above it +y (.5, 1, .5), to the
    left -x (0, .5, .5) (times the brightness), and the brightness falls monotonically
    from the centre outwards along the row, peaking at 1 next to the charge."""
    n = 41

    def charge(p):
        with np.errstate(invalid="ignore", divide="ignore"):  # the centre pixel is the charge
            return p / np.linalg.norm(p, axis=1, keepdims=True) ** 3

    img = field_slice_image(
        charge,
        origin=(0, 0, 0),
        axis_u=(1, 0, 0),
        axis_v=(0, 1, 0),
        size=(0.2, 0.2),
        resolution=(n, n),
    )
    display = np.where(img <= 0.0031308, 12.92 * img, 1.055 * img ** (1 / 2.4) - 0.055)
    c = n // 2
    right, up, left = display[c, c + 5], display[c - 5, c], display[c, c - 5]
    np.testing.assert_allclose(right / right[0], [1, 0.5, 0.5], atol=1e-4)
    np.testing.assert_allclose(up / up[1], [0.5, 1, 0.5], atol=1e-4)
    np.testing.assert_allclose(left[1:] / left[1], [1, 1], atol=1e-4)
    assert left[0] == pytest.approx(0.0, abs=1e-6)
    brightness = display[c, c + 1 :].max(axis=1)
    assert np.all(np.diff(brightness) < 0)
    assert display.max() == pytest.approx(1.0, abs=1e-5)


def test_slice_axes_orient_the_picture():
    """GIVEN the field F(p) = p and a plane through (0, 0, 0.5) spanned by u = z, v = x
    WHEN sliced
    THEN the top-left pixel samples origin - u/4 + v/4 x size: its hue is 0.5 + 0.5 x the
    direction of that point and its brightness log(1 + |F| / median) / log(1 + max / median)
    (image up is +v, right is +u)."""
    img = field_slice_image(
        lambda p: p,
        origin=(0, 0, 0.5),
        axis_u=(0, 0, 1),
        axis_v=(1, 0, 0),
        size=(0.2, 0.2),
        resolution=(2, 2),
    )
    top_left = np.array([0.05, 0.0, 0.45])
    d = top_left / np.linalg.norm(top_left)
    strengths = np.linalg.norm([[0.05, 0, 0.45], [0.05, 0, 0.55], [-0.05, 0, 0.45],
                                [-0.05, 0, 0.55]], axis=1)  # fmt: skip
    m = np.median(strengths)
    b = math.log1p(np.linalg.norm(top_left) / m) / math.log1p(strengths.max() / m)
    expected = srgb_to_linear((0.5 + 0.5 * d) * b)
    np.testing.assert_allclose(img[0, 0], expected, rtol=1e-5)


# ---------------------------------------------------------------- length map, regions
def _visible_root_pixels(settings: ir.Render, points: np.ndarray) -> np.ndarray:
    px, _ = cam.project(points, settings.camera, settings.width, settings.height)
    return np.floor(px).astype(int)


def test_length_map_colours_roots_by_length_and_hides_the_back():
    """GIVEN a sphere head seen from the front and four roots on it: three on the front
    with lengths 10, 20, 30 cm, one at the back (30 cm); and a front root with no hair
    WHEN the length map is drawn
    THEN the front roots show viridis(0), viridis(0.5), viridis(1) (linear), the bald root
    grey, the back root nothing (the head, not yellow, at its pixel: it is hidden) and the
    corners the white background."""
    s = figure_settings()
    r = 0.09
    front = [(x, y, math.sqrt(r * r - x * x - y * y)) for x, y in ((-0.04, 0.0), (0.0, 0.0),
             (0.04, 0.0), (0.0, 0.045))]  # fmt: skip
    back = [(0.0, -0.045, -math.sqrt(r * r - 0.045**2))]
    roots = np.array(front + back)
    lengths = np.array([0.1, 0.2, 0.3, 0.0, 0.3])
    img = length_map_image(uv_sphere(), roots, lengths, s, radius=2.0)
    px = _visible_root_pixels(s, roots)
    expected = srgb_to_linear(np.concatenate([viridis([0.0, 0.5, 1.0]), [NO_HAIR_COLOUR]]))
    for (x, y), colour in zip(px[:4], expected, strict=True):
        np.testing.assert_allclose(img[y, x], colour, atol=1e-5)
    hidden = img[px[4, 1], px[4, 0]]
    assert np.abs(hidden - srgb_to_linear(viridis(1.0))).max() > 0.2
    np.testing.assert_allclose(img[0, 0], [1.0, 1.0, 1.0], atol=1e-6)


def test_regions_image_uses_one_palette_colour_per_region():
    """GIVEN three front roots in regions 0, 1 and 2
    WHEN the regions image is drawn
    THEN each root's pixel shows its region's palette colour, all three distinct."""
    s = dataclasses.replace(figure_settings(), background=(0.0, 0.0, 0.0))
    r = 0.09
    roots = np.array([(x, 0.0, math.sqrt(r * r - x * x)) for x in (-0.04, 0.0, 0.04)])
    img = regions_image(uv_sphere(), roots, np.array([0, 1, 2]), s)
    px = _visible_root_pixels(s, roots)
    colours = [img[y, x] for x, y in px]
    for k, colour in enumerate(colours):
        np.testing.assert_allclose(colour, srgb_to_linear(palette(k)), atol=1e-5)
    assert len({tuple(np.round(c, 4)) for c in colours}) == 3


def test_viridis_runs_dark_blue_to_yellow():
    """GIVEN the viridis table
    WHEN sampled from 0 to 1
    THEN it starts at matplotlib's dark purple, ends at its yellow, and its luminance rises
    monotonically (a perceptual colormap)."""
    np.testing.assert_allclose(viridis(0.0), [0.267004, 0.004874, 0.329415])
    np.testing.assert_allclose(viridis(1.0), [0.993248, 0.906157, 0.143936])
    lum = srgb_to_linear(viridis(np.linspace(0, 1, 50))) @ [0.2126, 0.7152, 0.0722]
    assert np.all(np.diff(lum) > 0)


def test_figures_of_a_compiled_style():
    """GIVEN the stdlib default style compiled with 300 hairs and a 48 x 48 picture
    WHEN the CLI's three figures are made, and an unknown one is asked for
    THEN each is linear RGB of the render size; the regions figure shows the first region's
    palette colour; an unknown figure raises ValueError."""
    from hairc.compiler.pipeline import compile_target

    result = compile_target("stdlib:default", settings=["hairs=300", "render.size=(48, 48)"])
    style = result.style
    assert style is not None
    for what in ("field", "lengths", "regions"):
        img = figure(style, what)
        assert img.shape == (48, 48, 3) and img.dtype == np.float32
        assert np.all(np.isfinite(img)) and img.min() >= 0.0
    regions = figure(style, "regions")
    target = srgb_to_linear(palette(0))
    assert np.any(np.all(np.abs(regions - target) < 1e-4, axis=-1))
    with pytest.raises(ValueError, match="unknown figure"):
        figure(style, "curls")
