"""The paper's Fig. 4 as figures for the docs (`hairc viz`), drawn from the IR alone:

    scalp_regions.py  Fig. 4(a)  the head and its scalp regions, and the flattened scalp map
    length_map.py     Fig. 4(b)  the hair length over the scalp, with a colour bar in cm
    field_slice.py    Fig. 4(c)  slices of the field, hue = orientation, brightness = strength,
                                 the head's outline, optionally evenly spaced field lines
                                 (streamlines.py)
    scalp_map.py      the flattened scalp map (§2) as a panel: degree grid and labels

and what they draw with: font.py (an embedded bitmap font, so text is the same bytes on every
machine), draw.py (antialiased lines, discs, text), legends.py (colour bars, the orientation
wheel, swatches), colormaps.py (viridis, the region palette, the direction colours).

A figure is linear RGB float32 (H, W, 3) on white paper, ready for `image_io.write_image`.
Its size is checked against MAX_FIGURE_PIXELS before any work (BudgetError)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hairc.errors import BudgetError
from hairc.ir.limits import MAX_PANEL_SIZE, MIN_PANEL_SIZE  # noqa: F401  (the CLI's range too)

MAX_FIGURE_PIXELS = 4096 * 4096  # a figure's whole picture, legends included


@dataclass(frozen=True)
class SlicePlane:
    """A slice plane of the field figure: perpendicular to world `axis` ("x", "y" or "z") at
    the world coordinate `offset` metres along it (None: through the scalp centroid)."""

    axis: str
    offset: float | None = None


@dataclass(frozen=True)
class FigureOptions:
    """How `hairc viz` draws a figure. `size`: the height of each panel in pixels (None: the
    style's render height); `planes`, `lines` (field lines over the slices), `extent` (the side
    of each slice in metres, None: fitted to the head) and `region` (the field felt by strands
    of that region, §3.1; None: every primitive) apply to the field figure."""

    size: int | None = None
    planes: tuple[SlicePlane, ...] = (SlicePlane("x"),)
    lines: bool = False
    extent: float | None = None
    region: str | None = None


@dataclass
class Figure:
    """A drawn figure: `image` linear RGB float32 (H, W, 3) and `marks`, where its parts are
    (panel boxes, tick positions, label boxes), for tests and for callers that crop."""

    image: np.ndarray
    marks: dict[str, Any] = field(default_factory=dict)


def text_scale(panel: int) -> int:
    """The font's integer scale for panels `panel` pixels tall: capitals about 2 % of it."""
    return max(1, int(round(panel / 360)))


def check_figure_size(width: int, height: int, what: str) -> None:
    """BudgetError when a figure of width x height pixels exceeds MAX_FIGURE_PIXELS."""
    if width * height > MAX_FIGURE_PIXELS:
        raise BudgetError(
            f"the {what} figure would be {width} x {height} = {width * height:,} pixels, over "
            f"the figure limit of {MAX_FIGURE_PIXELS:,} pixels",
            hint="make its panels smaller with --size (or use fewer --plane)",
        )


def fitting(titles: tuple[str, ...], width: int, scale: int) -> str:
    """The first of `titles` (longest first) that fits in `width` pixels at `scale`, or ""."""
    from hairc.runtime.figures.font import text_size

    return next((t for t in titles if text_size(t, scale)[0] <= width), "")


def paper(width: int, height: int) -> np.ndarray:
    """A blank figure: white, linear RGB float32."""
    return np.ones((height, width, 3), dtype=np.float32)
