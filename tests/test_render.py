"""§5 rendering: the line rasteriser, depth, Kajiya-Kay, filtering, shadows, cameras."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hairc import ir
from hairc.errors import BudgetError, OutputError
from hairc.runtime import camera as cam
from hairc.runtime import image_io
from hairc.runtime.colour import srgb_to_linear, strand_colours, strand_widths
from hairc.runtime.image_io import read_image, write_image
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.render import (
    build_shadow_maps,
    downsample,
    kajiya_kay,
    line_coverage,
    render,
    shadows,
)
from hairc.runtime.strands import Strands
from meshes import uv_sphere

CENTRE_Y = cam.PRESET_TARGET[1]


# ---------------------------------------------------------------- helpers


def make_strands(polylines, width=None, colour=None) -> Strands:
    pts = np.concatenate([np.asarray(p, dtype=np.float32) for p in polylines])
    counts = np.array([len(p) for p in polylines])
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    n = len(polylines)
    strands = Strands(
        points=pts,
        offsets=offsets,
        region=np.zeros(n, np.int16),
        root_normal=np.tile(np.float32([0, 1, 0]), (n, 1)),
        root_map=np.zeros((n, 2), np.float32),
    )
    if width is not None:
        strands = dataclasses.replace(strands, width=np.full(len(pts), width, np.float32))
    if colour is not None:
        per_vertex = np.repeat(np.asarray(colour, np.float32).reshape(-1, 3), counts, axis=0)
        strands = dataclasses.replace(strands, colour=per_vertex)
    return strands


def make_settings(**changes) -> ir.Render:
    base = ir.Render(
        width=64,
        height=64,
        supersample=1,
        camera=cam.preset_camera("front"),
        lights=(),
        ambient=1.0,
        background=(0.0, 0.0, 0.0),
        transparent=True,
        hair_colour=(0.5, 0.5, 0.5),
        hair_colour_variation=0.0,
        root_width=80e-6,
        tip_width=30e-6,
        specular=0.0,
        shininess=10.0,
        head_colour=(0.8, 0.8, 0.8),
        scalp_colour=(0.8, 0.8, 0.8),
        shadows=False,
        shadow_resolution=256,
        coverage_hairs=0,
        tinted_specular=0.0,
        tinted_shift=0.0,
    )
    return dataclasses.replace(base, **changes)


def pixel_size(settings: ir.Render, depth: float) -> float:
    """Metres per supersampled pixel at `depth` in front of the eye."""
    return depth / cam.focal_pixels(settings.camera, settings.height * settings.supersample)


def bresenham(x0: int, y0: int, x1: int, y1: int) -> list[tuple[int, int]]:
    """The classic all-octant integer Bresenham line, both ends included."""
    out = []
    dx, dy = abs(x1 - x0), -abs(y1 - y0)
    sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
    err = dx + dy
    while True:
        out.append((x0, y0))
        if x0 == x1 and y0 == y1:
            return out
        e2 = 2 * err
        if e2 >= dy:
            err += dy
            x0 += sx
        if e2 <= dx:
            err += dx
            y0 += sy


# ---------------------------------------------------------------- the rasteriser
@pytest.mark.parametrize(
    "start, end",
    [((2, 3), (13, 6)), ((13, 6), (2, 3)), ((5, 2), (9, 15)), ((9, 15), (5, 2)), ((1, 9), (14, 9))],
)
def test_line_covers_exactly_the_bresenham_pixels(start, end):
    """GIVEN a segment between the centres of two pixels (slopes without rounding ties), half a
    pixel wide (a one-pixel line: its opacity per step stays under 1)
    WHEN the hair rasteriser draws it
    THEN it covers exactly Bresenham's pixels from the first pixel up to, not including, the
    last one (the next segment of a strand owns that pixel), each with the width times the
    hair length per step."""
    pts = np.array([start, end], dtype=np.float64) + 0.5
    cov = line_coverage(pts, (20, 20), width_px=0.5)
    got = {(int(x), int(y)) for y, x in zip(*np.nonzero(cov), strict=True)}
    expected = set(bresenham(*start, *end)[:-1])
    assert got == expected
    dx, dy = abs(end[0] - start[0]), abs(end[1] - start[1])
    step = math.hypot(dx, dy) / max(dx, dy)
    assert np.allclose(cov[cov > 0], 0.5 * step)


@pytest.mark.parametrize("width", [1.0, 2.5, 4.0])
@pytest.mark.parametrize("end", [(30.5, 11.5), (30.5, 20.0), (12.5, 30.5)])
def test_a_hair_wider_than_a_pixel_keeps_its_coverage(width, end):
    """GIVEN a segment `width` pixels wide, shallow, steep or diagonal
    WHEN the hair rasteriser draws it
    THEN at every step along its major axis the opacities across it add up to its width
    times its length per step (its coverage), over the neighbouring pixels that band covers,
    centred on the line: opaque inside, the part covered at its two edges."""
    start = (2.5, 2.5)
    pts = np.array([start, end])
    cov = line_coverage(pts, (40, 40), width_px=width)
    dx, dy = end[0] - start[0], end[1] - start[1]
    major = 1 if abs(dx) >= abs(dy) else 0  # sum across rows per column, or across columns
    step = math.hypot(dx, dy) / max(abs(dx), abs(dy))
    per_step = cov.sum(axis=1 - major)
    inner = per_step[per_step > 0][1:-1]
    assert np.allclose(inner, width * step, rtol=1e-5)
    assert cov.max() <= 1.0 + 1e-6
    lines = cov.T if major == 1 else cov  # lines[k]: the pixels across the line at step k
    along, across = (0, 1) if major == 1 else (1, 0)
    slope = (dy / dx) if major == 1 else (dx / dy)
    for k in range(5, 15):
        centre = start[across] + (k + 0.5 - start[along]) * slope  # the line at pixel k
        lo, hi = centre - 0.5 * width * step, centre + 0.5 * width * step
        expected = [max(0.0, min(hi, p + 1.0) - max(lo, float(p))) for p in range(40)]
        assert np.allclose(lines[k], expected, atol=1e-5)


def test_polyline_covers_each_pixel_once():
    """GIVEN a translucent polyline (width a quarter pixel) that turns at its vertices
    WHEN it is drawn
    THEN no pixel is covered twice (every covered pixel holds exactly the one-hair opacity)
    and the pixels number the major-axis pixel centres crossed by each segment."""
    pts = np.array([[1.5, 1.5], [20.5, 7.5], [24.5, 30.5], [3.5, 26.5]])
    cov = line_coverage(pts, (40, 40), width_px=0.25)
    values, counts = np.unique(cov[cov > 0], return_counts=True)
    # opacity = width x hair length per pixel step, sqrt(1 + slope^2), per segment
    expected = {
        0.25 * math.sqrt(1 + (6 / 19) ** 2): 19,
        0.25 * math.sqrt(1 + (4 / 23) ** 2): 23,
        0.25 * math.sqrt(1 + (4 / 21) ** 2): 21,
    }
    assert counts.sum() == 19 + 23 + 21
    for value, count in expected.items():
        assert counts[np.argmin(np.abs(values - value))] == count
    assert values.max() < 0.27  # a pixel covered twice would hold about 0.44


def test_strand_opacity_is_width_over_pixel_size():
    """GIVEN a horizontal strand in the focal plane of the front camera, a quarter of a
    pixel's footprint wide, no lights and ambient 1
    WHEN it is rendered
    THEN exactly one row of pixels is touched, those whose centres the projected strand
    crosses, each with alpha 0.25 and premultiplied colour 0.25 x the hair colour."""
    s = make_settings()
    px = pixel_size(s, cam.PRESET_DISTANCE)
    y = CENTRE_Y + 0.3 * px  # the centre row, away from a pixel boundary
    strand = make_strands([[(-0.05, y, 0.0), (0.05, y, 0.0)]], width=0.25 * px)
    img = render(strand, None, s, 0)
    rows = np.nonzero(img[..., 3].max(axis=1))[0]
    assert rows.tolist() == [31]
    ends, _ = cam.project(np.array([[-0.05, y, 0.0], [0.05, y, 0.0]]), s.camera, 64, 64)
    cols = np.nonzero(img[31, :, 3])[0]
    assert cols.tolist() == [c for c in range(64) if ends[0, 0] <= c + 0.5 < ends[1, 0]]
    np.testing.assert_allclose(img[31, cols, 3], 0.25, rtol=1e-4)
    np.testing.assert_allclose(img[31, cols, 0], 0.25 * srgb_to_linear(0.5), rtol=1e-4)


# ---------------------------------------------------------------- depth
@pytest.mark.parametrize("near_first", [True, False])
def test_near_segment_hides_far_one(near_first):
    """GIVEN an opaque red strand 0.1 m in front of the target and an opaque blue one 0.1 m
    behind, crossing in the middle of the picture, in either order in the input
    WHEN rendered (ambient light only)
    THEN the crossing pixel is pure red, and each strand shows alone elsewhere."""
    s = make_settings()
    near = [(-0.05, CENTRE_Y + 1e-4, 0.1), (0.05, CENTRE_Y + 1e-4, 0.1)]
    far = [(1e-4, CENTRE_Y - 0.05, -0.1), (1e-4, CENTRE_Y + 0.05, -0.1)]
    red, blue = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    lines, colours = ([near, far], [red, blue]) if near_first else ([far, near], [blue, red])
    img = render(make_strands(lines, width=0.02, colour=colours), None, s, 0)
    np.testing.assert_allclose(img[31, 32], [1.0, 0.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(img[31, 26], [1.0, 0.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(img[27, 32], [0.0, 0.0, 1.0, 1.0], atol=1e-6)


def test_head_hides_hair_behind_it():
    """GIVEN a sphere head at the origin and an opaque strand 0.2 m behind it
    WHEN rendered from the front
    THEN the pixels inside the head's silhouette show the head, outside it the hair."""
    s = make_settings()
    y = CENTRE_Y + 1e-4
    strand = make_strands([[(-0.15, y, -0.2), (0.15, y, -0.2)]], width=0.02, colour=[(0, 1, 0)])
    img = render(strand, uv_sphere(), s, 0)
    head = srgb_to_linear(0.8)
    np.testing.assert_allclose(img[31, 32, :3], head, rtol=1e-5)  # ambient 1, no lights
    np.testing.assert_allclose(img[31, 15], [0.0, 1.0, 0.0, 1.0], atol=1e-6)


