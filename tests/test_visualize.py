"""The paper's figures: the regions (Fig. 4(a)), the length map (Fig. 4(b)), field slices
(Fig. 4(c)), and what they are drawn with (the bitmap font, lines, legends, field lines)."""

from __future__ import annotations

import dataclasses
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from hairc import ir
from hairc.cli import main
from hairc.errors import BudgetError
from hairc.runtime import camera as cam
from hairc.runtime.colour import linear_to_srgb, srgb_to_linear
from hairc.runtime.figures import (
    MAX_FIGURE_PIXELS,
    MIN_PANEL_SIZE,
    FigureOptions,
    SlicePlane,
    draw,
    field_slice,
    font,
    legends,
)
from hairc.runtime.figures.colormaps import direction_colour, hsv_to_rgb, rgb_hue
from hairc.runtime.figures.length_map import length_colours
from hairc.runtime.figures.streamlines import evenly_spaced_lines
from hairc.runtime.image_io import read_image
from hairc.runtime.visualize import (
    NO_HAIR_COLOUR,
    draw_figure,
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


@cache
def compiled(target: str, *settings: str) -> ir.Style:
    from hairc.compiler.pipeline import compile_target

    style = compile_target(target, settings=list(settings)).style
    assert style is not None
    return style


def display(linear: np.ndarray) -> np.ndarray:
    return linear_to_srgb(np.asarray(linear, dtype=np.float64))


# ---------------------------------------------------------------- the direction colours
def test_direction_colours_are_hsv_of_angle_fraction_and_brightness():
    """GIVEN in-plane angles, in-plane fractions and brightnesses
    WHEN coloured
    THEN the hue read back is the angle in turns, a vector straight through the plane is grey
    (saturation 0) and the brightest channel is the brightness (HSV value)."""
    angle = np.linspace(0.0, 2.0 * math.pi, 37)[:-1]
    rgb = direction_colour(angle, 1.0, 0.8)
    np.testing.assert_allclose(rgb_hue(rgb), angle / (2.0 * math.pi), atol=1e-9)
    np.testing.assert_allclose(rgb.max(axis=-1), 0.8)
    np.testing.assert_allclose(direction_colour(1.0, 0.0, 0.5), [0.5, 0.5, 0.5])
    np.testing.assert_allclose(hsv_to_rgb(0.0, 1.0, 1.0), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(hsv_to_rgb(1.0 / 3.0, 1.0, 1.0), [0.0, 1.0, 0.0], atol=1e-12)


# ---------------------------------------------------------------- field slices (Fig. 4(c))
def test_uniform_field_slice_is_one_hue_at_full_brightness():
    """GIVEN the uniform field 2 (cos 30, sin 30, 0)
    WHEN the plane z = 0 is sliced (u = x right, v = y up)
    THEN every pixel is the same colour: hue 30 degrees, fully saturated (the field lies in
    the plane), at full brightness (its strength is everywhere the 99th percentile)."""
    f = 2.0 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])
    img = field_slice_image(
        lambda p: np.tile(f, (len(p), 1)),
        origin=(0, 0, 0),
        axis_u=(1, 0, 0),
        axis_v=(0, 1, 0),
        size=(0.4, 0.2),
        resolution=(20, 10),
    )
    assert img.shape == (10, 20, 3) and img.dtype == np.float32
    assert np.all(img == img[0, 0])
    np.testing.assert_allclose(rgb_hue(display(img[0, 0])), 30.0 / 360.0, atol=2e-3)
    np.testing.assert_allclose(display(img[0, 0]).max(), 1.0, atol=1e-6)
    np.testing.assert_allclose(display(img[0, 0]).min(), 0.0, atol=1e-6)


def _charge(centre):
    c = np.asarray(centre, dtype=np.float64)

    def field(p):
        d = p - c
        with np.errstate(invalid="ignore", divide="ignore"):
            return d / np.linalg.norm(d, axis=1, keepdims=True) ** 3

    return field


