"""Drawing on a figure: text, antialiased lines and discs, rectangles, composited onto linear
RGB float32 pictures (H, W, 3) in place.

Every mark is a coverage mask (0..1 per pixel) blended once with its colour, so overlapping
pieces of one mark (the joints of a polyline) do not darken twice. Colours are given sRGB-encoded
(as a user picks them) and decoded to linear light here. Coordinates are pixels, x right and y
down, (0, 0) the top-left corner of the top-left pixel: pixel (i, j) has its centre at
(j + 0.5, i + 0.5). Everything is deterministic: no fonts or libraries of the system are read."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.figures import font
from hairc.runtime.kernel_ops import ENTRY, as_int, max2, min2

Colour = Sequence[float]  # sRGB-encoded 0..1


def linear(colour: Colour) -> np.ndarray:
    """float32 (3,): an sRGB-encoded colour in linear light."""
    return srgb_to_linear(np.asarray(colour, dtype=np.float64)).astype(np.float32)


def blend(
    image: np.ndarray, coverage: np.ndarray, colour: Colour, x: int = 0, y: int = 0, alpha=1.0
) -> None:
    """Composite `colour` over `image` with `coverage` (h, w) placed with its top-left at
    pixel (x, y) (clipped at the picture's edges), times `alpha`."""
    h, w = coverage.shape
    ih, iw = image.shape[:2]
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + w, iw), min(y + h, ih)
    if x1 <= x0 or y1 <= y0:
        return
    a = coverage[y0 - y : y1 - y, x0 - x : x1 - x, None] * np.float32(alpha)
    region = image[y0:y1, x0:x1]
    region *= 1.0 - a
    region += a * linear(colour)


def fill_rect(image: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: Colour):
    """Fill the pixels whose centres lie in [x0, x1) x [y0, y1)."""
    ih, iw = image.shape[:2]
    c0, c1 = max(int(np.ceil(x0 - 0.5)), 0), min(int(np.ceil(x1 - 0.5)), iw)
    r0, r1 = max(int(np.ceil(y0 - 0.5)), 0), min(int(np.ceil(y1 - 0.5)), ih)
    if c1 > c0 and r1 > r0:
        image[r0:r1, c0:c1] = linear(colour)


# ---------------------------------------------------------------- text
def text_box(text: str, scale: int) -> tuple[int, int]:
    """(width, height) of `text` drawn at `scale`: the glyphs' box, descenders included."""
    return font.text_size(text, scale)


def text_box_at(
    text: str, x: float, y: float, scale: int, *, align: str = "left", valign: str = "top"
) -> tuple[int, int, int, int]:
    """The box (x0, y0, x1, y1) `draw_text` would draw `text` in, drawing nothing."""
    w, h = font.text_size(text, scale)
    dx = {"left": 0.0, "centre": 0.5, "right": 1.0}[align] * w
    dy = {"top": 0.0, "middle": 0.5 * font.CAP_HEIGHT * scale,
          "baseline": font.CAP_HEIGHT * scale, "bottom": h}[valign]  # fmt: skip
    x0 = int(round(x - dx))
    y0 = int(round(y - dy))
    return x0, y0, x0 + w, y0 + h


def draw_text(
    image: np.ndarray,
    text: str,
    x: float,
    y: float,
    scale: int,
    colour: Colour = (0.0, 0.0, 0.0),
    *,
    align: str = "left",
    valign: str = "top",
    halo: Colour | None = None,
    halo_width: int | None = None,
) -> tuple[int, int, int, int]:
    """Draw one line of `text` with its `align` ("left", "centre", "right") edge at x and its
    `valign` ("top": the capitals' top, "middle": half the capitals' height, "baseline",
    "bottom": the descenders' bottom) at y; with `halo`, over an outline of that colour
    `halo_width` pixels wide (default: the scale), which keeps a label legible over a picture.
    Returns the box drawn, (x0, y0, x1, y1), halo excluded."""
    cov = font.text_coverage(text, scale)
    h, w = cov.shape
    x0, y0, _, _ = text_box_at(text, x, y, scale, align=align, valign=valign)
    if halo is not None:
        r = scale if halo_width is None else int(halo_width)
        blend(image, dilate(cov, r), halo, x0 - r, y0 - r)
    blend(image, cov, colour, x0, y0)
    return x0, y0, x0 + w, y0 + h


def dilate(coverage: np.ndarray, radius: int) -> np.ndarray:
    """The coverage grown by `radius` pixels (a disc-shaped maximum filter), padded by radius
    on every side."""
    h, w = coverage.shape
    out = np.zeros((h + 2 * radius, w + 2 * radius), dtype=np.float32)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dx * dx + dy * dy > radius * radius + radius:
                continue
            view = out[radius + dy : radius + dy + h, radius + dx : radius + dx + w]
            np.maximum(view, coverage, out=view)
    return out