def test_culling_behind_the_head_never_removes_visible_hair():
    """GIVEN 40 wavy strands of 1 mm segments passing behind a sphere head and out on both
    sides (most segments hidden, so culled before shading)
    WHEN rendered with the head and without it
    THEN wherever the head does not cover the pixel, both pictures are identical."""
    t = np.linspace(-0.16, 0.16, 321)
    lines = [
        np.stack([t, CENTRE_Y + 0.002 * k - 0.04 + 0.01 * np.sin(40 * t), -0.12 + 0 * t], 1)
        for k in range(40)
    ]
    strands = make_strands(lines, width=0.004)
    s = make_settings(lights=(ir.Light((0.3, 0.8, 0.5), (1, 1, 1), 1.0),), ambient=0.2)
    with_head = render(strands, uv_sphere(), s, 0)
    alone = render(strands, None, s, 0)
    head_only = render(None, uv_sphere(), s, 0)
    free = head_only[..., 3] == 0
    assert free.sum() > 1000 and (~free).sum() > 500
    np.testing.assert_array_equal(with_head[free], alone[free])
    assert np.count_nonzero(alone[~free, 3]) > 100  # hair that the head does hide


# ---------------------------------------------------------------- Kajiya-Kay
def test_kajiya_kay_closed_forms():
    """GIVEN tangent T = x, a light 60 degrees from it in the xy plane
    WHEN the eye is on the mirror cone (the light's direction reflected about the normal
    plane), is the light direction itself, or is perpendicular to T
    THEN diffuse = sin 60; specular = 1, (sin^2 - cos^2)^p = 0.5^p, and sin 60 ^ p."""
    t = np.array([1.0, 0.0, 0.0])
    a = math.radians(60)
    light = np.array([math.cos(a), math.sin(a), 0.0])
    mirror = np.array([-math.cos(a), math.sin(a), 0.0])
    p = 7.0
    diff, spec = kajiya_kay(t, light, mirror, p)
    assert diff == pytest.approx(math.sin(a))
    assert spec == pytest.approx(1.0)
    assert kajiya_kay(t, light, light, p)[1] == pytest.approx(0.5**p)
    assert kajiya_kay(t, light, np.array([0.0, 0.0, 1.0]), p)[1] == pytest.approx(math.sin(a) ** p)


