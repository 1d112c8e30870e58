"""The flattened scalp map of §2 as a figure panel: "the 2D polar coordinates of a few points,
which have been interactively selected in a flattened map of the scalp. The center of this map
aligns with the top center of the scalp."

A point at (azimuth, polar) about the scalp centroid (`scalp.flatten`) is drawn at distance
proportional to its polar angle from the disc's centre (the crown), in the direction of its
azimuth, the map seen from above: front (azimuth 0) up, the character's left (90 deg) on the
left, back (180) down, right (270) on the right; azimuth grows counter-clockwise. The rim is a
whole multiple of 30 degrees of polar angle beyond every region's contour. Rings every 30
degrees of polar angle and spokes every 30 of azimuth are labelled in degrees. Under the map,
each pixel shows the head's surface where the ray from the centroid leaves it (`collision`'s
exact outermost hits): skin on the scalp, paler skin off it (where no root can grow)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hairc import ir
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.figures import draw, fitting, font
from hairc.runtime.figures.legends import INK
from hairc.runtime.mesh import TriangleMesh

GRID_STEP = math.radians(30.0)
NO_SURFACE = (0.90, 0.90, 0.90)  # sRGB: map pixels where the ray misses the head
GRID_COLOUR = (0.15, 0.15, 0.15)
GRID_ALPHA = 0.35
CARDINAL = {0: "front", 90: "left", 180: "back", 270: "right"}
COMPACT_RADIUS = 8  # lines of text: a map with a smaller radius is compact
RING_LABEL_SPOKES = (225.0, 135.0, 315.0, 45.0, 255.0, 105.0, 285.0, 75.0)  # degrees, in order


@dataclass(frozen=True)
class MapFrame:
    """A scalp map in a square panel of `size` pixels: the crown at (cx, cy), the rim (polar
    angle `rim` radians) `radius` pixels from it."""

    size: int
    cx: float
    cy: float
    radius: float
    rim: float
    compact: bool = False  # a small map: azimuth labels every 90 degrees, no words

    def to_pixels(self, azimuth: np.ndarray, polar: np.ndarray) -> np.ndarray:
        """(..., 2) pixel coordinates (x right, y down) of map points."""
        k = self.radius / self.rim
        a = np.asarray(azimuth, dtype=np.float64)
        p = np.asarray(polar, dtype=np.float64)
        return np.stack([self.cx - k * p * np.sin(a), self.cy - k * p * np.cos(a)], axis=-1)

    def pixel_angles(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(azimuth, polar, on_map) (size, size) at the pixel centres; on_map inside the rim."""
        yy, xx = np.mgrid[0 : self.size, 0 : self.size]
        dx = xx + 0.5 - self.cx
        dy = yy + 0.5 - self.cy
        polar = np.hypot(dx, dy) * (self.rim / self.radius)
        azimuth = np.arctan2(-dx, -dy)
        return azimuth, polar, polar <= self.rim


def map_frame(size: int, regions: tuple[ir.Region, ...], scale: int) -> MapFrame:
    """The map for `regions` in a panel of `size` pixels, room left for the rim's labels."""
    top = max((p.polar for r in regions for p in r.contour), default=math.radians(90.0))
    rim = min(max(math.ceil(top / GRID_STEP - 1e-9), 3), 6) * GRID_STEP
    line = font.LINE_HEIGHT * scale
    degrees = draw.text_box("270\u00b0", scale)[0] + 6 * scale
    words = draw.text_box("right", scale)[0] // 2
    radius = 0.5 * size - max(degrees + words, 2 * line + 6 * scale)
    compact = radius < COMPACT_RADIUS * line
    if compact:  # no words: the margins of one line of degrees
        radius = 0.5 * size - max(degrees, line + 6 * scale)
    return MapFrame(size, 0.5 * size, 0.5 * size, max(radius, 8.0), rim, compact)


