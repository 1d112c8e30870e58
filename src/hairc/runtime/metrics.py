"""Measures of a built groom: how curly its strands are, and which primitives steer them.

`curliness` is the ratio of a strand's arc length to the arc length of its moving average over
a window of arc length (2 cm by default): a straight or merely bent strand gives about 1.0, a
wave or a curl whose period is shorter than the window gives more (a helix of radius r and
pitch p about 1 / cos of its pitch angle, sqrt(1 + (2 pi r / p)^2)). It tells the paper's
wavy, smooth and curly styles (Fig. 6) apart by a number, and the stdlib's tests hold them to
it.

`influence_counts` counts, per strand, the primitives that steer it somewhere along its length:
those whose field is non-zero at one of its vertices and that the strand feels (its region is
in their domain; of exclusive primitives, only its own). The 273 exclusive currents of Fig. 6(d)
give every strand exactly one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hairc import ir
from hairc.runtime.fields import exclusive_owners, pack_field, primitive_field
from hairc.runtime.strands import Strands

RESAMPLE = 0.001  # metres between the samples the moving average is taken over


def _resampled(points: np.ndarray, arc: np.ndarray, spacing: float) -> np.ndarray:
    """One strand's polyline at uniform arc-length spacing (its ends included)."""
    n = max(int(np.floor(arc[-1] / spacing)) + 1, 2)
    s = np.linspace(0.0, arc[-1], n)
    return np.stack([np.interp(s, arc, points[:, k]) for k in range(3)], axis=1)


def curliness(strands: Strands, window: float = 0.02) -> np.ndarray:
    """float64 (N,): each strand's arc length over the arc length of its moving average (a
    centred window of `window` metres of arc length), both over the part of the strand where
    the window is whole (half a window in from each end, so that a straight strand gives
    exactly 1); NaN for a strand shorter than two windows (too short to tell)."""
    out = np.full(strands.count, np.nan)
    pts = np.asarray(strands.points, dtype=np.float64)
    half = max(int(round(0.5 * window / RESAMPLE)), 1)
    for i in range(strands.count):
        a, b = int(strands.offsets[i]), int(strands.offsets[i + 1])
        p = pts[a:b]
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        if arc[-1] < 2.0 * window:
            continue
        q = _resampled(p, arc, RESAMPLE)
        csum = np.concatenate([np.zeros((1, 3)), np.cumsum(q, axis=0)])
        k = np.arange(half, q.shape[0] - half)  # where the window is whole
        mean = (csum[k + half + 1] - csum[k - half]) / (2 * half + 1)
        inner = q[half : q.shape[0] - half]
        raw = float(np.linalg.norm(np.diff(inner, axis=0), axis=1).sum())
        smooth = float(np.linalg.norm(np.diff(mean, axis=0), axis=1).sum())
        out[i] = raw / smooth if smooth > 0.0 else np.nan
    return out


def influence_counts(
    style: ir.Style,
    strands: Strands,
    centroid: np.ndarray,
    among: Sequence[int] | None = None,
) -> np.ndarray:
    """int64 (N,): per strand, how many primitives (of the indices `among`, default all)
    steer it: non-zero at one of its vertices, its region in their domain, and, for an
    exclusive primitive, the strand's own (`fields.exclusive_owners` from its root). Each
    primitive is evaluated only at the vertices inside its support sphere (outside, it is
    exactly 0)."""
    names = [r.name for r in style.regions]
    packed = pack_field(style.primitives, centroid, names)
    n = strands.count
    counts = np.zeros(n, dtype=np.int64)
    if n == 0:
        return counts
    pts = np.asarray(strands.points, dtype=np.float64)
    owner_of = np.repeat(np.arange(n), np.diff(strands.offsets))
    roots = pts[strands.offsets[:-1]]
    regions = np.asarray(strands.region, dtype=np.int64)
    owners = exclusive_owners(packed, roots, regions)
    chosen = range(len(style.primitives)) if among is None else among
    for m in chosen:
        prim = style.primitives[m]
        feels = packed.domain[m, regions] if names else np.ones(n, dtype=bool)
        if packed.group[m] >= 0:
            feels &= owners[:, packed.group[m]] == m
        if not feels.any():
            continue
        at = feels[owner_of]
        radius = packed.sphere_radius[m]
        if np.isfinite(radius):
            near = np.sum((pts - packed.sphere_centre[m]) ** 2, axis=1) < radius * radius
            at &= near
        idx = np.flatnonzero(at)
        if idx.size == 0:
            continue
        vec = primitive_field(prim, pts[idx], centroid)
        live = np.any(vec != 0.0, axis=1)
        steered = np.zeros(n, dtype=bool)
        steered[owner_of[idx[live]]] = True
        counts += steered
    return counts