def test_render_shades_with_kajiya_kay():
    """GIVEN an opaque horizontal strand (T = x) at the centre of the front view (V = z),
    one white light L = (0.6, 0.8, 0), ambient 0.1, specular 0.5, shininess 8
    WHEN rendered
    THEN its pixel is base x (ambient + sin(T, L)) + specular x (sin sin - T.L T.V)^8."""
    s = make_settings(
        lights=(ir.Light((0.6, 0.8, 0.0), (1.0, 1.0, 1.0), 1.0),),
        ambient=0.1,
        specular=0.5,
        shininess=8.0,
    )
    base = np.array([0.3, 0.2, 0.1])
    y = CENTRE_Y + 1e-4
    strand = make_strands([[(-0.01, y, 0.0), (0.01, y, 0.0)]], width=0.02, colour=[base])
    img = render(strand, None, s, 0)
    diff, spec = kajiya_kay(
        np.array([1.0, 0, 0]), np.array([0.6, 0.8, 0]), np.array([0, 0, 1.0]), 8
    )
    np.testing.assert_allclose(img[31, 32, :3], base * (0.1 + diff) + 0.5 * spec, rtol=1e-5)
    assert diff == pytest.approx(0.8) and spec == pytest.approx(0.8**8)


# ---------------------------------------------------------------- filtering, background
def test_box_filter_preserves_mean_and_tent_preserves_constants():
    """GIVEN a random supersampled image (30 x 36 x 4) and a constant one
    WHEN filtered down by 3 with the box and the tent filters
    THEN the box keeps the mean intensity exactly (to float rounding) and is the block
    average; the tent maps a constant image to the same constant."""
    rng = np.random.default_rng(3)
    img = rng.random((30, 36, 4)).astype(np.float32)
    box = downsample(img, 3, "box")
    assert box.shape == (10, 12, 4)
    np.testing.assert_allclose(box.mean(axis=(0, 1)), img.mean(axis=(0, 1)), rtol=1e-6)
    np.testing.assert_allclose(box[4, 5], img[12:15, 15:18].mean(axis=(0, 1)), rtol=1e-6)
    const = np.full((30, 36, 4), 0.37, np.float32)
    np.testing.assert_allclose(downsample(const, 3, "tent"), 0.37, rtol=1e-6)


def test_supersampled_render_is_the_box_average():
    """GIVEN the same scene at supersample 1 (3x the size) and at supersample 3
    WHEN both are rendered
    THEN the supersampled render equals the large render box-filtered by 3."""
    mesh = uv_sphere()
    big = render(None, mesh, make_settings(width=96, height=96), 0)
    small = render(None, mesh, make_settings(width=32, height=32, supersample=3), 0)
    np.testing.assert_allclose(small, downsample(big, 3, "box"), atol=1e-6)


def test_transparent_background_has_zero_alpha_away_from_geometry():
    """GIVEN a sphere head in the middle of the picture
    WHEN rendered on a transparent background, then on an opaque grey one
    THEN the corners are (0, 0, 0, 0) and the centre opaque; on grey the corners hold the
    background's linear colour with alpha 1."""
    mesh = uv_sphere()
    img = render(None, mesh, make_settings(transparent=True), 0)
    np.testing.assert_array_equal(img[0, 0], 0.0)
    np.testing.assert_array_equal(img[-1, -1], 0.0)
    assert img[32, 32, 3] == 1.0
    grey = render(None, mesh, make_settings(transparent=False, background=(0.5, 0.5, 0.5)), 0)
    np.testing.assert_allclose(grey[0, 0], [*srgb_to_linear([0.5] * 3), 1.0], rtol=1e-6)


# ---------------------------------------------------------------- shadows
def _sheet(y: float, spacing: float, width: float) -> list:
    zs = np.arange(-0.03, 0.03 + 1e-9, spacing)
    return [[(-0.1, y, z), (0.1, y, z)] for z in zs], width


def test_strand_in_shadow_is_darker_than_lit():
    """GIVEN a strand lit from straight above, alone, then under a sheet of parallel hair
    5 cm higher that covers half of the light's cross-section (width / spacing = 0.5)
    WHEN both scenes are rendered with shadows
    THEN the strand's pixels are darker under the sheet, by about Beer-Lambert's exp(-0.5),
    and the deep opacity map gives exp(-0.5) below the sheet and 1 above it."""
    s = make_settings(
        lights=(ir.Light((0.0, 1.0, 0.0), (1.0, 1.0, 1.0), 1.0),),
        ambient=0.0,
        shadows=True,
    )
    y = CENTRE_Y + 1e-4
    strand = [(-0.05, y, 0.0), (0.05, y, 0.0)]
    sheet, width = _sheet(CENTRE_Y + 0.05, 0.25e-3, 0.125e-3)
    lit = render(make_strands([strand], width=1e-4), None, s, 0)
    shaded = render(make_strands([strand] + sheet, width=width), None, s, 0)
    ratio = shaded[31, 25:40, 0].sum() / lit[31, 25:40, 0].sum() * (1e-4 / width)
    assert lit[31, 32, 0] > 0
    assert 0.45 < ratio < 0.7

    sheet_strands = make_strands(sheet, width=width)
    maps = build_shadow_maps(
        sheet_strands.points,
        sheet_strands.offsets,
        sheet_strands.width,
        None,
        np.array([[0.0, 1.0, 0.0]]),
        256,
    )
    below = np.array([[x, CENTRE_Y, z] for x in (-0.05, 0.0, 0.05) for z in (-0.01, 0.0, 0.01)])
    np.testing.assert_allclose(maps.transmittance(below).mean(), math.exp(-0.5), atol=0.04)
    np.testing.assert_allclose(maps.transmittance(below + [0, 0.1, 0]), 1.0)