def surface_on_map(
    head: TriangleMesh, centroid: np.ndarray, azimuth: np.ndarray, polar: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(points (..., 3), face (...)): where the ray from the centroid in each map direction
    leaves the head (its outermost crossing), and the face it crosses there (-1: none)."""
    from hairc.runtime.collision import build_ray_grid, outermost_hits

    a = np.asarray(azimuth, dtype=np.float64)
    p = np.asarray(polar, dtype=np.float64)
    d = np.stack([np.sin(p) * np.sin(a), np.cos(p), np.sin(p) * np.cos(a)], axis=-1)
    flat = d.reshape(-1, 3)
    if head.faces.shape[0] == 0:
        return np.zeros(d.shape), np.full(a.shape, -1, dtype=np.int64)
    grid = build_ray_grid(head, centroid, 256)
    t, face = outermost_hits(grid, flat)
    points = np.asarray(centroid, dtype=np.float64) + flat * t[:, None]
    return points.reshape(d.shape), face.reshape(a.shape)


def base_tile(
    m: MapFrame, head: TriangleMesh, face: np.ndarray, on_map: np.ndarray, settings: ir.Render
) -> np.ndarray:
    """The map's picture under any overlay, linear RGB: paper outside the rim; inside, the
    head's skin where a ray meets the scalp, paler skin where it meets the rest of the head,
    light grey where it misses."""
    tile = np.ones((m.size, m.size, 3), dtype=np.float32)
    skin = np.asarray(settings.head_colour, dtype=np.float64)
    scalp = (
        np.asarray(head.scalp, dtype=bool)
        if head.scalp is not None
        else np.ones(head.faces.shape[0], dtype=bool)
    )
    hit = face >= 0
    on_scalp = np.zeros_like(hit)
    on_scalp[hit] = scalp[face[hit]]
    colours = np.where(on_scalp[..., None], skin, 0.45 * skin + 0.55)
    colours = np.where(hit[..., None], colours, np.asarray(NO_SURFACE))
    tile[on_map] = srgb_to_linear(colours[on_map]).astype(np.float32)
    return tile


def draw_grid(
    tile: np.ndarray,
    m: MapFrame,
    scale: int,
    avoid: Sequence[tuple[float, float, float, float]] = (),
) -> None:
    """The rings, the spokes, the rim and their degree labels. The rings' labels go down the
    spoke that keeps them clearest of the boxes `avoid` (x0, y0, x1, y1: the regions' names),
    and a ring's label that would still come within a line's height of one is left out."""
    width = max(1.0, 0.4 * scale)
    segs = []
    rings = int(round(m.rim / GRID_STEP))
    for k in range(1, rings):
        r = m.radius * k / rings
        segs.append(draw.polyline_segments(draw.circle_points(m.cx, m.cy, r), closed=True))
    for k in range(12):
        a = k * GRID_STEP
        ends = m.to_pixels(np.array([a, a]), np.array([0.0, m.rim]))
        segs.append(ends.reshape(1, 4))
    draw.draw_segments(tile, np.concatenate(segs), width, GRID_COLOUR, GRID_ALPHA)
    rim = draw.circle_points(m.cx, m.cy, m.radius)
    draw.draw_polyline(tile, rim, max(1.0, 0.6 * scale), INK, closed=True)
    gap = 4 * scale
    line = font.LINE_HEIGHT * scale
    for k in range(12):
        deg = 30 * k
        if m.compact and deg % 90:
            continue
        a = math.radians(deg)
        x, y = m.to_pixels(a, m.rim + gap * m.rim / m.radius)
        label = f"{deg}\u00b0"
        sin, cos = -math.sin(a), -math.cos(a)  # the label's direction in the picture
        align = "centre" if abs(sin) < 0.3 else ("left" if sin > 0 else "right")
        valign = "middle" if abs(cos) < 0.3 else ("top" if cos > 0 else "bottom")
        box = draw.draw_text(tile, label, x, y, scale, INK, align=align, valign=valign)
        word = None if m.compact else CARDINAL.get(deg)
        if word is not None:  # under the degrees, or above them at the top
            wy = box[1] - gap // 2 if deg == 0 else box[1] + line
            wv = "bottom" if deg == 0 else "top"
            wx = {"left": box[0], "right": box[2], "centre": 0.5 * (box[0] + box[2])}[align]
            draw.draw_text(tile, word, wx, wy, scale, INK, align=align, valign=wv)
    boxes = [tuple(b) for b in avoid]
    labels = [f"{round(math.degrees(m.rim * k / rings))}\u00b0" for k in range(1, rings + 1)]
    along = _ring_label_spoke(m, labels, scale, boxes)
    for k, label in enumerate(labels, start=1):
        x, y = m.to_pixels(along, _ring_label_polar(m, k, rings, scale))
        if any(_gap(_centred_box(label, x, y, scale), b) < line for b in boxes):
            continue
        draw.draw_text(tile, label, x, y, scale, INK, align="centre", valign="middle",
                       halo=(1, 1, 1), halo_width=scale)  # fmt: skip


def _ring_label_polar(m: MapFrame, k: int, rings: int, scale: int) -> float:
    """Where ring k's label is centred: on the ring, the rim's just inside it (clear of the
    azimuth labels outside)."""
    polar = m.rim * k / rings
    if k == rings:
        polar -= 0.7 * font.LINE_HEIGHT * scale * m.rim / m.radius
    return polar


def _centred_box(text: str, x: float, y: float, scale: int) -> tuple[float, float, float, float]:
    w, _ = draw.text_box(text, scale)
    h = font.CAP_HEIGHT * scale
    return x - 0.5 * w - scale, y - 0.5 * h - scale, x + 0.5 * w + scale, y + 0.5 * h + scale


def _gap(a: Sequence[float], b: Sequence[float]) -> float:
    """The distance between two boxes (x0, y0, x1, y1); 0 where they overlap."""
    dx = max(b[0] - a[2], a[0] - b[2], 0.0)
    dy = max(b[1] - a[3], a[1] - b[3], 0.0)
    return math.hypot(dx, dy)


def _ring_label_spoke(
    m: MapFrame, labels: Sequence[str], scale: int, avoid: Sequence[Sequence[float]]
) -> float:
    """The azimuth (radians) of the spoke between two labelled ones along which the most ring
    labels keep a line's height from the boxes `avoid`, the farthest from them among those
    (the first of RING_LABEL_SPOKES on a tie)."""
    if not avoid:
        return math.radians(RING_LABEL_SPOKES[0])
    rings = len(labels)
    line = font.LINE_HEIGHT * scale
    best, best_key = math.radians(RING_LABEL_SPOKES[0]), (-1, -1.0)
    for deg in RING_LABEL_SPOKES:
        a = math.radians(deg)
        gaps = []
        for k, label in enumerate(labels, start=1):
            x, y = m.to_pixels(a, _ring_label_polar(m, k, rings, scale))
            box = _centred_box(label, x, y, scale)
            gaps.append(min(_gap(box, b) for b in avoid))
        key = (sum(g >= line for g in gaps), min(gaps))
        if key[0] > best_key[0] or (key[0] == best_key[0] and key[1] > best_key[1] + 1e-9):
            best, best_key = a, key
    return best


def background_legend(settings: ir.Render) -> list[tuple[tuple[float, ...], str]]:
    """The swatches that explain the map's ground: (sRGB colour, label)."""
    skin = np.asarray(settings.head_colour, dtype=np.float64)
    return [
        (tuple(skin), "scalp"),
        (tuple(0.45 * skin + 0.55), "rest of the head"),
    ]


def region_label_point(mask: np.ndarray) -> tuple[float, float] | None:
    """Where a region's name goes: the centroid of its pixels, or the pixel of the region
    nearest to it when the centroid falls outside (a crescent); None for no pixel."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return None
    cx, cy = float(xs.mean()) + 0.5, float(ys.mean()) + 0.5
    if mask[int(cy), int(cx)]:
        return cx, cy
    k = int(np.argmin((xs + 0.5 - cx) ** 2 + (ys + 0.5 - cy) ** 2))
    return float(xs[k]) + 0.5, float(ys[k]) + 0.5


def contour_pixels(region: ir.Region, m: MapFrame) -> np.ndarray:
    """(N, 2): the region's densified contour (`scalp.region_polygon`) in the panel's pixels."""
    from hairc.runtime.scalp import region_polygon

    x, y = region_polygon(region)  # the disc x = polar sin(azimuth), y = polar cos(azimuth)
    if not x.size:
        return np.zeros((0, 2))
    k = m.radius / m.rim
    return np.stack([m.cx - k * x, m.cy - k * y], axis=1)


def place_map(
    image: np.ndarray, tile: np.ndarray, mx: int, my: int, gap: int, line: int, caption_y: int,
    scale: int,
) -> None:  # fmt: skip
    """The map's tile into a figure at (mx, my), with its title above it (the longest that
    fits) and, from `caption_y` on, the two lines that say how to read it."""
    size = tile.shape[0]
    image[my : my + size, mx : mx + size] = tile
    title = fitting(("the flattened scalp, seen from above", "the flattened scalp", "scalp map"),
                    size + 2 * gap, scale)  # fmt: skip
    draw.draw_text(image, title, mx, my - gap // 2, scale, INK, valign="bottom")
    draw.draw_text(image, "azimuth around the crown, 0\u00b0 at the front", mx, caption_y, scale,
                   INK)  # fmt: skip
    draw.draw_text(image, "polar angle out from the crown (centre)", mx, caption_y + line,
                   scale, INK)  # fmt: skip
