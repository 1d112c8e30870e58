"""`hairc viz scalpmap`: the flattened scalp map as a template to paint maps over.

The picture is exactly the frame a painted map is read in (`maps.template_frame`): a square
whose inscribed disc is the §2 map, the crown at the centre, the front at the top, the
character's left on the left, polar `ir.MAP_RIM_DEGREES` at the rim. Under the grid, each pixel
shows the head where the ray from the scalp centroid leaves it (skin on the scalp, paler skin
off it); over it, rings every 15 degrees of polar angle (labelled every 30) and spokes every 30
of azimuth, the style's regions outlined and named, and the head's landmarks (`ir.LANDMARKS`)
as dots with their names. Paint white where a mask holds, grey levels for lengths or density,
keep the size square, and read it back with `map("painted.png", ...)`."""

from __future__ import annotations

import math

import numpy as np

from hairc import ir
from hairc.runtime.figures import Figure, FigureOptions, draw, text_scale
from hairc.runtime.figures.legends import INK
from hairc.runtime.figures.scalp_map import base_tile, contour_pixels, surface_on_map

RING_STEP = 15.0  # degrees of polar angle between the template's rings
LABEL_STEP = 30.0
LANDMARK_COLOUR = (0.80, 0.10, 0.10)
REGION_COLOUR = (0.10, 0.30, 0.85)


def template_figure(style: ir.Style, options: FigureOptions, panel: int) -> Figure:
    """The template for `style`, `panel` pixels square."""
    from hairc.runtime.head import load_head
    from hairc.runtime.maps import template_frame
    from hairc.runtime.pipeline import fitted_head
    from hairc.runtime.scalp import scalp_frame

    size = panel
    s = text_scale(size)
    m = template_frame(size)
    head = fitted_head(style, load_head(style.head))  # where the style's map is measured
    centroid = np.asarray(scalp_frame(head).centroid, dtype=np.float64)
    azimuth, polar, on_map = m.pixel_angles()
    _, face = surface_on_map(head, centroid, azimuth, polar)
    tile = base_tile(m, head, face, on_map, style.render)
    marks: dict = {"frame": m, "landmarks": {}, "regions": {}}

    # the grid: rings, spokes, their labels just inside the rim
    segs = []
    rings = int(round(ir.MAP_RIM_DEGREES / RING_STEP))
    for k in range(1, rings + 1):
        r = m.radius * k / rings
        segs.append(draw.polyline_segments(draw.circle_points(m.cx, m.cy, r), closed=True))
    for k in range(12):
        a = math.radians(30 * k)
        segs.append(m.to_pixels(np.array([a, a]), np.array([0.0, m.rim])).reshape(1, 4))
    draw.draw_segments(tile, np.concatenate(segs), max(1.0, 0.5 * s), (0.2, 0.2, 0.2), 0.45)
    for k in range(1, rings + 1):
        deg = k * RING_STEP
        if deg % LABEL_STEP:
            continue
        x, y = m.to_pixels(math.radians(15.0), math.radians(deg))
        draw.draw_text(tile, f"{deg:g}\u00b0", x, y, s, INK, align="centre", valign="middle",
                       halo=(1, 1, 1), halo_width=s)  # fmt: skip
    names = {0: "front", 90: "left", 180: "back", 270: "right"}
    for k in range(12):
        deg = 30 * k
        label = f"{deg}\u00b0" + (f" {names[deg]}" if deg in names else "")
        x, y = m.to_pixels(math.radians(deg), m.rim * 0.93)
        align = {90: "left", 270: "right"}.get(deg, "centre")  # inside the rim at the sides
        x += {"left": 0.01, "right": -0.01}.get(align, 0.0) * size
        draw.draw_text(tile, label, x, y, s, INK, align=align, valign="middle",
                       halo=(1, 1, 1), halo_width=s)  # fmt: skip

    # the regions, outlined and named
    for reg in style.regions:
        outline = contour_pixels(reg, m)
        draw.draw_polyline(tile, outline, max(1.0, 0.8 * s), REGION_COLOUR, closed=True)
        cx, cy = outline.mean(axis=0)
        box = draw.draw_text(tile, reg.name, cx, cy, s, REGION_COLOUR, align="centre",
                             valign="middle", halo=(1, 1, 1), halo_width=s)  # fmt: skip
        marks["regions"][reg.name] = box

    # the landmarks: a dot and a name each
    for name, (az, pol, _) in ir.LANDMARKS.items():
        x, y = m.to_pixels(math.radians(az), math.radians(pol))
        dot = draw.disc_coverage(tile.shape[:2], x, y, max(2.5, 3.0 * s))
        tile[dot > 0] = draw.linear(LANDMARK_COLOUR)
        draw.draw_text(tile, name.replace("_", " "), x, y + 4 * s, s, LANDMARK_COLOUR,
                       align="centre", valign="top", halo=(1, 1, 1), halo_width=s)  # fmt: skip
        marks["landmarks"][name] = (x, y)

    line = 12 * s
    for k, text in enumerate(
        (style.name, "the scalp map", f"rim: polar {ir.MAP_RIM_DEGREES:g}\u00b0")
    ):
        draw.draw_text(tile, text, 4 * s, 4 * s + k * line, s, INK)
    for k, text in enumerate(("paint over it,", "keep it square,", 'map("file.png")')):
        draw.draw_text(tile, text, size - 4 * s, size - 4 * s - (2 - k) * line, s, INK,
                       align="right", valign="bottom")  # fmt: skip
    return Figure(tile, marks)
