"""Original sweeps and pliability (§3.4).

A strand's growth direction mixes the field with the tangent of its original sweep. The default
sweep is straight along the root normal (the tracer handles it without any arrays). Imported
sweeps are curves from a strand file; as in §3.4 we never fit a curve: the tangent at each
control point is a central difference (one-sided at the ends), arc length between two control
points is taken as proportional to their distance, and the tangent at arc length s is the linear
interpolation of the two control tangents about s. Each root takes one curve ("nearest": the curve
whose root is nearest; "index": curve i mod count) and the tracer reads the tangent at the
strand's current arc length: the sweep acts relative to the root, not at its absolute position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hairc import ir
from hairc.errors import InputError
from hairc.runtime import csr, parallel
from hairc.runtime.formats import read_strands
from hairc.runtime.kernel_ops import as_int, empty, max2, min2

_DUPLICATE = 1e-12  # metres: consecutive control points closer than this are merged


@dataclass(frozen=True, eq=False)
class SweepCurves:
    """Imported sweep curves in the world frame, metres.

    points float64 (V, 3), offsets int64 (C+1,) (every curve has >= 2 distinct points),
    tangents float64 (V, 3) unit control-point tangents, arc float64 (V,) the accumulated
    control-point distance from each curve's first point."""

    points: np.ndarray
    offsets: np.ndarray
    tangents: np.ndarray
    arc: np.ndarray

    @property
    def count(self) -> int:
        return int(self.offsets.shape[0] - 1)

    @property
    def roots(self) -> np.ndarray:
        return self.points[self.offsets[:-1]]

    @property
    def lengths(self) -> np.ndarray:
        return self.arc[self.offsets[1:] - 1]


@dataclass(frozen=True, eq=False)
class PackedSweep:
    """Curves plus the curve each strand follows (strand_curve int64 (N,))."""

    curves: SweepCurves
    strand_curve: np.ndarray


def _segment_ids(offsets: np.ndarray) -> np.ndarray:
    return np.repeat(np.arange(offsets.shape[0] - 1), np.diff(offsets))