def test_head_casts_shadow_and_hair_shadows_head():
    """GIVEN a sphere head lit from +Y
    WHEN the deep opacity map is built, and the head is rendered with and without a sheet
    of hair above it
    THEN a point under the sphere gets no light, a point above it all; the top of the
    head is darker under the sheet."""
    mesh = uv_sphere()
    maps = build_shadow_maps(
        np.zeros((0, 3), np.float32),
        np.zeros(1, np.int64),
        np.zeros(0, np.float32),
        mesh,
        np.array([[0.0, 1.0, 0.0]]),
        128,
    )
    t = maps.transmittance(np.array([[0.0, -0.12, 0.0], [0.0, 0.12, 0.0]]))
    np.testing.assert_allclose(t, [0.0, 1.0])
    s = make_settings(
        lights=(ir.Light((0.0, 1.0, 0.0), (1.0, 1.0, 1.0), 1.0),),
        ambient=0.0,
        shadows=True,
        camera=cam.preset_camera("three_quarter"),
    )
    sheet, width = _sheet(0.12, 0.25e-3, 0.125e-3)
    bare = render(make_strands([[(0.2, 0.3, 0.0), (0.21, 0.3, 0.0)]]), mesh, s, 0)
    covered = render(make_strands(sheet, width=width), mesh, s, 0)
    top, _ = cam.project(np.array([[0.0, 0.089, 0.005]]), s.camera, 64, 64)
    r, c = int(top[0, 1]) + 1, int(top[0, 0])  # just below the top, on the head
    assert covered[r, c, 0] < 0.8 * bare[r, c, 0]


def _volume(n: int, vertices: int, seed: int = 3):
    """n random wavy strands of `vertices` points in a 6 cm box: a dense groom's hair volume."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(-0.03, 0.03, (n, 1, 3))
    step = rng.normal(size=(n, 1, 3)) * 0.004 + rng.normal(size=(n, vertices, 3)) * 0.001
    pts = (start + np.cumsum(step, axis=1)).astype(np.float32)
    pts[..., 1] += CENTRE_Y
    offsets = np.arange(0, n * vertices + 1, vertices, dtype=np.int64)
    return pts.reshape(-1, 3), offsets, np.full(n * vertices, 20e-6, np.float32)


def test_dense_groom_shadows_sample_every_other_strand_without_bias(monkeypatch):
    """GIVEN a groom of SAMPLED_SHADOW_STRANDS strands (dense enough to be sampled): a sheet
    of parallel hair covering half of the light's cross-section, and a random hair volume
    WHEN the deep opacity maps are built from every other strand (the default) and from every
    strand (the threshold raised)
    THEN below the sheet both give Beer-Lambert's exp(-0.5); inside the volume the sampled
    transmittance is the full one's within 0.004 on average (first depths from half the
    strands would make it 0.011 darker) and 0.1 everywhere, and the sampled maps are not the
    full ones (the sampling did happen)."""
    n = shadows.SAMPLED_SHADOW_STRANDS
    spacing = 0.06 / n
    zs = -0.03 + spacing * (np.arange(n) + 0.5)
    sheet = np.stack(
        [np.stack([np.full(n, -0.1), np.full(n, CENTRE_Y + 0.05), zs], axis=1),
         np.stack([np.full(n, 0.1), np.full(n, CENTRE_Y + 0.05), zs], axis=1)], axis=1
    ).astype(np.float32).reshape(-1, 3)  # fmt: skip
    sheet_offsets = np.arange(0, 2 * n + 1, 2, dtype=np.int64)
    sheet_widths = np.full(2 * n, 0.5 * spacing, np.float32)
    volume = _volume(n, 12)
    light = np.array([[0.0, 1.0, 0.0]])
    below = np.array([[x, CENTRE_Y, z] for x in (-0.05, 0.0, 0.05) for z in (-0.01, 0.0, 0.01)])
    rng = np.random.default_rng(4)
    inside = rng.uniform(-0.025, 0.025, (2000, 3)) + [0.0, CENTRE_Y, 0.0]
    got = {}
    for label, threshold in (("sampled", n), ("full", 10 * n)):
        monkeypatch.setattr(shadows, "SAMPLED_SHADOW_STRANDS", threshold)
        maps = build_shadow_maps(sheet, sheet_offsets, sheet_widths, None, light, 256)
        np.testing.assert_allclose(maps.transmittance(below), math.exp(-0.5), atol=0.03)
        maps = build_shadow_maps(*volume, None, light, 256)
        got[label] = (maps.transmittance(inside), maps.maps)
    (sampled, sampled_maps), (full, full_maps) = got["sampled"], got["full"]
    assert 0.2 < full.mean() < 0.9  # the volume shadows itself: a test that can fail
    assert abs(sampled.mean() - full.mean()) < 0.004
    assert np.abs(sampled - full).max() < 0.1
    assert not np.array_equal(sampled_maps, full_maps)


@pytest.mark.parametrize("strands", [50, shadows.SAMPLED_SHADOW_STRANDS])
def test_segment_shadows_read_every_segment_or_every_other_interpolated(strands):
    """GIVEN a hair volume (sparse, then dense) and a random half of its segments drawn
    WHEN each drawn segment's transmittance is written beside the shadow maps
    THEN a sparse groom's drawn segments each hold the maps' transmittance at the segment's
    midpoint and no other row is written; a dense groom's strands read every other segment
    (the first, third, ... and the last: the maps' transmittance wherever it or a neighbour
    is drawn) and a drawn segment between two takes their mean; rows neither drawn nor next
    to a drawn segment are not written."""
    vertices = 9
    pts, offsets, widths = _volume(strands, vertices)
    rng = np.random.default_rng(7)
    drawn = np.where(rng.random(len(pts)) < 0.5, 0, -1).astype(np.int32)
    drawn[offsets[1:] - 1] = -1  # a strand's last vertex starts no segment
    out = np.full((len(pts), 3), np.nan, np.float32)
    light = np.array([[0.3, 1.0, 0.2]]) / np.linalg.norm([0.3, 1.0, 0.2])
    maps = build_shadow_maps(pts, offsets, widths, None, light, 128, None, out, drawn)
    mid = 0.5 * (pts[:-1] + pts[1:]).astype(np.float64)  # summed in float32, as the kernel
    exact = np.concatenate([maps.transmittance(mid), [np.nan]]).astype(np.float32)
    seg = np.arange(len(pts)) - np.repeat(offsets[:-1], vertices)  # index within the strand
    last = seg == vertices - 2
    is_drawn = drawn >= 0
    if strands < shadows.SAMPLED_SHADOW_STRANDS:
        np.testing.assert_array_equal(out[is_drawn, 0], exact[is_drawn])
        assert np.isnan(out[~is_drawn, 0]).all()
        return
    anchor = ((seg % 2 == 0) | last) & (seg < vertices - 1)
    near = is_drawn | np.roll(is_drawn, 1) & (seg > 0) | np.roll(is_drawn, -1) & ~last
    read = anchor & near
    np.testing.assert_array_equal(out[read, 0], exact[read])
    between = ~anchor & is_drawn
    assert between.sum() > 1000
    mean = 0.5 * (out[np.flatnonzero(between) - 1, 0] + out[np.flatnonzero(between) + 1, 0])
    np.testing.assert_array_equal(out[between, 0], mean)
    assert np.isnan(out[~read & ~between, 0]).all()
    # interpolated where read: the mean of the two lookups is near the lookup itself
    assert np.abs(out[between, 0] - exact[between]).mean() < 0.02


# ---------------------------------------------------------------- attributes, determinism
def test_widths_taper_linearly_by_arc_length():
    """GIVEN a straight strand with unevenly spaced vertices and no widths
    WHEN widths are computed from root_width 80 um and tip_width 30 um
    THEN each vertex's width is linear in its arc length from the root."""
    zs = np.array([0.0, 0.01, 0.03, 0.06, 0.1])
    strand = make_strands([[(0.0, 0.0, z) for z in zs]])
    w = strand_widths(strand, make_settings())
    np.testing.assert_allclose(w, 80e-6 + (30e-6 - 80e-6) * zs / 0.1, rtol=1e-5)


