"""Evenly spaced field lines of a planar field, for `hairc viz field --lines` (Jobard and Lefer
1997, "Creating evenly-spaced streamlines of arbitrary density").

The field is sampled at pixel centres: (fx, fy) its components along the picture's x (right)
and y (down) axes, and `valid` where a line may run (outside the head, where the field is not
negligible). A line is traced from a seed both ways with second-order (midpoint) steps of
`step` pixels along the normalised, bilinearly interpolated field; it stops at the picture's
edge, where the field is invalid or turns back by more than 90 degrees in one step (a source or
a sink), and where it comes within `d_test` of another line or of its own earlier part (a
closed loop). Lines shorter than `min_length` are dropped. Seeds are taken first beside the
finished lines (d_sep to either side, every d_sep along them, in the order the lines were
made), then from a raster of candidates d_sep apart, and a seed closer than d_sep to a line is
skipped: so lines are about d_sep apart everywhere, and the result depends only on the field.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc.runtime.kernel_ops import ENTRY, HELPER, as_int, empty, max2, min2, zeros


@njit(**HELPER)
def _direction(fx, fy, valid, x, y):
    """The unit field direction at (x, y) (bilinear between pixel centres), or (0, 0, False)
    off the picture, at an invalid pixel, or where the field vanishes."""
    h, w = fx.shape
    if not (0.0 <= x < w and 0.0 <= y < h):
        return 0.0, 0.0, False
    if not valid[as_int(y), as_int(x)]:
        return 0.0, 0.0, False
    gx = min2(max2(x - 0.5, 0.0), w - 1.0)
    gy = min2(max2(y - 0.5, 0.0), h - 1.0)
    j0 = min2(as_int(gx), w - 2) if w > 1 else 0
    i0 = min2(as_int(gy), h - 2) if h > 1 else 0
    j1 = min2(j0 + 1, w - 1)
    i1 = min2(i0 + 1, h - 1)
    tx = gx - j0
    ty = gy - i0
    vx = (fx[i0, j0] * (1 - tx) + fx[i0, j1] * tx) * (1 - ty) + (
        fx[i1, j0] * (1 - tx) + fx[i1, j1] * tx
    ) * ty
    vy = (fy[i0, j0] * (1 - tx) + fy[i0, j1] * tx) * (1 - ty) + (
        fy[i1, j0] * (1 - tx) + fy[i1, j1] * tx
    ) * ty
    n = math.sqrt(vx * vx + vy * vy)
    if n <= 1e-12:
        return 0.0, 0.0, False
    return vx / n, vy / n, True


@njit(**HELPER)
def _too_close(x, y, dist, line, arc, skip, px, py, pline, parc, alive, cell_head, nxt, cs, gw, gh):
    """Whether a live point of another line, or of `line` more than `skip` steps of arc away,
    lies within `dist` of (x, y)."""
    ci = as_int(x / cs)
    cj = as_int(y / cs)
    d2 = dist * dist
    for a in range(max2(ci - 1, 0), min2(ci + 2, gw)):
        for b in range(max2(cj - 1, 0), min2(cj + 2, gh)):
            k = cell_head[b * gw + a]
            while k >= 0:
                if alive[pline[k]] and (pline[k] != line or abs(parc[k] - arc) > skip):
                    ex = px[k] - x
                    ey = py[k] - y
                    if ex * ex + ey * ey < d2:
                        return True
                k = nxt[k]
    return False


@njit(**ENTRY)
def _trace(fx, fy, valid, d_sep, d_test, step, min_length, max_points):
    h, w = fx.shape
    cs = d_sep
    gw = as_int(w / cs) + 1
    gh = as_int(h / cs) + 1
    cell_head = empty(gw * gh, np.int64)
    for c in range(gw * gh):
        cell_head[c] = -1
    px = empty(max_points, np.float64)
    py = empty(max_points, np.float64)
    pline = empty(max_points, np.int64)
    parc = empty(max_points, np.int64)
    nxt = empty(max_points, np.int64)
    alive = zeros(max_points, np.bool_)
    n_pts = 0
    line_start = empty(max_points + 1, np.int64)
    line_end = empty(max_points + 1, np.int64)
    n_lines = 0
    skip = as_int(math.ceil(3.0 * d_test / step)) + 2
    per_line = as_int(2.0 * (w + h) * 4 / step) + 4  # no line is longer than this
    queue_line = 0  # the finished line whose sides are being seeded
    queue_pos = 0
    raster = 0
    nrx = as_int(w / d_sep) + 1
    nry = as_int(h / d_sep) + 1
    while True:
        # ---- the next seed: beside a finished line, else from the raster --------------
        found = False
        sx = 0.0
        sy = 0.0
        while not found and queue_line < n_lines:
            a = line_start[queue_line]
            b = line_end[queue_line]
            stride = max2(as_int(d_sep / step), 1)
            k = a + queue_pos // 2 * stride
            if k >= b:
                queue_line += 1
                queue_pos = 0
                continue
            side = 1.0 if queue_pos % 2 == 0 else -1.0
            queue_pos += 1
            k2 = min2(k + 1, b - 1)
            if parc[k2] < 0 <= parc[k]:  # the forward part ends at k: the backward starts next
                k2 = k
            k1 = max2(k2 - 1, a)
            tx = px[k2] - px[k1]
            ty = py[k2] - py[k1]
            tn = math.sqrt(tx * tx + ty * ty)
            if tn == 0.0:
                continue
            sx = px[k] - side * d_sep * ty / tn
            sy = py[k] + side * d_sep * tx / tn
            found = True
        if not found:
            if raster >= nrx * nry:
                break
            sx = (raster % nrx + 0.5) * d_sep
            sy = (raster // nrx + 0.5) * d_sep
            raster += 1
        _, _, ok = _direction(fx, fy, valid, sx, sy)
        if not ok:
            continue
        if _too_close(sx, sy, 0.9 * d_sep, -1, 0, 0, px, py, pline, parc, alive, cell_head, nxt,
                      cs, gw, gh):  # fmt: skip
            continue
        if n_pts + 2 * per_line + 1 > max_points:
            break
        # ---- trace both ways from the seed ---------------------------------------------
        line = n_lines
        alive[line] = True
        first = n_pts
        count = 0
        for sense in (1.0, -1.0):
            x, y = sx, sy
            dx, dy, _ = _direction(fx, fy, valid, x, y)
            dx *= sense
            dy *= sense
            arc = 0
            if sense > 0:  # the seed itself, once
                px[n_pts], py[n_pts], pline[n_pts], parc[n_pts] = x, y, line, 0
                ci = as_int(x / cs) + gw * as_int(y / cs)
                nxt[n_pts] = cell_head[ci]
                cell_head[ci] = n_pts
                n_pts += 1
            while arc < per_line:
                mx, my, ok = _direction(fx, fy, valid, x + 0.5 * step * dx, y + 0.5 * step * dy)
                if not ok:
                    break
                mx *= sense
                my *= sense
                if mx * dx + my * dy < 0.0:
                    break  # turned back: a source or a sink
                nx_ = x + step * mx
                ny_ = y + step * my
                ex, ey, ok = _direction(fx, fy, valid, nx_, ny_)
                if not ok:
                    break
                ex *= sense
                ey *= sense
                if ex * mx + ey * my < 0.0:
                    break
                arc += 1
                signed = arc if sense > 0 else -arc
                if _too_close(nx_, ny_, d_test, line, signed, skip, px, py, pline, parc, alive,
                              cell_head, nxt, cs, gw, gh):  # fmt: skip
                    break
                px[n_pts], py[n_pts], pline[n_pts], parc[n_pts] = nx_, ny_, line, signed
                ci = as_int(nx_ / cs) + gw * as_int(ny_ / cs)
                nxt[n_pts] = cell_head[ci]
                cell_head[ci] = n_pts
                n_pts += 1
                count += 1
                x, y, dx, dy = nx_, ny_, ex, ey
        if count * step < min_length:
            alive[line] = False  # too short: its points stay listed but dead
            n_lines += 1
            line_start[line] = first
            line_end[line] = first  # an empty line: never seeded from, never drawn
            continue
        line_start[line] = first
        line_end[line] = n_pts
        n_lines += 1
    return (
        px[:n_pts].copy(),
        py[:n_pts].copy(),
        parc[:n_pts].copy(),
        line_start[:n_lines].copy(),
        line_end[:n_lines].copy(),
    )


def evenly_spaced_lines(
    fx: np.ndarray,
    fy: np.ndarray,
    valid: np.ndarray,
    d_sep: float,
    *,
    d_test: float | None = None,
    step: float = 1.0,
    min_length: float | None = None,
) -> list[np.ndarray]:
    """The field lines (each float64 (n, 2) pixel coordinates x, y, ordered along the field)
    of the planar field (fx, fy) (H, W), about `d_sep` pixels apart (see the module's
    docstring); d_test defaults to d_sep / 2, min_length to 2 d_sep."""
    fx = np.ascontiguousarray(fx, dtype=np.float64)
    fy = np.ascontiguousarray(fy, dtype=np.float64)
    valid = np.ascontiguousarray(valid, dtype=np.bool_)
    if fx.shape != fy.shape or fx.shape != valid.shape or fx.ndim != 2:
        raise ValueError("fx, fy and valid must be arrays of one (H, W) shape")
    if not d_sep > 0 or not step > 0:
        raise ValueError("d_sep and step must be positive")
    h, w = fx.shape
    d_test = 0.5 * d_sep if d_test is None else float(d_test)
    min_length = 2.0 * d_sep if min_length is None else float(min_length)
    max_points = int(4 * h * w / (d_sep * step)) + 4 * int((w + h) * 8 / step) + 64
    px, py, parc, start, end = _trace(fx, fy, valid, float(d_sep), d_test, float(step), min_length,
                                max_points)  # fmt: skip
    lines = []
    for a, b in zip(start, end, strict=True):
        if b > a:  # stored: the seed and the forward part, then the backward part
            xy = np.stack([px[a:b], py[a:b]], axis=1)
            arc = parc[a:b]
            lines.append(xy[np.argsort(arc, kind="stable")])
    return lines