def test_point_charge_slice_is_radial_and_fades_with_distance():
    """GIVEN the field of a point charge, (p - c) / |p - c|^3, at c = (0.02, -0.01, 0)
    WHEN the plane z = 0 is sliced (u = x right, v = y up)
    THEN at every pixel the hue is the angle of the vector from the charge to the pixel's
    point (the field is radial), and the brightness falls monotonically with the distance
    from the charge along a row, from full (clipped) beside it."""
    n = 61
    c = (0.02, -0.01, 0.0)
    img = field_slice_image(_charge(c), (0, 0, 0), (1, 0, 0), (0, 1, 0), (0.3, 0.3), (n, n))
    rgb = display(img)
    su = ((np.arange(n) + 0.5) / n - 0.5) * 0.3
    sv = (0.5 - (np.arange(n) + 0.5) / n) * 0.3
    dx = su[None, :] - c[0]
    dy = sv[:, None] - c[1]
    far = np.hypot(dx, dy) > 0.01
    expected = np.mod(np.arctan2(dy, dx) / (2 * math.pi), 1.0)
    got = rgb_hue(rgb)
    error = np.abs((got - expected + 0.5) % 1.0 - 0.5)  # distance on the hue circle
    assert error[far].max() < 0.004
    row = int(round((0.5 - c[1] / 0.3) * n - 0.5))
    col = int(round((c[0] / 0.3 + 0.5) * n - 0.5))
    value = rgb[row, col + 1 :].max(axis=1)
    assert value[0] == pytest.approx(1.0)  # beside the charge: the 99th percentile and more
    assert np.all(np.diff(value) <= 0) and np.all(np.diff(value[value < 1 - 1e-6]) < 0)


def test_slice_axes_orient_the_picture():
    """GIVEN the field F(p) = p and a plane through (0, 0, 0.5) spanned by u = z, v = x
    WHEN sliced at 2 x 2 pixels
    THEN the top-left pixel samples origin - u/4 + v/4 of the size (image up is +v, right is
    +u): its vector (0.05, 0, 0.45) points along +v by 0.05 and +u by 0.45, so its hue is
    atan2(0.05, 0.45) and its saturation the in-plane fraction, 1 (normal y: 0)."""
    img = field_slice_image(lambda p: p, (0, 0, 0.5), (0, 0, 1), (1, 0, 0), (0.2, 0.2), (2, 2))
    rgb = display(img[0, 0])
    assert rgb_hue(rgb) == pytest.approx(math.atan2(0.05, 0.45) / (2 * math.pi), abs=2e-3)
    assert rgb.min() == pytest.approx(0.0, abs=1e-6)


def test_brightness_is_a_log_scale_clipped_at_the_percentile():
    """GIVEN strengths with median m and 99th percentile s99
    WHEN turned into brightness
    THEN b = log(1 + s / m) / log(1 + s99 / m), 0 at 0, 1 at s99 and beyond."""
    s = np.array([0.0, 0.5, 1.0, 2.0, 4.0, 100.0])
    m, ref = 1.0, 4.0
    b = field_slice.brightness(s, m, ref)
    np.testing.assert_allclose(b[:5], np.log1p(s[:5] / m) / math.log1p(ref / m))
    assert b[0] == 0.0 and b[4] == pytest.approx(1.0) and b[5] == 1.0
    strengths = np.concatenate([np.zeros(10), np.linspace(1, 100, 100)])
    med, p99 = field_slice.strength_scale(strengths)
    assert med == pytest.approx(50.5) and p99 == pytest.approx(np.percentile(strengths[10:], 99))


