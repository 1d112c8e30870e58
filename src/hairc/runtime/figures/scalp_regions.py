"""Fig. 4(a): "a polygonal head model and the selected region on scalp for hair growth".

Left, the head by the style's camera: its scalp triangles tinted in the colour of the region
their centre lies in, and every root (`scalp.sample_roots`, the style's seed) a dot in its
region's colour, each region named over its visible roots. Right, the flattened scalp map
(scalp_map.py) with each region filled in its colour, outlined along its contour and named at
its centroid. On the far right, one swatch per region with its name and number of roots."""

from __future__ import annotations

import numpy as np

from hairc import ir
from hairc.runtime.figures import Figure, FigureOptions, draw, fitting, legends, scalp_map
from hairc.runtime.figures.colormaps import palette
from hairc.runtime.figures.layout import (
    face_centres,
    head_map_layout,
    head_view,
    scalp_faces,
    view_settings,
)
from hairc.runtime.mesh import TriangleMesh

FILL = 0.7  # a region's fill on the map: its colour, this much, on white
TINT = 0.55  # how much of its region's colour a scalp triangle takes


def region_of_points(regions: tuple[ir.Region, ...], azimuth, polar) -> np.ndarray:
    """int64: the index of the first region whose contour holds each map point, -1 none."""
    from hairc.runtime.scalp import region_mask

    out = np.full(np.shape(azimuth), -1, dtype=np.int64)
    for k in range(len(regions) - 1, -1, -1):  # the first region listed wins
        out[region_mask(regions[k], azimuth, polar)] = k
    return out


def region_face_colours(
    head: TriangleMesh, centroid: np.ndarray, regions: tuple[ir.Region, ...], skin
) -> np.ndarray:
    """sRGB (F, 3): skin, tinted towards its region's colour on the scalp triangles whose
    centre lies in a region."""
    from hairc.runtime.scalp import flatten

    az, po = flatten(face_centres(head), centroid)
    index = region_of_points(regions, az, po)
    index[~scalp_faces(head)] = -1
    colours = np.tile(np.asarray(skin, dtype=np.float64), (len(index), 1))
    tinted = index >= 0
    colours[tinted] = (1 - TINT) * colours[tinted] + TINT * palette(index[tinted])
    return colours


def regions_figure(style: ir.Style, options: FigureOptions, panel: int) -> Figure:
    """`hairc viz regions`."""
    from hairc.runtime.camera import camera_basis, project
    from hairc.runtime.head import load_head
    from hairc.runtime.scalp import region_mask, sample_roots, scalp_frame
    from hairc.runtime.streams import stage

    settings = view_settings(style.render, panel)
    regions = style.regions
    entries = [f"{r.name}" for r in regions] or ["(no region)"]
    legend_w = max(draw.text_box(f"{e} 200,000 roots", 1)[0] for e in entries) + 16
    lay = head_map_layout(settings.width, panel, legend_w, 2, "regions")
    s, gap, line = lay.scale, lay.gap, lay.line

    head = load_head(style.head)
    frame = scalp_frame(head)
    centroid = np.asarray(frame.centroid, dtype=np.float64)
    roots = sample_roots(head, frame, regions, style.hairs,
                         np.random.default_rng(stage(style.seed, "roots")),
                         style.density)  # fmt: skip
    region = np.asarray(roots.region, dtype=np.int64)

    image = np.ones((lay.height, lay.width, 3), dtype=np.float32)
    marks: dict = {"labels": {}, "map_labels": {}}
    count = len(regions)
    header = f"{style.name}: {count} scalp region{'s' if count != 1 else ''}, {roots.count:,} roots"
    draw.draw_text(image, header, gap, gap, s, legends.INK)

    # ---- the head
    hx, hy, hw, hh = lay.head
    skin = settings.head_colour
    faces = region_face_colours(head, centroid, regions, skin)
    radius = max(1.0, 1.6 * panel / 1024)
    view = head_view(head, roots.positions, palette(region), settings, radius, faces)
    image[hy : hy + hh, hx : hx + hw] = view
    title = fitting(("the head and its regions", "the head"), hw + gap, s)
    draw.draw_text(image, title, hx, hy - gap // 2, s, legends.INK, valign="bottom")
    marks["head"] = lay.head
    if roots.count:
        px, depth = project(roots.positions, settings.camera, settings.width, settings.height)
        eye = camera_basis(settings.camera)[0]
        facing = np.einsum("ij,ij->i", roots.normals, eye - roots.positions) > 0
        for k, reg in enumerate(regions):
            sel = (region == k) & facing & (depth > 0)
            if sel.sum() < 8:
                continue  # hardly seen from this camera: the map names it
            x, y = np.median(px[sel], axis=0)
            box = draw.draw_text(image, reg.name, hx + x, hy + y, s, legends.INK, align="centre",
                                 valign="middle", halo=(1, 1, 1))  # fmt: skip
            marks["labels"][reg.name] = box

    # ---- the flattened map
    mx, my, size = lay.map
    m = scalp_map.map_frame(size, regions, s)
    az, po, on_map = m.pixel_angles()
    _, face = scalp_map.surface_on_map(head, centroid, az, po)
    tile = scalp_map.base_tile(m, head, face, on_map, settings)
    masks = []
    for k, reg in enumerate(regions):
        mask = region_mask(reg, az, po) & on_map
        masks.append(mask)
        fill = FILL * palette(k) + (1 - FILL)
        draw.blend(tile, mask.astype(np.float32), fill)
    spots = [scalp_map.region_label_point(mask) for mask in masks]
    names = [
        draw.text_box_at(reg.name, at[0], at[1], s, align="centre", valign="middle")
        for reg, at in zip(regions, spots, strict=True)
        if at is not None
    ]
    scalp_map.draw_grid(tile, m, s, names)
    for k, reg in enumerate(regions):
        outline = scalp_map.contour_pixels(reg, m)
        edge = tuple(0.6 * np.asarray(palette(k)))
        draw.draw_polyline(tile, outline, max(1.5, 0.7 * s), edge, closed=True)
    for reg, at in zip(regions, spots, strict=True):
        if at is None:
            continue
        box = draw.draw_text(tile, reg.name, at[0], at[1], s, legends.INK, align="centre",
                             valign="middle", halo=(1, 1, 1))  # fmt: skip
        marks["map_labels"][reg.name] = (box[0] + mx, box[1] + my, box[2] + mx, box[3] + my)
    scalp_map.place_map(image, tile, mx, my, gap, line, lay.caption_y, s)
    marks["map"] = (mx, my, m)
    marks["masks"] = masks

    # ---- the legend
    lx, ly, _ = lay.legend
    draw.draw_text(image, "regions", lx, ly, s, legends.INK)
    counts = np.bincount(region, minlength=len(regions)) if roots.count else np.zeros(count, int)
    items = [(palette(k), f"{reg.name} {int(counts[k]):,} roots") for k, reg in enumerate(regions)]
    below = legends.swatches(image, lx, ly + line + gap // 2, items, s)
    draw.draw_text(image, "on the map", lx, below + gap, s, legends.INK)
    legends.swatches(image, lx, below + gap + line + gap // 2,
                     scalp_map.background_legend(settings), s)  # fmt: skip
    return Figure(image, marks)