# ---------------------------------------------------------------- lines and discs
@njit(**ENTRY)
def _segments_coverage(segments, width, out):
    """Max-accumulate the coverage of capsules of `width` about segments (S, 4) of
    (x0, y0, x1, y1): 1 within width / 2 of the segment, falling to 0 over one pixel."""
    h, w = out.shape
    half = 0.5 * width
    for s in range(segments.shape[0]):
        ax, ay, bx, by = segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]
        lo_x = as_int(max2(np.floor(min2(ax, bx) - half - 1.0), 0))
        hi_x = as_int(min2(np.ceil(max2(ax, bx) + half + 1.0), w - 1))
        lo_y = as_int(max2(np.floor(min2(ay, by) - half - 1.0), 0))
        hi_y = as_int(min2(np.ceil(max2(ay, by) + half + 1.0), h - 1))
        ex, ey = bx - ax, by - ay
        ee = ex * ex + ey * ey
        for i in range(lo_y, hi_y + 1):
            py = i + 0.5
            for j in range(lo_x, hi_x + 1):
                px = j + 0.5
                t = 0.0
                if ee > 0.0:
                    t = min2(max2(((px - ax) * ex + (py - ay) * ey) / ee, 0.0), 1.0)
                dx = px - (ax + t * ex)
                dy = py - (ay + t * ey)
                c = half + 0.5 - np.sqrt(dx * dx + dy * dy)
                if c > 1.0:
                    c = 1.0
                if c > out[i, j]:
                    out[i, j] = c


def polyline_segments(points: np.ndarray, closed: bool = False) -> np.ndarray:
    """float64 (S, 4): the segments joining consecutive points (N, 2), and the last to the
    first when `closed`."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        return np.zeros((0, 4))
    q = np.roll(p, -1, axis=0) if closed else p[1:]
    a = p if closed else p[:-1]
    return np.concatenate([a, q], axis=1)


def segments_coverage(shape: tuple[int, int], segments: np.ndarray, width: float) -> np.ndarray:
    """float32 (h, w): the antialiased coverage of line segments (S, 4) `width` pixels wide."""
    out = np.zeros(shape, dtype=np.float32)
    seg = np.ascontiguousarray(np.asarray(segments, dtype=np.float64).reshape(-1, 4))
    if len(seg):
        _segments_coverage(seg, float(width), out)
    return out


def draw_segments(
    image: np.ndarray, segments: np.ndarray, width: float, colour: Colour, alpha: float = 1.0
) -> None:
    """Draw line segments (S, 4) of (x0, y0, x1, y1), `width` pixels wide, antialiased."""
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    seg = seg[np.all(np.isfinite(seg), axis=1)]
    if not len(seg):
        return
    pad = 0.5 * width + 2.0  # the coverage's box: the segments' with the line's reach
    ih, iw = image.shape[:2]
    x0 = int(max(np.floor(min(seg[:, 0].min(), seg[:, 2].min()) - pad), 0))
    y0 = int(max(np.floor(min(seg[:, 1].min(), seg[:, 3].min()) - pad), 0))
    x1 = int(min(np.ceil(max(seg[:, 0].max(), seg[:, 2].max()) + pad), iw))
    y1 = int(min(np.ceil(max(seg[:, 1].max(), seg[:, 3].max()) + pad), ih))
    if x1 <= x0 or y1 <= y0:
        return
    local = seg - np.array([x0, y0, x0, y0], dtype=np.float64)
    blend(image, segments_coverage((y1 - y0, x1 - x0), local, width), colour, x0, y0, alpha)


def draw_polyline(
    image: np.ndarray,
    points: np.ndarray,
    width: float,
    colour: Colour,
    *,
    closed: bool = False,
    alpha: float = 1.0,
) -> None:
    draw_segments(image, polyline_segments(points, closed), width, colour, alpha)


def arrow_segments(tail: Sequence[float], head: Sequence[float], size: float) -> np.ndarray:
    """float64 (3, 4): an arrow from `tail` to `head` with a chevron of arms `size` long."""
    t = np.asarray(tail, dtype=np.float64)
    h = np.asarray(head, dtype=np.float64)
    d = h - t
    n = float(np.hypot(*d))
    if n == 0.0:
        return np.zeros((0, 4))
    d /= n
    side = np.array([-d[1], d[0]])
    left = h - size * (d * 0.8 + side * 0.6)
    right = h - size * (d * 0.8 - side * 0.6)
    return np.array([[*t, *h], [*h, *left], [*h, *right]])


def disc_coverage(shape: tuple[int, int], cx: float, cy: float, radius: float) -> np.ndarray:
    """float32 (h, w): an antialiased filled disc."""
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]]
    d = np.hypot(xx + 0.5 - cx, yy + 0.5 - cy)
    return np.clip(radius + 0.5 - d, 0.0, 1.0).astype(np.float32)


def circle_points(cx: float, cy: float, radius: float, n: int = 0) -> np.ndarray:
    """(n, 2): points around a circle (closed polyline; n from the radius when 0)."""
    n = n or max(24, int(2.0 * np.pi * radius / 3.0))
    a = np.arange(n) * (2.0 * np.pi / n)
    return np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], axis=1)