def test_colour_jitter_is_seeded_and_bounded():
    """GIVEN 200 strands and a colour variation of 0.2
    WHEN per-strand colours are drawn twice with the same seed and once with another
    THEN the same seed gives the same colours, another seed others, every colour lies
    within +-20% x (1 +- 10%) of the linear hair colour, and the strands differ in tone as
    well as brightness (red over blue varies) while green follows brightness alone."""
    strands = make_strands([[(0, 0, 0), (0, 0, 0.1)]] * 200)
    s = make_settings(hair_colour_variation=0.2)
    a = strand_colours(strands, s, np.random.default_rng(5))
    b = strand_colours(strands, s, np.random.default_rng(5))
    c = strand_colours(strands, s, np.random.default_rng(6))
    base = srgb_to_linear(0.5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(np.abs(a / base - 1.0) <= 1.2 * 1.1 - 1.0 + 1e-6)
    assert np.all(np.abs(a[:, 1] / base - 1.0) <= 0.2 + 1e-6)
    tone = a[:, 0] / a[:, 2]
    assert tone.min() < 0.95 and tone.max() > 1.05


def test_render_is_deterministic():
    """GIVEN a small groom with colour jitter, shadows and a head
    WHEN rendered twice with the same seed and once with another seed
    THEN the same seed gives byte-identical pictures, another seed a different one."""
    rng = np.random.default_rng(0)
    roots = rng.normal(size=(300, 3))
    roots = roots / np.linalg.norm(roots, axis=1, keepdims=True) * 0.09
    t = np.linspace(0, 0.15, 30)[None, :, None]
    lines = roots[:, None, :] + t * (roots[:, None, :] / 0.09 * 0.3 + [0, -1, 0])
    groom = make_strands(list(lines))
    s = make_settings(
        lights=(ir.Light((0.3, 0.8, 0.5), (1, 1, 1), 1.0),),
        ambient=0.2,
        shadows=True,
        hair_colour_variation=0.3,
        supersample=2,
    )
    a = render(groom, uv_sphere(), s, 11)
    b = render(groom, uv_sphere(), s, 11)
    c = render(groom, uv_sphere(), s, 12)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    assert a.dtype == np.float32 and a.shape == (64, 64, 4)


def test_oversized_frame_is_a_budget_error():
    """GIVEN an 8192 x 8192 picture supersampled 4 times
    WHEN rendered
    THEN a BudgetError names the limit before any buffer is allocated."""
    with pytest.raises(BudgetError, match="supersampled image"):
        render(None, None, make_settings(width=8192, height=8192, supersample=4), 0)


def test_huge_groom_is_a_budget_error_before_allocating():
    """GIVEN a groom claiming a billion vertices (a zero-copy view, nothing allocated)
    WHEN rendered
    THEN a BudgetError gives the memory the render would take, over the named limit."""
    points = np.broadcast_to(np.zeros(3, np.float32), (1_000_000_000, 3))
    groom = dataclasses.replace(make_strands([[(0, 0, 0), (0, 0, 0.1)]]), points=points)
    with pytest.raises(BudgetError, match="GiB, over the memory limit"):
        render(groom, None, make_settings(), 0)


# ---------------------------------------------------------------- cameras
def test_presets_frame_the_head_and_look_from_the_named_side():
    """GIVEN the camera presets
    WHEN the eye positions and projections are examined
    THEN every eye is 0.75 m from the target with a 30 degree field of view; "left" sits at
    +X (the character's left), "front" at +Z; the target projects to the image centre and a
    25 cm head around it fits in the frame."""
    for name in cam.PRESETS:
        c = cam.preset_camera(name)
        assert math.dist(c.eye, c.target) == pytest.approx(0.75)
        assert c.fov == pytest.approx(math.radians(30))
        px, depth = cam.project(np.array([c.target, (0, 0.095, 0), (0, -0.155, 0)]), c, 100, 100)
        np.testing.assert_allclose(px[0], [50, 50], atol=1e-9)
        assert np.all((px[1:] > 0) & (px[1:] < 100))
        assert depth[0] == pytest.approx(0.75)
    assert cam.preset_camera("left").eye[0] == pytest.approx(0.75)
    assert cam.preset_camera("right").eye[0] == pytest.approx(-0.75)
    assert cam.preset_camera("front").eye[2] == pytest.approx(0.75)
    assert cam.preset_camera("back").eye[2] == pytest.approx(-0.75)
    with pytest.raises(ValueError, match="unknown camera preset"):
        cam.preset_camera("top")


def test_projection_matches_the_matrices():
    """GIVEN the three-quarter camera and random points in front of it
    WHEN projected by `project` and by perspective_matrix @ view_matrix + viewport
    THEN both give the same pixels, and the depth is minus the camera-space z."""
    c = cam.preset_camera("three_quarter")
    pts = np.random.default_rng(1).uniform(-0.2, 0.2, size=(50, 3))
    px, depth = cam.project(pts, c, 200, 100)
    view = cam.view_matrix(c)
    clip = (cam.perspective_matrix(c.fov, 2.0) @ view @ np.c_[pts, np.ones(50)].T).T
    ndc = clip[:, :3] / clip[:, 3:4]
    np.testing.assert_allclose(px[:, 0], (ndc[:, 0] * 0.5 + 0.5) * 200, atol=1e-9)
    np.testing.assert_allclose(px[:, 1], (0.5 - ndc[:, 1] * 0.5) * 100, atol=1e-9)
    np.testing.assert_allclose(depth, -(view @ np.c_[pts, np.ones(50)].T)[2], atol=1e-12)


# ---------------------------------------------------------------- pictures (OpenImageIO)
META = {"hairc:version": "0.1.0", "hairc:script_hash": "ab" * 32, "hairc:seed": "42"}


def _test_picture(transparent: bool) -> np.ndarray:
    """A linear premultiplied RGBA ramp (alpha 0..1 across when transparent)."""
    y, x = np.mgrid[0:24, 0:32].astype(np.float32)
    rgb = np.stack([x / 31, y / 23, 0.25 + 0 * x], axis=-1)
    alpha = (x / 31)[..., None] if transparent else np.ones_like(x)[..., None]
    return np.concatenate([rgb * alpha, alpha], axis=-1).astype(np.float32)


@pytest.mark.parametrize(
    "name, float_data, atol",
    [
        ("p.png", False, 6e-3),
        ("p.exr", False, 2e-3),
        ("p.exr", True, 0.0),
        ("p.tif", False, 1e-4),
        ("p.tiff", True, 0.0),
    ],
)
@pytest.mark.parametrize("transparent", [False, True])
def test_pictures_round_trip_with_metadata(tmp_path, name, float_data, atol, transparent):
    """GIVEN a linear premultiplied RGBA picture and hairc metadata
    WHEN written as PNG (8-bit sRGB), EXR (half / float), TIFF (16-bit sRGB / float) and read
    back with read_image
    THEN the pixels match within the format's precision, alpha included, and every
    metadata key comes back with its value (plus Software = hairc)."""
    img = _test_picture(transparent)
    path = write_image(tmp_path / name, img, META, float_data=float_data)
    back, meta = read_image(path)
    assert back.shape == img.shape
    np.testing.assert_allclose(back, img, atol=atol, rtol=1e-3 if atol else 0)
    for key, value in META.items():
        assert meta[key] == value
    assert meta["Software"].startswith("hairc")
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_png_has_alpha_only_when_transparent(tmp_path):
    """GIVEN an opaque picture and one with transparent pixels
    WHEN both are written as PNG
    THEN the opaque one is stored as 8-bit RGB, the other as 8-bit RGBA with sRGB-encoded
    straight colour (a half-covered white pixel stores 255 and alpha 128)."""
    import OpenImageIO as oiio

    opaque = write_image(tmp_path / "o.png", _test_picture(False), META)
    img = np.zeros((2, 2, 4), np.float32)
    img[0, 0] = (0.5, 0.5, 0.5, 0.5)  # white at half coverage, premultiplied
    clear = write_image(tmp_path / "t.png", img, META)
    for path, channels in ((opaque, 3), (clear, 4)):
        inp = oiio.ImageInput.open(str(path))
        assert inp.spec().nchannels == channels and inp.spec().format == oiio.UINT8
        inp.close()
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(clear), config)
    raw = inp.read_image(format=oiio.UINT8)
    inp.close()
    assert raw[0, 0].tolist() == [255, 255, 255, 128]
    assert raw[1, 1].tolist() == [0, 0, 0, 0]


