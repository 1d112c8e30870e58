"""§4.4 hair clustering (runtime/cluster.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hairc import ir
from hairc.runtime import cluster
from hairc.runtime.noise import cell_index
from hairc.runtime.strands import Strands


def hanging(n: int, seed: int = 0, rings: int = 1, sectors: int = 1) -> Strands:
    """Straight strands hanging down (-Y) from roots on a 10 cm sphere, between 20 and 60
    vertices (2 mm apart) each; roots spread over the cells of a rings x sectors grid."""
    rng = np.random.default_rng(seed)
    cells = rng.integers(0, rings * sectors, n)
    ring, sector = np.divmod(cells, sectors)
    azimuth = -math.pi + (sector + rng.uniform(0.05, 0.95, n)) * 2 * math.pi / sectors
    polar = (ring + rng.uniform(0.05, 0.95, n)) * math.pi / rings
    normal = np.stack(
        [np.sin(polar) * np.sin(azimuth), np.cos(polar), np.sin(polar) * np.cos(azimuth)], 1
    )
    counts = rng.integers(20, 61, n)
    k = np.arange(counts.max())
    dense = 0.1 * normal[:, None, :] + k[None, :, None] * np.array([0.0, -0.002, 0.0])
    return Strands.from_dense(dense, counts, np.zeros(n), normal, np.stack([azimuth, polar], 1))


def corresponding(strands: Strands, rep: np.ndarray) -> np.ndarray:
    """(V, 3) float64: for every vertex, its representative's vertex of the same index
    (the representative's tip beyond its end)."""
    out = np.empty((strands.points.shape[0], 3))
    for i in range(strands.count):
        a, b = strands.offsets[i], strands.offsets[i + 1]
        ra, rb = strands.offsets[rep[i]], strands.offsets[rep[i] + 1]
        idx = np.minimum(np.arange(b - a), rb - ra - 1) + ra
        out[a:b] = strands.points[idx]
    return out


def arc_fraction(strands: Strands) -> np.ndarray:
    t = strands.arc_length().astype(np.float64)
    total = np.repeat(t[strands.offsets[1:] - 1], strands.counts)
    return t / total


@pytest.mark.parametrize("s", [0.25, 0.5, 1.0])
def test_fraction_mode_shrinks_every_gap_by_one_minus_s(s: float) -> None:
    """GIVEN strands in one cell and fraction mode with amount s
    WHEN cluster_strands runs
    THEN each non-representative vertex's distance to its corresponding representative
    vertex is (1 - s) times what it was (so is the mean), along the same direction, and the
    roots and the representative do not move."""
    strands = hanging(40, 1)
    c = ir.Cluster(mode="fraction", amount=s, rings=1, sectors=1, grow=False)
    out = cluster.cluster_strands(strands, c, 7)
    rep = cluster.representatives(strands.root_map, 1, 1, 7)
    target = corresponding(strands, rep)
    before = np.linalg.norm(strands.points - target, axis=1)
    after = np.linalg.norm(out.points - target, axis=1)
    inner = np.ones(len(before), bool)
    inner[strands.offsets[:-1]] = False
    assert np.abs(after[inner] - (1 - s) * before[inner]).max() < 1e-7
    assert after[inner].mean() == pytest.approx((1 - s) * before[inner].mean(), rel=1e-5)
    roots = strands.offsets[:-1]
    assert np.array_equal(out.points[roots], strands.points[roots])
    r = rep[0]
    assert np.array_equal(out.strand(r), strands.strand(r))
    moved = out.points.astype(np.float64) - strands.points
    toward = target - strands.points
    cross = np.linalg.norm(np.cross(moved, toward), axis=1)
    assert cross.max() < 1e-8


def test_distance_mode_moves_by_the_distance_without_overshooting() -> None:
    """GIVEN strands in one cell and distance mode with 1 cm
    WHEN cluster_strands runs
    THEN each non-root gap shrinks by 1 cm, or closes where it was shorter."""
    strands = hanging(30, 2)
    d = 0.01
    c = ir.Cluster(mode="distance", amount=d, rings=1, sectors=1, grow=False)
    out = cluster.cluster_strands(strands, c, 3)
    target = corresponding(strands, cluster.representatives(strands.root_map, 1, 1, 3))
    before = np.linalg.norm(strands.points - target, axis=1)
    after = np.linalg.norm(out.points - target, axis=1)
    inner = np.ones(len(before), bool)
    inner[strands.offsets[:-1]] = False
    assert np.abs(after[inner] - np.maximum(before[inner] - d, 0.0)).max() < 1e-7
    assert (before[inner] > d).any() and (before[inner] < d).any()
    assert np.array_equal(out.points[~inner], strands.points[~inner])


def test_grow_mode_rises_from_zero_at_the_root_to_full_at_the_tip() -> None:
    """GIVEN fraction mode with amount 0.8 and grow
    WHEN cluster_strands runs
    THEN vertex k's gap shrinks by the factor 1 - 0.8 t_k / T (t_k its arc length, T its
    strand's length): none at the root, the full 0.8 at the tip."""
    strands = hanging(30, 4)
    c = ir.Cluster(mode="fraction", amount=0.8, rings=1, sectors=1, grow=True)
    out = cluster.cluster_strands(strands, c, 5)
    rep = cluster.representatives(strands.root_map, 1, 1, 5)
    target = corresponding(strands, rep)
    before = np.linalg.norm(strands.points - target, axis=1)
    after = np.linalg.norm(out.points - target, axis=1)
    f = arc_fraction(strands)
    others = np.repeat(np.arange(strands.count) != rep, strands.counts)
    assert np.abs(after[others] - (1 - 0.8 * f[others]) * before[others]).max() < 1e-7
    tips = strands.offsets[1:] - 1
    tips = tips[np.arange(strands.count) != rep[0]]
    assert after[tips] == pytest.approx(0.2 * before[tips], rel=1e-5)
    assert np.array_equal(out.points[strands.offsets[:-1]], strands.points[strands.offsets[:-1]])


def test_each_cell_pulls_towards_its_own_representative() -> None:
    """GIVEN strands spread over a 3 x 6 grid and fraction 0.5
    WHEN cluster_strands runs
    THEN each cell has one representative, from that cell, which stays put, and every
    other strand moves halfway towards its own cell's representative."""
    strands = hanging(300, 5, rings=3, sectors=6)
    c = ir.Cluster(mode="fraction", amount=0.5, rings=3, sectors=6, grow=False)
    out = cluster.cluster_strands(strands, c, 8)
    rep = cluster.representatives(strands.root_map, 3, 6, 8)
    cells = cell_index(strands.root_map, 3, 6)
    assert np.array_equal(cells[rep], cells)
    assert np.array_equal(rep[rep], rep)
    assert len(np.unique(rep)) == len(np.unique(cells))
    target = corresponding(strands, rep)
    expected = strands.points + 0.5 * (target - strands.points)
    expected[strands.offsets[:-1]] = strands.points[strands.offsets[:-1]]
    assert np.abs(out.points - expected).max() < 1e-7


def test_representatives_are_seeded_picks() -> None:
    """GIVEN the same strands
    WHEN representatives are picked with one seed twice and with other seeds
    THEN the same seed gives the same picks, other seeds other picks."""
    strands = hanging(200, 6, rings=2, sectors=4)
    a = cluster.representatives(strands.root_map, 2, 4, 1)
    assert np.array_equal(a, cluster.representatives(strands.root_map, 2, 4, 1))
    others = [cluster.representatives(strands.root_map, 2, 4, s) for s in range(2, 6)]
    assert any(not np.array_equal(a, o) for o in others)


def test_zero_amount_and_bad_mode() -> None:
    """GIVEN no clustering (None), amount 0, then an unknown mode
    WHEN cluster_strands runs
    THEN the input comes back itself; the unknown mode is a ValueError."""
    strands = hanging(10, 7)
    assert cluster.cluster_strands(strands, None, 0) is strands
    zero = ir.Cluster(mode="fraction", amount=0.0, rings=1, sectors=1, grow=False)
    assert cluster.cluster_strands(strands, zero, 0) is strands
    with pytest.raises(ValueError):
        bad = ir.Cluster(mode="magnet", amount=0.5, rings=1, sectors=1, grow=False)
        cluster.cluster_strands(strands, bad, 0)