def test_head_section_is_where_the_mesh_crosses_the_plane():
    """GIVEN a sphere mesh of radius 9 cm at the origin and the slice x = 3 cm
    WHEN its cross-section is taken
    THEN every segment end lies on the mesh's edges where they cross the plane: within the
    sphere's chord sag of the circle of radius sqrt(9^2 - 3^2) cm about the plane's centre;
    the segments close into a loop (every end shared by two segments); and the pixels inside
    are those well within the circle (even-odd)."""
    sphere = uv_sphere(0.09, rings=48, sectors=96)
    grid = field_slice.SliceGrid(
        np.array([0.03, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]),
        (0.25, 0.25), (200, 200),
    )  # fmt: skip
    seg = field_slice.head_section(sphere, grid)
    assert len(seg) > 50
    ends = seg.reshape(-1, 2)
    px_per_m = 200 / 0.25
    r = math.sqrt(0.09**2 - 0.03**2) * px_per_m
    dist = np.hypot(ends[:, 0] - 100, ends[:, 1] - 100)
    assert np.all(dist <= r + 1e-6) and np.all(dist > r * 0.995)
    _, counts = np.unique(np.round(ends, 9), axis=0, return_counts=True)
    assert np.all(counts == 2)
    inside = field_slice.section_inside(seg, grid.shape)
    yy, xx = np.mgrid[0:200, 0:200]
    d = np.hypot(xx + 0.5 - 100, yy + 0.5 - 100)
    assert np.all(inside[d < r - 1.5]) and not np.any(inside[d > r + 0.5])


def test_field_figure_of_a_charge_shows_it_radial_with_the_head_outlined():
    """GIVEN a style whose only primitive is a point charge 18 cm in front of the built-in
    head, and the sagittal slice
    WHEN the field figure is drawn
    THEN on the slice, around the charge, the hue is the in-plane angle of the vector from
    the charge (radial) and the brightness falls with the distance; the head's
    cross-section is outlined: the outline's colour appears only within the line's width of
    the mesh's crossing segments, and along every one of them; the charge is named."""
    style = _charge_style()
    fig = draw_figure(style, "field", FigureOptions(size=240))
    panel = fig.marks["panels"][0]
    grid: field_slice.SliceGrid = panel["grid"]
    charge = np.array([0.0, 0.05, 0.18])
    x0, y0, x1, y1 = panel["box"]
    rgb = display(panel["colours"])
    cx, cy = grid.to_pixels(charge)
    ang = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    for radius in (15.0, 30.0):
        xs = (cx + radius * np.cos(ang)).astype(int)
        ys = (cy - radius * np.sin(ang)).astype(int)
        ok = (xs >= 0) & (xs < 240) & (ys >= 0) & (ys < 240) & ~panel["inside"][ys, xs]
        pts = grid.points()[ys, xs]
        d = pts - charge
        want = np.mod(np.arctan2(d @ grid.v, d @ grid.u) / (2 * math.pi), 1.0)
        err = np.abs((rgb_hue(rgb[ys, xs]) - want + 0.5) % 1.0 - 0.5)
        assert ok.sum() > 12 and err[ok].max() < 0.01
    near = rgb[int(cy), int(cx) + 8 : int(cx) + 40].max(axis=1)
    assert np.all(np.diff(near) <= 1e-9) and near[0] > near[-1]
    assert [n for n, _, _ in panel["named"]] == ["charge"]
    # the outline
    tile = fig.image[y0:y1, x0:x1]
    outline = np.all(np.abs(tile - draw.linear(field_slice.HEAD_OUTLINE)) < 0.02, axis=-1)
    seg = panel["outline"]
    assert outline.sum() > 100
    ys, xs = np.nonzero(outline)
    pix = np.stack([xs + 0.5, ys + 0.5], axis=1)
    assert _distance_to_segments(pix, seg).max() < 1.5
    diff = np.abs(tile - draw.linear(field_slice.HEAD_OUTLINE)).max(axis=-1)
    for x, y in 0.5 * (seg[:, :2] + seg[:, 2:]):  # every segment is drawn
        i, j = int(y), int(x)
        assert diff[max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2].min() < 0.25