def test_unknown_extension_and_failed_write_leave_no_file(tmp_path, monkeypatch):
    """GIVEN a .jpg target, a target that is an existing folder, and a writer that fails
    half-way through
    WHEN write_image is called
    THEN each raises OutputError and the folder holds no new file (no temporary either)."""
    img = _test_picture(False)
    with pytest.raises(OutputError, match="extension"):
        write_image(tmp_path / "p.jpg", img, META)
    (tmp_path / "taken.png").mkdir()
    with pytest.raises(OutputError):
        write_image(tmp_path / "taken.png", img, META)

    def broken(tmp, spec, data, ext, target):
        with open(tmp, "wb") as f:
            f.write(b"\x89PNG half")
        raise OutputError("disk full", path=str(target))

    monkeypatch.setattr(image_io, "_write_oiio", broken)
    with pytest.raises(OutputError, match="disk full"):
        write_image(tmp_path / "p.png", img, META)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.png"]
    with pytest.raises(OutputError, match="does not exist"):
        write_image(tmp_path / "missing" / "p.png", img, META)


def test_same_picture_gives_identical_files(tmp_path):
    """GIVEN the same picture and metadata
    WHEN written twice as PNG, EXR and TIFF
    THEN the files are byte-identical (no time stamp changes them)."""
    img = _test_picture(True)
    for ext in (".png", ".exr", ".tif"):
        a = write_image(tmp_path / f"a{ext}", img, META).read_bytes()
        b = write_image(tmp_path / f"b{ext}", img, META).read_bytes()
        assert a == b


