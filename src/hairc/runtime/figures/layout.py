"""The layout the head figures share (Fig. 4(a), 4(b)): a header line; the head seen by the
style's camera beside the flattened scalp map, each titled; a legend column on the right; and
a caption under the map. Also the head's picture itself (`head_view`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from hairc import ir
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.figures import check_figure_size, font, text_scale
from hairc.runtime.mesh import TriangleMesh

MAX_SUPERSAMPLED_SIDE = 8192  # the renderer's supersampled-image limit, per side


@dataclass(frozen=True)
class HeadMapLayout:
    scale: int
    gap: int
    line: int
    width: int
    height: int
    head: tuple[int, int, int, int]  # x, y, width, height
    map: tuple[int, int, int]  # x, y, size
    legend: tuple[int, int, int]  # x, y, width
    caption_y: int


def head_map_layout(
    head_width: int, panel: int, legend_width: int, caption_lines: int, what: str
) -> HeadMapLayout:
    """Place a head picture head_width x panel, a panel x panel map, a legend `legend_width`
    wide (in font pixels at scale 1: it grows with the scale) and `caption_lines` under the
    map; BudgetError when the whole exceeds the figure limit."""
    s = text_scale(panel)
    gap = 8 * s
    line = font.LINE_HEIGHT * s
    top = gap + line + gap + line + gap // 2
    legend = legend_width * s
    width = gap + head_width + gap + panel + 2 * gap + legend + gap
    caption_y = top + panel + gap // 2
    height = caption_y + caption_lines * line + gap
    check_figure_size(width, height, what)
    return HeadMapLayout(
        scale=s,
        gap=gap,
        line=line,
        width=width,
        height=height,
        head=(gap, top, head_width, panel),
        map=(gap + head_width + gap, top, panel),
        legend=(gap + head_width + gap + panel + 2 * gap, top, legend),
        caption_y=caption_y,
    )


def view_settings(settings: ir.Render, panel: int) -> ir.Render:
    """The style's camera and lights for a head picture `panel` pixels tall, the style's
    aspect, no shadows, supersampled as the style asks within the renderer's limit."""
    width = max(1, int(round(panel * settings.width / settings.height)))
    ss = max(1, min(settings.supersample, MAX_SUPERSAMPLED_SIDE // max(width, panel)))
    return dataclasses.replace(
        settings, width=width, height=panel, supersample=ss, shadows=False, transparent=False
    )


def head_view(
    head: TriangleMesh | None,
    points: np.ndarray,
    colours_srgb: np.ndarray,
    settings: ir.Render,
    radius: float,
    face_colours_srgb: np.ndarray | None = None,
) -> np.ndarray:
    """The head by `settings` with dots at `points` in their sRGB colours (hidden behind the
    head), the head's triangles in `face_colours_srgb` (default: the head colour), on the
    style's background. Linear RGB float32 (H, W, 3)."""
    from hairc.runtime.render import render_points

    faces = None if face_colours_srgb is None else srgb_to_linear(face_colours_srgb)
    rgba = render_points(head, points, srgb_to_linear(colours_srgb), settings, radius,
                         face_colours=faces)  # fmt: skip
    background = srgb_to_linear(settings.background)
    return (rgba[..., :3] + (1.0 - rgba[..., 3:4]) * background).astype(np.float32)


def face_centres(head: TriangleMesh) -> np.ndarray:
    v = np.asarray(head.vertices, dtype=np.float64)
    f = np.asarray(head.faces, dtype=np.int64)
    return (v[f[:, 0]] + v[f[:, 1]] + v[f[:, 2]]) / 3.0


def scalp_faces(head: TriangleMesh) -> np.ndarray:
    """bool (F,): the faces roots may grow on (the mesh's scalp; all when it has none)."""
    if head.scalp is not None:
        return np.asarray(head.scalp, dtype=bool)
    return np.ones(head.faces.shape[0], dtype=bool)