def _distance_to_segments(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    a, b = seg[None, :, :2], seg[None, :, 2:]
    p = points[:, None, :]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(axis=1)


@cache
def _charge_style() -> ir.Style:
    import tempfile

    text = (
        "style s {\n hairs = 100\n length = 10cm\n"
        " field charge = point_charge(strength: 1, falloff: smooth(s0: 1, s1: 0, r0: 2cm,"
        " r1: 40cm), transform: translate((0, 5cm, 18cm)))\n}\n"
    )
    folder = Path(tempfile.mkdtemp())
    (folder / "s.hair").write_text(text)
    return compiled(str(folder / "s.hair"))


def test_field_figure_slices_through_the_centroid_or_an_offset_and_names_the_planes():
    """GIVEN the default style
    WHEN three slices are asked for, x, y through the scalp centroid and z = 5 cm, with lines
    THEN there are three square panels side by side, their planes where asked, each with
    field lines (polylines inside the panel and off the head)."""
    style = compiled("stdlib:default", "hairs=300")
    planes = (SlicePlane("x"), SlicePlane("y"), SlicePlane("z", 0.05))
    fig = draw_figure(style, "field", FigureOptions(size=160, planes=planes, lines=True))
    boxes = [p["box"] for p in fig.marks["panels"]]
    assert all(b[2] - b[0] == 160 and b[3] - b[1] == 160 for b in boxes)
    assert boxes[0][2] < boxes[1][0] < boxes[1][2] < boxes[2][0]
    grids = [p["grid"] for p in fig.marks["panels"]]
    from hairc.runtime.head import load_head
    from hairc.runtime.scalp import scalp_frame

    c = scalp_frame(load_head(style.head)).centroid
    assert float(grids[0].centre @ grids[0].normal) == pytest.approx(c[0])
    assert float(grids[1].centre @ grids[1].normal) == pytest.approx(c[1])
    assert float(grids[2].centre @ grids[2].normal) == pytest.approx(0.05)
    for p in fig.marks["panels"]:
        assert p["lines"]
        for line in p["lines"]:
            assert np.all((line >= 0) & (line <= 160))
            inside = p["inside"][line[:, 1].astype(int).clip(0, 159),
                                 line[:, 0].astype(int).clip(0, 159)]  # fmt: skip
            assert not inside.any()


# ---------------------------------------------------------------- field lines
def test_field_lines_of_a_vortex_are_circles_and_of_a_uniform_field_parallel():
    """GIVEN a vortex about the picture's centre and, separately, a uniform field along x
    WHEN evenly spaced field lines are traced d_sep = 12 pixels apart
    THEN every vortex line keeps its distance from the centre (a circle) and neighbouring
    circles are about d_sep apart; the uniform field's lines are horizontal and their rows
    about d_sep apart; the result is the same on a second run."""
    n = 200
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    fx, fy = -(yy - 100), xx - 100
    valid = np.hypot(xx - 100, yy - 100) > 10
    lines = evenly_spaced_lines(fx, fy, valid, 12.0)
    radii = []
    for line in lines:
        r = np.hypot(line[:, 0] - 100, line[:, 1] - 100)
        assert r.max() - r.min() < 1.5
        radii.append(r.mean())
    inner = np.sort([r for r in radii if r < 90])
    gaps = np.diff(inner)
    assert len(inner) >= 5 and np.all(gaps > 0.5 * 12) and np.all(gaps < 1.6 * 12)
    again = evenly_spaced_lines(fx, fy, valid, 12.0)
    assert all(np.array_equal(a, b) for a, b in zip(lines, again, strict=True))
    flat = evenly_spaced_lines(np.ones((n, n)), np.zeros((n, n)), np.ones((n, n), bool), 12.0)
    rows = np.sort([line[:, 1].mean() for line in flat])
    for line in flat:
        assert np.ptp(line[:, 1]) < 1e-9 and np.all(np.diff(line[:, 0]) > 0)
    assert np.all(np.abs(np.diff(rows) - 12.0) < 3.0)


# ---------------------------------------------------------------- the length map (Fig. 4(b))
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


def test_colour_bar_colours_at_its_ticks_are_the_length_colours():
    """GIVEN the default style's length figure
    WHEN drawn
    THEN its colour bar's ticks are round numbers of centimetres within the lengths' range,
    and the bar's colour at each tick's row is the colour the figure gives that length; the
    no-hair swatch is NO_HAIR_COLOUR; the map's pixels where hair grows have lengths in the
    range and the colour of their length."""
    style = compiled("stdlib:default", "hairs=300")
    fig = draw_figure(style, "lengths", FigureOptions(size=240))
    lo, hi = fig.marks["range"]
    bx, by, bw, bh = fig.marks["bar"]
    ticks = fig.marks["ticks"]
    assert len(ticks) >= 3
    for value, row in ticks:
        assert lo - 1e-9 <= value <= hi + 1e-9
        cm = value * 100
        assert abs(cm - round(cm)) < 1e-6  # whole centimetres for this range
        want = srgb_to_linear(length_colours(np.array([value]), lo, hi)[0])
        got = fig.image[row, bx + bw // 2]
        np.testing.assert_allclose(got, want, atol=0.01)
    sx, sy = fig.marks["no_hair_swatch"]
    np.testing.assert_allclose(fig.image[sy + 3, sx + 3], srgb_to_linear(NO_HAIR_COLOUR),
                               atol=1e-5)  # fmt: skip
    grows = fig.marks["map_grows"]
    lengths = fig.marks["map_lengths"][grows]
    assert grows.sum() > 1000 and lengths.min() >= lo - 1e-9 and lengths.max() <= hi + 1e-9


# ---------------------------------------------------------------- regions (Fig. 4(a))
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


def _ink(image: np.ndarray) -> np.ndarray:
    return np.all(np.abs(image - draw.linear(legends.INK)) < 0.01, axis=-1)


def test_region_names_are_drawn_inside_their_regions_on_the_map():
    """GIVEN the bob style (regions fringe and crown)
    WHEN the regions figure is drawn
    THEN on the scalp map each region is filled where its contour is (`scalp.region_mask`
    of the map's pixels), and its name's ink lies near the centroid of those pixels and its
    label's centre inside the region; the head view names the fringe, which its front camera
    sees."""
    from hairc.runtime.scalp import region_mask

    style = compiled("stdlib:bob", "hairs=400")
    fig = draw_figure(style, "regions", FigureOptions(size=300))
    mx, my, m = fig.marks["map"]
    az, po, on_map = m.pixel_angles()
    ink = _ink(fig.image)
    for reg in style.regions:
        mask = region_mask(reg, az, po) & on_map
        ys, xs = np.nonzero(mask)
        cx, cy = xs.mean() + mx, ys.mean() + my
        x0, y0, x1, y1 = fig.marks["map_labels"][reg.name]
        centre = (int(0.5 * (y0 + y1)) - my, int(0.5 * (x0 + x1)) - mx)
        assert mask[centre]
        around = ink[int(cy) - 20 : int(cy) + 20, int(cx) - 40 : int(cx) + 40]
        assert around.sum() > 10, reg.name
    assert "fringe" in fig.marks["labels"]


def test_scalp_map_axes_are_labelled_all_round():
    """GIVEN the scalp map of the default style
    WHEN drawn
    THEN there is ink beyond the rim at the front (0 deg), left (90), back (180) and right
    (270), where the azimuth labels go, and ink along a diagonal spoke (the polar angles)."""
    style = compiled("stdlib:default", "hairs=300")
    fig = draw_figure(style, "regions", FigureOptions(size=300))
    mx, my, m = fig.marks["map"]
    ink = _ink(fig.image[my : my + m.size, mx : mx + m.size])
    for deg in (0, 90, 180, 270):
        x, y = m.to_pixels(math.radians(deg), m.rim * (1 + 12 / m.radius))
        win = ink[int(y) - 12 : int(y) + 12, int(x) - 16 : int(x) + 16]
        assert win.sum() > 5, deg
    rings = [m.to_pixels(math.radians(a), m.rim * k / 4) for a in (45, 135, 225, 315)
             for k in (1, 2, 3)]  # fmt: skip
    assert sum(ink[int(y) - 4 : int(y) + 4, int(x) - 8 : int(x) + 8].sum() for x, y in rings) > 20


# ---------------------------------------------------------------- drawing
def test_font_has_a_distinct_glyph_for_every_character_it_claims():
    """GIVEN the embedded font
    WHEN its glyphs are compared and drawn
    THEN it covers printable ASCII and the degree sign; every glyph is a distinct bitmap
    (only the space is blank); each draws ink at every scale; drawing is deterministic."""
    chars = font.CHARACTERS
    assert set(map(chr, range(32, 127))) <= set(chars) and "\u00b0" in chars
    bitmaps = {font.GLYPHS[c].tobytes(): c for c in chars}
    assert len(bitmaps) == len(chars)
    for c in chars:
        if c != " ":
            for scale in (1, 3):
                assert font.glyph_coverage(c, scale).sum() > 0
    a = font.text_coverage("Hair 12.5 cm 90\u00b0", 2)
    b = font.text_coverage("Hair 12.5 cm 90\u00b0", 2)
    assert a.tobytes() == b.tobytes()
    assert a.shape == (font.GLYPH_HEIGHT * 2, (6 * 16 - 1) * 2)
    assert font.unknown_characters("ok\u2603") == "\u2603"


def test_text_is_drawn_inside_the_box_it_reports():
    """GIVEN text drawn centred, right-aligned and at its baseline
    WHEN drawn on white
    THEN all its ink lies inside the returned box, and the box is anchored as asked."""
    img = np.ones((60, 200, 3), dtype=np.float32)
    box = draw.draw_text(img, "Tg", 100, 30, 2, (0, 0, 0), align="centre", valign="middle")
    ys, xs = np.nonzero(img.min(axis=-1) < 0.99)
    assert xs.min() >= box[0] and xs.max() < box[2] and ys.min() >= box[1] and ys.max() < box[3]
    assert abs(0.5 * (box[0] + box[2]) - 100) <= 1
    assert abs(box[1] + 0.5 * font.CAP_HEIGHT * 2 - 30) <= 1
    right = draw.draw_text(np.ones((20, 50, 3), np.float32), "x", 40, 0, 1, (0, 0, 0),
                           align="right")  # fmt: skip
    assert right[2] == 40


def test_lines_cover_their_width_and_no_more():
    """GIVEN a horizontal segment along y = 10.5, 3 pixels wide
    WHEN its coverage is computed
    THEN pixels whose centre is within 1 of it are fully covered, those 3 or more away not
    at all, and its ends are round."""
    cov = draw.segments_coverage((21, 40), np.array([[5.0, 10.5, 35.0, 10.5]]), 3.0)
    assert np.all(cov[9:12, 6:35] == 1.0)
    assert np.all(cov[:8] == 0.0) and np.all(cov[14:] == 0.0)
    assert cov[10, 2] == 0.0 and cov[10, 5] == 1.0


def test_nice_ticks_are_round_and_within_the_range():
    """GIVEN ranges of lengths in cm
    WHEN nice ticks are asked for
    THEN they are evenly spaced by 1, 2 or 5 times a power of ten, inside the range."""
    for lo, hi in ((13.2, 38.7), (0.0, 30.0), (29.9, 30.1), (1e-3, 2e-3)):
        t = legends.nice_ticks(lo, hi)
        assert len(t) >= 2 and t.min() >= lo - 1e-12 and t.max() <= hi + 1e-12
        step = np.diff(t)
        assert np.allclose(step, step[0])
        mant = step[0] / 10 ** math.floor(math.log10(step[0]))
        assert min(abs(mant - m) for m in (1, 2, 5, 10)) < 1e-6
    assert legends.tick_label(15.0, 5.0) == "15" and legends.tick_label(0.25, 0.05) == "0.25"


# ---------------------------------------------------------------- the figures as a whole
def test_figures_of_a_compiled_style_are_deterministic_and_sized():
    """GIVEN the stdlib default style with 300 hairs and 48 x 48 pictures
    WHEN the three figures are made (twice), and an unknown one is asked for
    THEN each is finite linear RGB with panels at least MIN_PANEL_SIZE tall, identical on the
    second run; the regions figure shows the first region's palette colour on the head; an
    unknown figure raises ValueError."""
    style = compiled("stdlib:default", "hairs=300", "render.size=(48, 48)")
    for what in ("field", "lengths", "regions"):
        img = figure(style, what)
        assert img.dtype == np.float32 and img.shape[0] > MIN_PANEL_SIZE
        assert np.all(np.isfinite(img)) and img.min() >= 0.0
        assert figure(style, what).tobytes() == img.tobytes()
    regions = draw_figure(style, "regions")
    x, y, w, h = regions.marks["head"]
    head = regions.image[y : y + h, x : x + w]
    assert np.any(np.all(np.abs(head - srgb_to_linear(palette(0))) < 1e-4, axis=-1))
    with pytest.raises(ValueError, match="unknown figure"):
        figure(style, "curls")


def test_a_figure_over_the_size_limit_fails_before_any_work():
    """GIVEN six slices of 4096 pixels
    WHEN the field figure is asked for
    THEN a BudgetError names the limit and the option that helps."""
    style = compiled("stdlib:default", "hairs=300")
    planes = tuple(SlicePlane(a) for a in "xyzxyz")
    with pytest.raises(BudgetError, match=f"{MAX_FIGURE_PIXELS:,}") as err:
        draw_figure(style, "field", FigureOptions(size=4096, planes=planes))
    assert "--size" in (err.value.hint or "")


def test_plane_and_length_values_parse_or_say_what_is_wrong():
    """GIVEN --plane values
    WHEN parsed
    THEN an axis alone is through the centroid, AXIS=LENGTH is at that world coordinate in
    metres, and anything else is a ValueError saying what a plane is."""
    assert field_slice.parse_plane("x") == SlicePlane("x")
    assert field_slice.parse_plane("Y=-5cm") == SlicePlane("y", -0.05)
    assert field_slice.parse_plane("z=12mm") == SlicePlane("z", pytest.approx(0.012))
    assert field_slice.parse_plane("z=0") == SlicePlane("z", 0.0)
    for bad, says in (("w", "x, y or z"), ("x=5", "unit"), ("x=abc", "no length"),
                      ("x=nanm", "finite"), ("x=20m", "10 m")):  # fmt: skip
        with pytest.raises(ValueError, match=says):
            field_slice.parse_plane(bad)


def test_viz_command_line(tmp_path: Path, capsys):
    """GIVEN `hairc viz`
    WHEN run with the field options, twice, and with wrong values
    THEN the picture is written and byte-identical the second time; a bad --plane, --size or
    --extent, a field option on another figure, too many planes or an unknown region exit 2
    with a message saying what is wrong; a figure over the size limit exits 3."""
    out = tmp_path / "f.png"
    argv = ["viz", "field", "stdlib:bob", "--hairs", "200", "--size", "160", "--plane", "x",
            "--plane", "y=-5cm", "--lines", "--extent", "40cm", "--region", "fringe"]  # fmt: skip
    assert main([*argv, "-o", str(out)]) == 0
    first = out.read_bytes()
    assert main([*argv, "-o", str(out)]) == 0
    assert out.read_bytes() == first
    rgba, meta = read_image(out)
    assert rgba.shape[0] > 160 and meta["hairc:seed"] == "11"
    capsys.readouterr()
    base = ["viz", "field", "stdlib:bob", "-o", str(tmp_path / "x.png")]
    for extra, says in (
        (["--plane", "q"], "x, y or z"),
        (["--size", "100"], "--size must lie in 160..4096"),
        (["--extent", "0"], "--extent must lie in"),
        (["--plane", "x"] * 7, "at most 6"),
        (["--region", "fringes"], "did you mean 'fringe'"),
    ):
        assert main([*base, *extra]) == 2, extra
        assert says in capsys.readouterr().err, extra
    assert main(["viz", "lengths", "stdlib:bob", "--lines", "-o", str(tmp_path / "y.png")]) == 2
    assert "only `hairc viz field`" in capsys.readouterr().err
    big = [*base, "--size", "4096", *(["--plane", "x"] * 6)]
    assert main(big) == 3
    err = capsys.readouterr().err
    assert "figure limit" in err and "Traceback" not in err