# ---------------------------------------------------------------- pictures that read as hair
def test_a_sparse_groom_covers_the_picture_like_a_dense_one():
    """GIVEN a sheet of parallel strands in front of a black background, once as 600 strands
    and once as the first 40 of them (the same hairs, thinned)
    WHEN both are rendered with coverage_hairs 600, each with its own hair count
    THEN the sparse sheet's widths are scaled by 600 / 40 and it covers the sheet's area
    about as much (mean alpha within 15%) in about the same colour; with coverage_hairs 0 it
    covers about 40 / 600 as much."""
    s = make_settings(width=96, height=96, supersample=2, coverage_hairs=600)
    xs = np.linspace(-0.1, 0.1, 600)
    rng = np.random.default_rng(3)
    rng.shuffle(xs)
    sheet = [[(x, CENTRE_Y + 0.1, 0.0), (x + 0.002, CENTRE_Y - 0.1, 0.0)] for x in xs]
    dense = render(make_strands(sheet, width=2e-4), None, s, 0, hairs=600)
    sparse = render(make_strands(sheet[:40], width=2e-4), None, s, 0, hairs=40)
    physical = render(make_strands(sheet[:40], width=2e-4), None,
                      dataclasses.replace(s, coverage_hairs=0), 0, hairs=40)  # fmt: skip
    window = (slice(30, 66), slice(30, 66))
    a_dense = dense[window][..., 3].mean()
    a_sparse = sparse[window][..., 3].mean()
    assert 0.1 < a_dense < 0.9
    assert a_sparse == pytest.approx(a_dense, rel=0.15)
    assert physical[window][..., 3].mean() == pytest.approx(a_dense * 40 / 600, rel=0.3)
    colour = lambda img: img[window][..., :3].sum(axis=(0, 1)) / img[window][..., 3].sum()  # noqa: E731
    np.testing.assert_allclose(colour(sparse), colour(dense), rtol=0.02)
    from hairc.runtime.render.frame import coverage_scale

    assert coverage_scale(s, 40) == 15.0 and coverage_scale(s, 6000) == 1.0


def test_the_tinted_highlight_is_the_hair_colour_shifted_towards_the_tips():
    """GIVEN a horizontal strand (root at -x) seen from the front, lit so that Kajiya-Kay's
    highlight is off (the light 60 degrees from the mirror cone) and the tinted lobe, shifted
    towards the tips, is on
    WHEN it is rendered with specular 0.5 and tinted_specular 0.4
    THEN the pixel holds base x (ambient + diffuse) + 0.5 KK + 0.4 tint x TRT with the lobes
    of `kajiya_kay` and `tinted_lobe`, the tint the base colour over its largest channel; a
    light mirrored about the normal plane (towards the roots) gets less of the tinted lobe."""
    from hairc.runtime.render.shading import highlight_tint, tinted_lobe

    shift = math.radians(10.0)
    t = np.array([1.0, 0.0, 0.0])
    view = np.array([0.0, 0.0, 1.0])
    # theta_o = 0; theta_i = 2 shift puts the tinted lobe's peak on the light
    to_tip = np.array([math.sin(2 * shift), 0.0, math.cos(2 * shift)])
    to_root = np.array([-math.sin(2 * shift), 0.0, math.cos(2 * shift)])
    base = np.array([0.4, 0.2, 0.05])
    y = CENTRE_Y + 1e-4
    for direction in (to_tip, to_root):
        s = make_settings(
            lights=(ir.Light(tuple(direction), (1.0, 1.0, 1.0), 1.0),),
            ambient=0.1, specular=0.5, shininess=400.0, tinted_specular=0.4, tinted_shift=shift,
        )  # fmt: skip
        strand = make_strands([[(-0.01, y, 0.0), (0.01, y, 0.0)]], width=0.02, colour=[base])
        img = render(strand, None, s, 0)
        diff, spec = kajiya_kay(t, direction, view, 400.0)
        lobe = tinted_lobe(t, direction, view, 400.0, shift)
        expected = base * (0.1 + diff) + 0.5 * spec + 0.4 * highlight_tint(base) * lobe
        np.testing.assert_allclose(img[31, 32, :3], expected, rtol=1e-4)
        if direction is to_tip:
            assert lobe == pytest.approx(1.0) and spec < 0.01
            peak = img[31, 32, :3]
        else:
            assert lobe < 0.05
            assert img[31, 32, 0] < 0.7 * peak[0]
    np.testing.assert_allclose(highlight_tint(base), base / 0.4)


