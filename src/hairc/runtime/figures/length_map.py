"""Fig. 4(b): "a length distribution represented with a BSP tree" (or any length model, §2).

Left, the head by the style's camera, every root (`scalp.sample_roots`, the style's seed) a dot
in the viridis colour of its hair's length (`shearing.strand_lengths`) and the scalp triangles
under the regions in the colour of the length at their centre, so the cut reads as a surface.
Right, the same lengths over the flattened scalp map (scalp_map.py): each map pixel takes the
length of a root where its ray leaves the head, by the model of the region it lies in. On the
far right, the colour bar in centimetres, from the shortest to the longest hair of the roots
and the map, and the grey of the roots that grow no hair (length <= 0, §2: a cut above the
root)."""

from __future__ import annotations

import numpy as np

from hairc import ir
from hairc.runtime.figures import Figure, FigureOptions, draw, fitting, legends, scalp_map
from hairc.runtime.figures.colormaps import NO_HAIR_COLOUR, viridis
from hairc.runtime.figures.layout import (
    face_centres,
    head_map_layout,
    head_view,
    scalp_faces,
    view_settings,
)


def length_colours(lengths: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """sRGB (N, 3): viridis((length - lo) / (hi - lo)) (1 when hi = lo), NO_HAIR_COLOUR where
    the length is <= 0."""
    lengths = np.asarray(lengths, dtype=np.float64)
    colours = np.tile(np.asarray(NO_HAIR_COLOUR, dtype=np.float64), lengths.shape + (1,))
    grown = lengths > 0
    t = (lengths - lo) / (hi - lo) if hi > lo else np.ones_like(lengths)
    colours[grown] = viridis(t[grown])
    return colours


def length_range(*lengths: np.ndarray) -> tuple[float, float]:
    """(shortest, longest) of the positive lengths given; (0, 0) when none is."""
    grown = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in lengths])
    grown = grown[grown > 0]
    if not grown.size:
        return 0.0, 0.0
    return float(grown.min()), float(grown.max())


def lengths_at(points: np.ndarray, region: np.ndarray, style: ir.Style, frame) -> np.ndarray:
    """float64: the length of a root at each point (..., 3) of region index `region` (-1:
    none, length 0), by its region's model or the style's (§2)."""
    from hairc.runtime.shearing import lengths_of

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    reg = np.asarray(region).reshape(-1)
    out = np.zeros(len(pts))
    for k, r in enumerate(style.regions):
        sel = np.flatnonzero(reg == k)
        if sel.size:
            model = r.length if r.length is not None else style.length
            out[sel] = lengths_of(model, pts[sel], frame)
    return out.reshape(np.shape(region))


