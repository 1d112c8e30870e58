"""The paper's figures (`hairc viz`), drawn from the IR alone; the figures themselves live in
`hairc.runtime.figures`, one module each:

    regions  Fig. 4(a)  figures/scalp_regions.py  the head and its scalp regions, the scalp map
    lengths  Fig. 4(b)  figures/length_map.py     hair length on the head and the map, colour bar
    field    Fig. 4(c)  figures/field_slice.py    slices of the field: hue = orientation,
                                                  brightness = strength, the head's outline
    scalpmap (§2)       figures/scalp_template.py the flattened scalp map as a template to
                                                  paint maps over (`map(...)` reads them)

`figure` draws one as linear RGB float32 (H, W, 3), ready for `image_io.write_image` (which
sRGB-encodes it): pseudo-colours are chosen in display space and decoded to linear, so the file
shows exactly the intended colours. The same style and options give the same bytes.

`field_slice_image`, `length_map_image` and `regions_image` are the bare pictures (no legends)
for callers that compose their own."""

from __future__ import annotations

import dataclasses

import numpy as np

from hairc import ir
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.figures import (
    MIN_PANEL_SIZE,
    Figure,
    FigureOptions,
    SlicePlane,
)
from hairc.runtime.figures.colormaps import NO_HAIR_COLOUR, palette, viridis
from hairc.runtime.figures.field_slice import field_slice_image
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.render import render_points

FIGURES = ("field", "lengths", "regions", "scalpmap")

__all__ = [
    "FIGURES",
    "NO_HAIR_COLOUR",
    "Figure",
    "FigureOptions",
    "SlicePlane",
    "draw_figure",
    "field_slice_image",
    "figure",
    "length_map_image",
    "palette",
    "panel_size",
    "regions_image",
    "viridis",
]


# ---------------------------------------------------------------- the bare pictures
def _composite_rgb(rgba: np.ndarray, settings: ir.Render) -> np.ndarray:
    background = srgb_to_linear(settings.background)
    return (rgba[..., :3] + (1.0 - rgba[..., 3:4]) * background).astype(np.float32)


def _figure_settings(settings: ir.Render) -> ir.Render:
    """The head lit for a figure: the style's camera and lights, no shadows."""
    return dataclasses.replace(settings, shadows=False)


def length_map_image(
    head: TriangleMesh | None,
    roots: np.ndarray,
    lengths: np.ndarray,
    settings: ir.Render,
    radius: float = 2.0,
) -> np.ndarray:
    """The head rendered with each root splatted (a dot of `radius` pixels, hidden behind
    the head) in the viridis colour of its hair length, shortest dark blue to longest
    yellow (Fig. 4(b)); roots without hair (length <= 0) in grey. Linear RGB (H, W, 3)."""
    from hairc.runtime.figures.length_map import length_colours, length_range

    pts = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    lengths = np.asarray(lengths, dtype=np.float64).reshape(-1)
    if lengths.shape[0] != pts.shape[0]:
        raise ValueError("one length per root expected")
    lo, hi = length_range(lengths)
    colours = length_colours(lengths, lo, hi)
    rgba = render_points(head, pts, srgb_to_linear(colours), _figure_settings(settings), radius)
    return _composite_rgb(rgba, settings)


def regions_image(
    head: TriangleMesh | None,
    roots: np.ndarray,
    region: np.ndarray,
    settings: ir.Render,
    radius: float = 2.0,
) -> np.ndarray:
    """The head with each root splatted in its region's colour (a categorical palette, by
    region index). Linear RGB (H, W, 3)."""
    pts = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    colours = srgb_to_linear(palette(np.asarray(region).reshape(-1)))
    rgba = render_points(head, pts, colours, _figure_settings(settings), radius)
    return _composite_rgb(rgba, settings)


# ---------------------------------------------------------------- the CLI's figures
def panel_size(style: ir.Style, options: FigureOptions) -> int:
    """The height of the figure's panels: `options.size`, else the style's render height,
    at least MIN_PANEL_SIZE."""
    size = options.size if options.size is not None else style.render.height
    return max(int(size), MIN_PANEL_SIZE)


def draw_figure(style: ir.Style, what: str, options: FigureOptions | None = None) -> Figure:
    """`hairc viz WHAT` for "field", "lengths", "regions" or "scalpmap" (the module's
    docstring), with its marks. Raises ValueError for an unknown figure or region,
    BudgetError for a figure over the size limit (before any work)."""
    options = options or FigureOptions()
    if what not in FIGURES:
        raise ValueError(f"unknown figure {what!r}; expected one of {', '.join(FIGURES)}")
    panel = panel_size(style, options)
    if what == "field":
        from hairc.runtime.figures.field_slice import field_figure

        return field_figure(style, options, panel)
    if what == "lengths":
        from hairc.runtime.figures.length_map import lengths_figure

        return lengths_figure(style, options, panel)
    if what == "scalpmap":
        from hairc.runtime.figures.scalp_template import template_figure

        return template_figure(style, options, panel)
    from hairc.runtime.figures.scalp_regions import regions_figure

    return regions_figure(style, options, panel)


def figure(style: ir.Style, what: str, options: FigureOptions | None = None) -> np.ndarray:
    """The picture of `draw_figure`: linear RGB float32 (H, W, 3)."""
    return draw_figure(style, what, options).image
