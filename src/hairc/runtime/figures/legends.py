"""Legends for the figures: a colour bar with ticks (Fig. 4(b)'s lengths), the orientation wheel
and the strength ramp of a field slice (Fig. 4(c)), swatches with labels (regions, "no hair"),
and the "nice" tick values they label."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.figures import draw, font
from hairc.runtime.figures.colormaps import direction_colour

INK = (0.12, 0.12, 0.12)  # sRGB: text and frames on paper
PAPER = (1.0, 1.0, 1.0)


def nice_ticks(lo: float, hi: float, most: int = 6) -> np.ndarray:
    """Round values (1, 2 or 5 times a power of ten apart) in [lo, hi], at most `most` and at
    least two where the interval allows; [lo] for an empty interval."""
    if not hi > lo:
        return np.array([lo])
    span = hi - lo
    for _ in range(2):
        raw = span / max(most - 1, 1)
        power = 10.0 ** math.floor(math.log10(raw))
        step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw * (1 - 1e-9))
        first = math.ceil(lo / step - 1e-9) * step
        ticks = np.arange(first, hi + step * 1e-9, step)
        if len(ticks) >= 2:
            break
        most *= 2
    ticks = np.round(ticks / step) * step  # no 0.30000000000000004
    return ticks[(ticks >= lo - step * 1e-9) & (ticks <= hi + step * 1e-9)]


def tick_label(value: float, step: float) -> str:
    """`value` with as many decimals as the tick step needs."""
    decimals = max(0, -math.floor(math.log10(step) + 1e-9)) if step > 0 else 0
    text = f"{value:.{decimals}f}"
    return "0" if float(text) == 0 else text


def colour_bar(
    image: np.ndarray,
    x: int,
    y: int,
    width: int,
    height: int,
    lo: float,
    hi: float,
    colours: Callable[[np.ndarray], np.ndarray],
    scale: int,
    *,
    unit: str = "",
    factor: float = 1.0,
) -> list[tuple[float, int]]:
    """A vertical colour bar from `lo` (bottom) to `hi` (top) at (x, y) (its top-left),
    `colours(t)` giving the sRGB colour at t in 0..1; ticks on its right labelled with the
    value times `factor` and `unit`. Returns the ticks as (value, pixel row of its centre)."""
    rows = np.arange(height)
    t = 1.0 - (rows + 0.5) / height  # the top row is hi
    strip = srgb_to_linear(colours(t)).astype(np.float32)
    image[y : y + height, x : x + width] = strip[:, None, :]
    frame = np.array([[x, y], [x + width, y], [x + width, y + height], [x, y + height]], float)
    draw.draw_polyline(image, frame, max(1.0, 0.5 * scale), INK, closed=True)
    out: list[tuple[float, int]] = []
    ticks = nice_ticks(lo * factor, hi * factor, most=max(3, min(8, height // (14 * scale))))
    step = float(np.diff(ticks).min()) if len(ticks) > 1 else abs(float(ticks[0])) or 1.0
    for shown in ticks:
        value = shown / factor
        frac = 1.0 if hi == lo else (value - lo) / (hi - lo)
        row = y + int(math.floor((1.0 - frac) * height - 1e-9))
        row = min(max(row, y), y + height - 1)
        yc = row + 0.5
        tick = np.array([[x + width, yc, x + width + 3 * scale, yc]])
        draw.draw_segments(image, tick, max(1.0, 0.5 * scale), INK)
        label = tick_label(shown, step) + (f" {unit}" if unit else "")
        draw.draw_text(image, label, x + width + 5 * scale, yc, scale, INK, valign="middle")
        out.append((float(value), row))
    return out


def direction_wheel(image: np.ndarray, cx: float, cy: float, radius: float, scale: int) -> None:
    """The orientation key of a field slice: the disc of directions seen along the plane's
    normal, the colour of a unit vector at its orthographic projection (hue = its in-plane
    angle, saturation = the projection's length, so the centre is a vector straight through
    the plane), at full brightness; angle labels around it."""
    r = int(math.ceil(radius)) + 2
    x0, y0 = int(math.floor(cx)) - r, int(math.floor(cy)) - r
    yy, xx = np.mgrid[y0 : y0 + 2 * r + 1, x0 : x0 + 2 * r + 1]
    dx = (xx + 0.5 - cx) / radius
    dy = (cy - (yy + 0.5)) / radius
    rho = np.hypot(dx, dy)
    colour = srgb_to_linear(direction_colour(np.arctan2(dy, dx), np.minimum(rho, 1.0), 1.0))
    cov = np.clip((1.0 - rho) * radius + 0.5, 0.0, 1.0)[..., None].astype(np.float32)
    ih, iw = image.shape[:2]
    sl = (slice(max(y0, 0), min(y0 + 2 * r + 1, ih)), slice(max(x0, 0), min(x0 + 2 * r + 1, iw)))
    local = (slice(sl[0].start - y0, sl[0].stop - y0), slice(sl[1].start - x0, sl[1].stop - x0))
    image[sl] = image[sl] * (1.0 - cov[local]) + colour[local] * cov[local]
    draw.draw_polyline(image, draw.circle_points(cx, cy, radius), max(1.0, 0.5 * scale), INK,
                       closed=True)  # fmt: skip
    gap = 3 * scale
    draw.draw_text(image, "0\u00b0", cx + radius + gap, cy, scale, INK, valign="middle")
    draw.draw_text(image, "90\u00b0", cx, cy - radius - gap, scale, INK, align="centre",
                   valign="bottom")  # fmt: skip
    draw.draw_text(image, "180\u00b0", cx - radius - gap, cy, scale, INK, align="right",
                   valign="middle")  # fmt: skip
    draw.draw_text(image, "270\u00b0", cx, cy + radius + gap, scale, INK, align="centre")


def brightness_ramp(
    image: np.ndarray,
    x: int,
    y: int,
    width: int,
    height: int,
    brightness: Callable[[np.ndarray], np.ndarray],
    top: float,
    scale: int,
) -> list[tuple[float, int]]:
    """A horizontal ramp of grey from black (strength 0, left) to white (strength `top`,
    right), its columns spaced evenly in strength and shaded `brightness(strength)`, with tick
    labels below. Returns the ticks as (strength, pixel column of its centre)."""
    s = (np.arange(width) + 0.5) / width * top
    grey = srgb_to_linear(np.clip(brightness(s), 0.0, 1.0)).astype(np.float32)
    image[y : y + height, x : x + width] = grey[None, :, None]
    frame = np.array([[x, y], [x + width, y], [x + width, y + height], [x, y + height]], float)
    draw.draw_polyline(image, frame, max(1.0, 0.5 * scale), INK, closed=True)
    ticks = nice_ticks(0.0, top, most=max(2, min(6, width // (24 * scale))))
    step = float(np.diff(ticks).min()) if len(ticks) > 1 else 1.0
    out = []
    for value in ticks:
        col = min(x + int(math.floor(value / top * width)), x + width - 1)
        xc = col + 0.5
        draw.draw_segments(image, np.array([[xc, y + height, xc, y + height + 3 * scale]]),
                           max(1.0, 0.5 * scale), INK)  # fmt: skip
        draw.draw_text(image, tick_label(float(value), step), xc, y + height + 5 * scale, scale,
                       INK, align="centre")  # fmt: skip
        out.append((float(value), col))
    return out


def swatches(
    image: np.ndarray,
    x: int,
    y: int,
    entries: Sequence[tuple[Sequence[float], str]],
    scale: int,
) -> int:
    """A column of colour squares with labels (sRGB colour, text) from (x, y); returns the y
    below the last."""
    box = font.CAP_HEIGHT * scale + 2 * scale
    for colour, label in entries:
        draw.fill_rect(image, x, y, x + box, y + box, colour)
        frame = np.array([[x, y], [x + box, y], [x + box, y + box], [x, y + box]], float)
        draw.draw_polyline(image, frame, max(1.0, 0.5 * scale), INK, closed=True)
        draw.draw_text(image, label, x + box + 4 * scale, y + 0.5 * box, scale, INK,
                       valign="middle")  # fmt: skip
        y += box + 4 * scale
    return y