def lengths_figure(style: ir.Style, options: FigureOptions, panel: int) -> Figure:
    """`hairc viz lengths`."""
    from hairc.runtime.head import load_head
    from hairc.runtime.scalp import flatten, sample_roots, scalp_frame
    from hairc.runtime.shearing import strand_lengths
    from hairc.runtime.streams import stage

    from .scalp_regions import region_of_points

    settings = view_settings(style.render, panel)
    legend_w = draw.text_box("(cut above the root)", 1)[0] + 4
    lay = head_map_layout(settings.width, panel, legend_w, 2, "lengths")
    s, gap, line = lay.scale, lay.gap, lay.line

    head = load_head(style.head)
    frame = scalp_frame(head)
    centroid = np.asarray(frame.centroid, dtype=np.float64)
    roots = sample_roots(head, frame, style.regions, style.hairs,
                         np.random.default_rng(stage(style.seed, "roots")))  # fmt: skip
    lengths = strand_lengths(roots, style.regions, style.length, frame)

    mx, my, size = lay.map
    m = scalp_map.map_frame(size, style.regions, s)
    az, po, on_map = m.pixel_angles()
    surface, face = scalp_map.surface_on_map(head, centroid, az, po)
    allowed = scalp_faces(head)
    map_region = region_of_points(style.regions, az, po)
    grows = on_map & (face >= 0) & (map_region >= 0)
    grows[grows] &= allowed[face[grows]]
    map_lengths = np.zeros(az.shape)
    map_lengths[grows] = lengths_at(surface[grows], map_region[grows], style, frame)

    centres = face_centres(head)
    f_az, f_po = flatten(centres, centroid)
    f_region = region_of_points(style.regions, f_az, f_po)
    f_region[~allowed] = -1
    f_lengths = np.zeros(len(centres))
    tinted = f_region >= 0
    f_lengths[tinted] = lengths_at(centres[tinted], f_region[tinted], style, frame)

    lo, hi = length_range(lengths, map_lengths[grows])
    if not hi > lo:  # one length everywhere: a bar from 0 to it
        lo = 0.0
    image = np.ones((lay.height, lay.width, 3), dtype=np.float32)
    header = f"{style.name}: hair length over the scalp ({_model_name(style)})"
    draw.draw_text(image, header, gap, gap, s, legends.INK)

    # ---- the head
    hx, hy, hw, hh = lay.head
    skin = np.asarray(settings.head_colour, dtype=np.float64)
    faces = np.tile(skin, (len(centres), 1))
    faces[tinted] = length_colours(f_lengths[tinted], lo, hi)
    radius = max(1.0, 1.6 * panel / 1024)
    view = head_view(head, roots.positions, length_colours(lengths, lo, hi), settings, radius,
                     faces)  # fmt: skip
    image[hy : hy + hh, hx : hx + hw] = view
    title = fitting(("on the head", "head"), hw + gap, s)
    draw.draw_text(image, title, hx, hy - gap // 2, s, legends.INK, valign="bottom")

    # ---- the map
    tile = scalp_map.base_tile(m, head, face, on_map, settings)
    colours = length_colours(map_lengths[grows], lo, hi)
    from hairc.runtime.colour import srgb_to_linear

    tile[grows] = srgb_to_linear(colours).astype(np.float32)
    scalp_map.draw_grid(tile, m, s)
    for reg in style.regions:
        draw.draw_polyline(tile, scalp_map.contour_pixels(reg, m), max(1.0, 0.5 * s),
                           legends.INK, closed=True, alpha=0.6)  # fmt: skip
    scalp_map.place_map(image, tile, mx, my, gap, line, lay.caption_y, s)

    # ---- the colour bar
    lx, ly, _ = lay.legend
    draw.draw_text(image, "hair length", lx, ly, s, legends.INK)
    bar_y = ly + line + gap
    bar_h = int(0.6 * panel)
    bar_w = max(2 * line, 6)
    ticks = legends.colour_bar(image, lx, bar_y, bar_w, bar_h, lo, hi, viridis, s, unit="cm",
                               factor=100.0)  # fmt: skip
    sy = bar_y + bar_h + 2 * gap
    after = legends.swatches(image, lx, sy, [(NO_HAIR_COLOUR, "no hair")], s)
    draw.draw_text(image, "(cut above the root)", lx, after, s, legends.INK)
    ground = after + line + 2 * gap
    draw.draw_text(image, "on the map", lx, ground, s, legends.INK)
    legends.swatches(image, lx, ground + line + gap // 2,
                     scalp_map.background_legend(settings), s)  # fmt: skip
    marks = {
        "bar": (lx, bar_y, bar_w, bar_h),
        "ticks": ticks,
        "range": (lo, hi),
        "no_hair_swatch": (lx, sy),
        "head": lay.head,
        "map": (mx, my, m),
        "map_lengths": map_lengths,
        "map_grows": grows,
    }
    return Figure(image, marks)


def _model_name(style: ir.Style) -> str:
    name = type(style.length).__name__
    return {"BspLength": "a BSP tree", "DiamondLength": "the diamond",
            "FixedLength": "one length"}.get(name, name)  # fmt: skip
