"""Hair clustering (§4.4): strands of one grid cell are pulled towards a representative.

Cells are the polar grid cluster.rings x cluster.sectors over the flattened scalp map, with the
convention of noise.cell_index. The representative of a cell is a seeded uniform pick among
its strands (not the one nearest the centre: random picks keep the clumps off a visible grid).
Vertex k of another strand moves towards vertex k of the representative (correspondence by
index, i.e. by arc length for traced strands of equal step; beyond the representative's tip,
towards its tip):
- "fraction": by amount x the gap;
- "distance": by min(amount, |gap|);
with `grow`, the pull is scaled by the vertex's arc-length fraction of its own strand (0 at
the root, 1 at the tip). Roots never move; amount == 0 returns the input.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc import ir
from hairc.runtime import parallel
from hairc.runtime.kernel_ops import HELPER, empty, min2
from hairc.runtime.noise import cell_index
from hairc.runtime.pages import same_rows
from hairc.runtime.strands import Strands

MODES = ("fraction", "distance")


def representatives(
    root_map: np.ndarray,
    rings: int,
    sectors: int,
    seed: int | np.random.SeedSequence | np.random.Generator,
) -> np.ndarray:
    """int64 (N,): for each strand, the index of its cell's representative (a seeded pick)."""
    cells = cell_index(root_map, rings, sectors)
    n = cells.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.random.default_rng(seed).random(n)
    order = np.lexsort((keys, cells))  # by cell, then by key: each cell's first is its pick
    sorted_cells = cells[order]
    first = np.ones(n, dtype=bool)
    first[1:] = sorted_cells[1:] != sorted_cells[:-1]
    group = np.cumsum(first) - 1
    rep = np.empty(n, dtype=np.int64)
    rep[order] = order[first][group]
    return rep


@njit(**HELPER, error_model="numpy")
def _arc_fraction(points: np.ndarray, a: int, b: int, tt: np.ndarray) -> None:
    """tt[j] = arc length of vertex a + j from the root / the strand's length (0 if none)."""
    m = b - a
    tt[0] = 0.0
    for j in range(1, m):  # segment lengths (vectorisable), then their prefix sum
        k = a + j
        ex = np.float64(points[k, 0]) - np.float64(points[k - 1, 0])
        ey = np.float64(points[k, 1]) - np.float64(points[k - 1, 1])
        ez = np.float64(points[k, 2]) - np.float64(points[k - 1, 2])
        tt[j] = math.sqrt(ex * ex + ey * ey + ez * ez)
    for j in range(1, m):
        tt[j] += tt[j - 1]
    total = tt[m - 1]
    scale = 1.0 / total if total > 0.0 else 0.0
    for j in range(m):
        tt[j] *= scale


@njit(**HELPER, error_model="numpy")
def _pull(
    points: np.ndarray,
    a: int,
    b: int,
    ra: int,
    rlast: int,
    amount: float,
    weight: np.ndarray,
    by_distance: bool,
    out: np.ndarray,
) -> None:
    """Vertices a+1 .. b-1 move towards the representative's vertex of the same index (its
    tip beyond its end) by amount * weight[j] x the gap, or that many metres at most."""
    for k in range(a + 1, b):
        px = np.float64(points[k, 0])
        py = np.float64(points[k, 1])
        pz = np.float64(points[k, 2])
        q = min2(ra + (k - a), rlast)
        gx = np.float64(points[q, 0]) - px
        gy = np.float64(points[q, 1]) - py
        gz = np.float64(points[q, 2]) - pz
        f = amount * weight[k - a]
        if by_distance:
            gap = math.sqrt(gx * gx + gy * gy + gz * gz)
            f = min2(f, gap) / gap if gap > 0.0 else 0.0
        out[k, 0] = px + f * gx
        out[k, 1] = py + f * gy
        out[k, 2] = pz + f * gz


@njit(**parallel.KERNEL_NRT)
def _cluster_kernel(
    lo: int,
    hi: int,
    points: np.ndarray,
    offsets: np.ndarray,
    rep: np.ndarray,
    by_distance: bool,
    amount: float,
    grow: bool,
    out: np.ndarray,
    longest: int,
    same: bool,
) -> None:
    """Strands lo..hi-1 (a chunk of parallel.over); `longest` the most vertices of any;
    `same`: `out` is `points` (in place is the same: a strand reads its own points before
    writing them and the representatives', which never move; unmoved rows are not copied).
    The scratch is allocated here, the strands walked by `_cluster_strands` (no reference
    counting: kernel_ops)."""
    weight = empty(longest, np.float64)
    for j in range(longest):
        weight[j] = 1.0
    _cluster_strands(lo, hi, points, offsets, rep, by_distance, amount, grow, out, weight, same)


@njit(**HELPER, error_model="numpy")
def _cluster_strands(lo, hi, points, offsets, rep, by_distance, amount, grow, out, weight, same):
    for i in range(lo, hi):
        a = offsets[i]
        b = offsets[i + 1]
        r = rep[i]
        if same and r == i:
            continue
        out[a, 0] = points[a, 0]  # the root never moves
        out[a, 1] = points[a, 1]
        out[a, 2] = points[a, 2]
        if r == i:
            for k in range(a + 1, b):
                out[k, 0] = points[k, 0]
                out[k, 1] = points[k, 1]
                out[k, 2] = points[k, 2]
            continue
        if grow:
            _arc_fraction(points, a, b, weight)
        _pull(points, a, b, offsets[r], offsets[r + 1] - 1, amount, weight, by_distance, out)


def cluster_strands(
    strands: Strands,
    cluster: ir.Cluster | None,
    seed: int | np.random.SeedSequence | np.random.Generator,
    out: np.ndarray | None = None,
) -> Strands:
    """§4.4: pull each cell's strands towards its representative (see the module doc), into
    `out` (float32 (V, 3): the input's own points for in place; None: a new array); no
    clustering (None) or a zero pull returns the input."""
    if cluster is None:
        return strands
    if cluster.mode not in MODES:
        raise ValueError(f"cluster mode must be one of {MODES}, got {cluster.mode!r}")
    if cluster.amount == 0.0 or strands.count == 0:
        return strands
    rep = representatives(strands.root_map, cluster.rings, cluster.sectors, seed)
    points = np.ascontiguousarray(strands.points, dtype=np.float32)
    out = np.empty_like(points) if out is None else out
    offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)
    parallel.over(
        strands.count, _cluster_kernel, points, offsets, rep, cluster.mode == "distance",
        float(cluster.amount), bool(cluster.grow), out, max(int(np.diff(offsets).max()), 1),
        same_rows(out, points), grain=16,
    )  # fmt: skip
    return strands.with_points(out)