def clean_curves(points: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge consecutive duplicate control points and drop curves left with < 2 points
    (e.g. USC's 1-point placeholders)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    offsets = np.asarray(offsets, dtype=np.int64)
    keep = np.ones(len(pts), dtype=bool)
    if len(pts) > 1:
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        same_curve = _segment_ids(offsets)
        keep[1:] = (step > _DUPLICATE) | (same_curve[1:] != same_curve[:-1])
    counts = np.bincount(_segment_ids(offsets)[keep], minlength=offsets.shape[0] - 1)
    curve_ok = counts >= 2
    keep &= np.repeat(curve_ok, np.diff(offsets))
    new_offsets = np.zeros(int(curve_ok.sum()) + 1, dtype=np.int64)
    np.cumsum(counts[curve_ok], out=new_offsets[1:])
    return pts[keep], new_offsets


def control_tangents(points: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """float64 (V, 3): unit tangents at control points by numerical differentiation (§3.4):
    P[k+1] - P[k-1] inside a curve, P[1] - P[0] and P[n-1] - P[n-2] at its ends. Every curve
    needs >= 2 distinct consecutive points (see `clean_curves`)."""
    pts = np.asarray(points, dtype=np.float64)
    v = len(pts)
    idx = np.arange(v)
    start = np.repeat(offsets[:-1], np.diff(offsets))
    end = np.repeat(offsets[1:] - 1, np.diff(offsets))
    nxt = np.minimum(idx + 1, end)
    prv = np.maximum(idx - 1, start)
    t = pts[nxt] - pts[prv]
    n = np.linalg.norm(t, axis=1)
    bad = n <= _DUPLICATE  # a hairpin: fall back to the forward (or backward) difference
    if np.any(bad):
        fwd = pts[nxt] - pts[idx]
        back = pts[idx] - pts[prv]
        alt = np.where((np.linalg.norm(fwd, axis=1) > 0.0)[:, None], fwd, back)
        t[bad] = alt[bad]
        n = np.linalg.norm(t, axis=1)
    return t / n[:, None]


def sweep_curves(points: np.ndarray, offsets: np.ndarray) -> SweepCurves:
    """Curves (world, metres) -> SweepCurves with control tangents and arc parameters."""
    pts, offs = clean_curves(points, offsets)
    if offs.shape[0] < 2:
        raise InputError("the sweep file holds no curve with two or more distinct points")
    seg = np.zeros(len(pts))
    seg[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    seg[offs[:-1]] = 0.0
    cum = np.cumsum(seg)
    arc = cum - np.repeat(cum[offs[:-1]], np.diff(offs))
    return SweepCurves(points=pts, offsets=offs, tangents=control_tangents(pts, offs), arc=arc)


def transform_curves(
    points: np.ndarray, scale: float, flip: tuple[str, ...], transform: ir.Mat4
) -> np.ndarray:
    """File units -> world metres: scale, then negate the `flip` axes, then the 4x4 transform."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3) * float(scale)
    for axis in flip:
        pts[:, "xyz".index(axis)] *= -1.0
    m = np.asarray(transform, dtype=np.float64).reshape(4, 4)
    return pts @ m[:3, :3].T + m[:3, 3]


def load_sweep_curves(sweep: ir.CurveSweep) -> SweepCurves:
    """Read an imported sweep's file and place its curves in the world (§3.4); InputError when
    it holds no strand to follow."""
    points, offsets = read_strands(sweep.path, sweep.format)
    if len(offsets) < 2 or int(np.max(np.diff(offsets))) < 2:
        raise InputError(
            "the sweep file holds no strand of two points or more to follow",
            hint="export guide strands into it, or use sweep = straight",
            path=sweep.path,
        )
    world = transform_curves(points, sweep.scale, sweep.flip, sweep.transform)
    return sweep_curves(world, offsets)


def tangent_at(curves: SweepCurves, curve: np.ndarray, s: np.ndarray) -> np.ndarray:
    """float64 (N, 3): the sweep tangent of curve[i] at arc length s[i] (numpy reference of the
    tracer's lookup): linear interpolation of the control tangents about s, clamped at the ends."""
    curve = np.asarray(curve, dtype=np.int64)
    s = np.asarray(s, dtype=np.float64)
    out = np.empty((len(curve), 3))
    for c in np.unique(curve):  # one searchsorted per curve used
        sel = np.nonzero(curve == c)[0]
        a, b = curves.offsets[c], curves.offsets[c + 1]
        arc = curves.arc[a:b]
        tan = curves.tangents[a:b]
        k = np.clip(np.searchsorted(arc, s[sel], side="right") - 1, 0, b - a - 2)
        w = np.clip((s[sel] - arc[k]) / (arc[k + 1] - arc[k]), 0.0, 1.0)
        t = (1.0 - w)[:, None] * tan[k] + w[:, None] * tan[k + 1]
        n = np.linalg.norm(t, axis=1)
        seg = curves.points[a + k + 1] - curves.points[a + k]
        seg /= np.linalg.norm(seg, axis=1)[:, None]
        out[sel] = np.where((n > 1e-12)[:, None], t / np.maximum(n, 1e-300)[:, None], seg)
    return out


# ---------------------------------------------------------------- matching roots to curves
def _grid_build(points: np.ndarray) -> tuple:
    """(lo, cell, dims, order, start): a uniform grid over the curve roots (about 1.5 points
    a cell), `order` the points by cell and `start` each cell's first. numpy, not a kernel
    (the curves' roots are thousands: a first run would spend 3 s compiling one with numba's
    own sort)."""
    lo = points.min(axis=0)
    hi = points.max(axis=0)
    ext = hi - lo
    m = points.shape[0]
    big = float(max(ext[0], ext[1], ext[2]))
    if big <= 0.0:
        big = 1.0
    vol = 1.0
    for a in range(3):
        vol *= max(float(ext[a]), big * 1e-3)
    cell = max((vol / m) ** (1.0 / 3.0) * 1.5, big / 256.0 * (1.0 + 1e-9))
    dims = np.array([int(ext[a] / cell) + 1 for a in range(3)], dtype=np.int64)
    c = np.minimum(((points - lo) / cell).astype(np.int64), dims - 1)
    key = c[:, 0] + dims[0] * (c[:, 1] + dims[1] * c[:, 2])
    start, order = csr.group(key, int(np.prod(dims)))
    return lo, cell, dims, order, start


@njit(**parallel.KERNEL_NRT)
def _nearest(a, b, points, queries, lo, cell, dims, order, start, out):
    """out[q]: the nearest point of each query a..b-1, in the grid `_grid_build` made."""
    kmax = max2(max2(dims[0], dims[1]), dims[2])
    c = empty(3, np.int64)  # the query's cell
    for q in range(a, b):
        qx, qy, qz = queries[q, 0], queries[q, 1], queries[q, 2]
        for axis in range(3):
            v = as_int(math.floor((queries[q, axis] - lo[axis]) / cell))
            c[axis] = min2(max2(v, 0), dims[axis] - 1)
        best = np.inf
        best_i = -1
        for k in range(kmax + 1):
            for i2 in range(max2(c[2] - k, 0), min2(c[2] + k, dims[2] - 1) + 1):
                for i1 in range(max2(c[1] - k, 0), min2(c[1] + k, dims[1] - 1) + 1):
                    edge = abs(i2 - c[2]) == k or abs(i1 - c[1]) == k
                    lo0 = max2(c[0] - k, 0)
                    hi0 = min2(c[0] + k, dims[0] - 1)
                    i0 = lo0
                    while i0 <= hi0:
                        if edge or abs(i0 - c[0]) == k:
                            cid = i0 + dims[0] * (i1 + dims[1] * i2)
                            for j in range(start[cid], start[cid + 1]):
                                p = order[j]
                                dx = points[p, 0] - qx
                                dy = points[p, 1] - qy
                                dz = points[p, 2] - qz
                                d2 = dx * dx + dy * dy + dz * dz
                                if d2 < best or (d2 == best and p < best_i):
                                    best = d2
                                    best_i = p
                            i0 += 1
                        else:  # jump over the interior of the shell
                            i0 = c[0] + k if c[0] + k <= hi0 else hi0 + 1
            if best_i >= 0 and math.sqrt(best) <= k * cell:
                break
        out[q] = best_i


def match_nearest(roots: np.ndarray, curve_roots: np.ndarray) -> np.ndarray:
    """int64 (N,): for each root the index of the nearest curve root (ties: lowest index),
    with a uniform grid hash (about O(N + M) for well spread points)."""
    pts = np.ascontiguousarray(curve_roots, dtype=np.float64).reshape(-1, 3)
    qs = np.ascontiguousarray(roots, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        raise InputError("no sweep curves to match")
    if len(qs) == 0:
        return np.zeros(0, dtype=np.int64)
    lo, cell, dims, order, start = _grid_build(pts)
    out = np.empty(len(qs), dtype=np.int64)
    parallel.over(len(qs), _nearest, pts, qs, lo, cell, dims, order, start, out, grain=256)
    return out


def match_index(count: int, curves: int) -> np.ndarray:
    """int64 (count,): strand i takes curve i mod `curves`."""
    return np.arange(count, dtype=np.int64) % int(curves)


def build_sweep(sweep: ir.Sweep, roots: np.ndarray) -> PackedSweep | None:
    """The tracer's sweep for these roots: None for the straight sweep (the root normal)."""
    if isinstance(sweep, ir.StraightSweep):
        return None
    curves = load_sweep_curves(sweep)
    return pack_sweep(curves, roots, sweep.match)


def pack_sweep(curves: SweepCurves, roots: np.ndarray, match: str) -> PackedSweep:
    """Assign one curve to each root ("nearest" or "index", §3.4)."""
    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    if match == "nearest":
        strand_curve = match_nearest(roots, curves.roots)
    elif match == "index":
        strand_curve = match_index(len(roots), curves.count)
    else:
        raise ValueError(f"unknown sweep match {match!r}")
    return PackedSweep(curves=curves, strand_curve=strand_curve)