def test_the_heads_shadow_on_itself_has_a_soft_edge():
    """GIVEN a coarse sphere (12 x 24 facets) above a floor, lit from above at an angle, seen
    from straight above
    WHEN the floor is rendered with shadows (head only, no hair)
    THEN across the edge of the sphere's shadow the floor's brightness rises smoothly from
    the umbra to full light over more than one pixel, with no pixel-to-pixel jump larger than
    a third of the contrast (the facets of the sphere's outline do not step the edge), and
    the umbra is dark."""
    sphere = uv_sphere(radius=0.03, rings=12, sectors=24)
    floor_v = np.array([[-0.2, -0.06, -0.2], [0.2, -0.06, -0.2], [0.2, -0.06, 0.2],
                        [-0.2, -0.06, 0.2]]) + [0.0, CENTRE_Y, 0.0]  # fmt: skip
    n = sphere.vertices.shape[0]
    head = TriangleMesh(
        vertices=np.concatenate([sphere.vertices + [0.0, CENTRE_Y, 0.0], floor_v]),
        faces=np.concatenate([sphere.faces, np.array([[0, 2, 1], [0, 3, 2]]) + n]).astype(np.int32),
    )
    s = make_settings(
        width=256, height=256, supersample=1, ambient=0.0, shadows=True,
        shadow_resolution=1024, transparent=False,
        camera=ir.Camera((0.0, CENTRE_Y + 0.4, 0.0001), (0.0, CENTRE_Y, 0.0), (0.0, 0.0, -1.0),
                         math.radians(40.0), "custom"),
        lights=(ir.Light((0.8, 0.6, 0.0), (1.0, 1.0, 1.0), 1.0),),
    )  # fmt: skip
    img = render(None, head, s, 0)[..., 0]
    row = img[128, :]  # through the middle of the sphere and of its shadow, beside it
    floor = float(np.median(row))  # the lit floor
    dark = np.flatnonzero(row < 0.02 * floor)
    assert dark.size > 20  # the umbra
    edge = row[: dark[0] + 1][::-1]  # from the umbra out across the shadow's far edge
    edge = edge[: np.argmax(edge > 0.98 * floor) + 1]
    ramp = np.argmax(edge > 0.9 * floor) - np.argmax(edge > 0.1 * floor)
    assert ramp >= 2, edge
    assert np.abs(np.diff(edge)).max() < floor / 3, edge


def test_what_a_process_keeps_of_a_head_gives_the_same_picture():
    """GIVEN a head, a groom and shadows
    WHEN the groom is rendered with nothing of the head kept in the process, again (the head's
    raster, normals, tiles and shadow depths then come from what the process kept, and its
    soft shadow per sample is stored where needed), a third time (those read back), and once
    more after forgetting everything
    THEN the four pictures are byte-identical, the later renders rasterised no head, the
    first kept no soft shadows (a single render does not pay for them), the second stored
    some but not those of the samples the groom hides, and the kept raster equals a new
    one's: no stage of a render writes into it; and a sparser groom drawn after the dense
    one (the soft shadows the dense groom hid computed then) gives the picture it gives
    alone."""
    from hairc.runtime.render import frame, shadows

    def forget() -> None:
        for kept in (frame._HEAD_VIEWS, frame._HEAD_NORMALS, frame._HEAD_LIT,
                     frame._HEAD_LIT_SEEN, shadows._HEAD_PLANES):  # fmt: skip
            kept.clear()

    rng = np.random.default_rng(3)
    roots = rng.normal(size=(200, 3))
    roots = roots / np.linalg.norm(roots, axis=1, keepdims=True) * 0.09
    t = np.linspace(0, 0.12, 20)[None, :, None]
    lines = roots[:, None, :] + t * (roots[:, None, :] / 0.09 * 0.3 + [0, -1, 0])
    groom = make_strands(list(lines), width=0.004)  # wide: it hides parts of the head wholly
    s = make_settings(lights=(ir.Light((0.3, 0.8, 0.5), (1, 1, 1), 1.0),), ambient=0.2,
                      shadows=True, supersample=2)  # fmt: skip
    head = uv_sphere()
    forget()
    pictures = [render(groom, head, s, 1)]
    assert not frame._HEAD_LIT
    (kept,) = frame._HEAD_VIEWS.values()
    rastered = []
    real = frame._raster_head
    frame._raster_head = lambda *a: (rastered.append(1), real(*a))[1]
    try:
        pictures.append(render(groom, head, s, 1))
        (lit,) = frame._HEAD_LIT.values()
        on_head = kept[1] >= 0
        assert np.isnan(lit[0][on_head]).any() and not np.isnan(lit[0][on_head]).all()
        pictures.append(render(groom, head, s, 1))
    finally:
        frame._raster_head = real
    assert rastered == []
    forget()
    pictures.append(render(groom, head, s, 1))
    assert len({p.tobytes() for p in pictures}) == 1
    (fresh,) = frame._HEAD_VIEWS.values()
    for a, b in zip(kept, fresh, strict=True):
        assert a is not b and a.tobytes() == b.tobytes()
    render(groom, head, s, 1)  # the planes, partly filled
    sparse = make_strands(list(lines[::10]))
    after_dense = render(sparse, head, s, 1)
    forget()
    assert render(sparse, head, s, 1).tobytes() == after_dense.tobytes()


@pytest.mark.parametrize("shininess", [0.5, 2.0, 8.0, 40.0, 400.0, 5000.0])
def test_the_highlights_power_tables_are_within_a_16_bit_step_of_pow(shininess):
    """GIVEN a shininess
    WHEN x^p is read from the shading's tables (`power_tables`, `_power`) for both highlights
    (p = shininess, max(1, shininess / 4)) at 20,000 points over the table's range, its ends
    included
    THEN it is within 4e-6 of x^p (pow): under a 16-bit picture's step."""
    from hairc.runtime.render.shading import _power, power_tables

    tables, ranges = power_tables(shininess)
    for k, p in enumerate((shininess, max(1.0, shininess / 4.0))):
        xs = np.linspace(max(ranges[k, 0], 0.0), 1.0, 20_000)
        got = np.array([_power(x, p, k, tables, ranges) for x in xs])
        assert np.max(np.abs(got - xs**p)) < 4e-6
