"""§4.3 multi-scale Perlin noise over the flattened scalp map (runtime/noise.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hairc import ir
from hairc.runtime import noise


def grid_roots(rings: int, sectors: int, per_cell: int, seed: int = 0) -> np.ndarray:
    """(azimuth, polar) rows: `per_cell` random points in every cell of the grid."""
    rng = np.random.default_rng(seed)
    cells = np.repeat(np.arange(rings * sectors), per_cell)
    ring, sector = np.divmod(cells, sectors)
    azimuth = -math.pi + (sector + rng.uniform(0.01, 0.99, cells.size)) * 2 * math.pi / sectors
    polar = (ring + rng.uniform(0.01, 0.99, cells.size)) * math.pi / rings
    return np.stack([azimuth, polar], 1)


def curl_with(*scales: ir.NoiseScale, x: ir.Wave | None = None) -> ir.Curl:
    return ir.Curl(x=x or ir.Wave(A=0.004, P0=30.0), y=ir.Wave(), noise=scales, preset="custom")


def test_cell_index_convention() -> None:
    """GIVEN points at known places of the flattened map
    WHEN cell_index is computed on a 4 x 8 grid
    THEN ring 0 touches the top, sector 0 starts at azimuth -pi, and azimuth +pi wraps to 0."""
    pts = np.array(
        [
            [-math.pi, 0.0],  # ring 0, sector 0
            [0.01, 0.01],  # azimuth just past the front: sector 4
            [math.pi - 1e-9, math.pi / 4 + 0.01],  # last sector, ring 1
            [math.pi, math.pi],  # wraps to sector 0; polar pi is the last ring
        ]
    )
    assert noise.cell_index(pts, 4, 8).tolist() == [0, 4, 15, 24]
    az, polar = noise.cell_centres(np.array([0, 15]), 4, 8)
    assert az == pytest.approx([-math.pi + math.pi / 8, math.pi - math.pi / 8])
    assert polar == pytest.approx([math.pi / 8, 3 * math.pi / 8])
    with pytest.raises(ValueError):
        noise.cell_index(pts, 0, 8)


def test_perlin_is_zero_on_the_lattice_bounded_and_of_known_variance() -> None:
    """GIVEN 3D gradient noise
    WHEN evaluated at lattice points and at random points over many seeds
    THEN it vanishes at lattice points, stays bounded, and its empirical variance at each
    point matches perlin3_variance (the closed form over random unit gradients)."""
    rng = np.random.default_rng(1)
    lattice = rng.integers(-20, 20, (500, 3)).astype(np.float64)
    assert np.all(noise.perlin3(lattice, 3) == 0.0)
    pts = rng.uniform(-5, 5, (40, 3))
    values = np.stack([noise.perlin3(pts, seed) for seed in range(2000)])
    assert np.abs(values).max() < 1.2
    expected = noise.perlin3_variance(pts)
    assert np.allclose(values.var(axis=0), expected, rtol=0.15)
    assert np.all(noise.perlin3_variance(lattice) == 0.0)


def _perlin3_closed_form(points: np.ndarray, seed: int) -> np.ndarray:
    """perlin3 written out with numpy, corner by corner: splitmix64 of each corner's int64
    bits and the seed's keys, the gradient from the hash's 24-bit halves, quintic fade."""

    def mix(z: np.ndarray) -> np.ndarray:
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))

    golden = np.uint64(0x9E3779B97F4A7C15)
    keys = noise.seed_sequence(seed).generate_state(3, np.uint64)
    base = np.floor(points)
    index, frac = base.astype(np.int64), points - base
    fade = frac**3 * (frac * (frac * 6.0 - 15.0) + 10.0)
    out = np.zeros(len(points))
    for corner in [(a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1)]:
        c = np.asarray(corner)
        i = (index + c).view(np.uint64)
        h = mix(i[:, 0] * golden + keys[0])
        h = mix(h ^ (i[:, 1] * golden + keys[1]))
        h = mix(h ^ (i[:, 2] * golden + keys[2]))
        z = (h >> np.uint64(40)).astype(np.float64) * (2.0 / 2.0**24) - 1.0
        angle = (h & np.uint64(0xFFFFFF)).astype(np.float64) * (2.0 * math.pi / 2.0**24)
        r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
        d = frac - c
        dot = r * np.cos(angle) * d[:, 0] + r * np.sin(angle) * d[:, 1] + z * d[:, 2]
        out += np.prod(np.where(c == 1, fade, 1.0 - fade), axis=1) * dot
    return out


def test_perlin_kernel_is_the_closed_form() -> None:
    """GIVEN points over a wide range of lattice cells, negative coordinates included
    WHEN perlin3 (a numba kernel) is read there
    THEN it equals the closed form written out with numpy, to the last bits of rounding
    (libm's and numpy's sine may differ in an ulp)."""
    pts = np.random.default_rng(11).uniform(-50.0, 50.0, (20000, 3))
    for seed in (0, 7, 2**40 + 3):
        np.testing.assert_allclose(
            noise.perlin3(pts, seed), _perlin3_closed_form(pts, seed), rtol=0, atol=1e-14
        )


def test_perlin_is_smooth_and_seeded() -> None:
    """GIVEN gradient noise
    WHEN evaluated at nearby points, with another seed, and twice with the same seed
    THEN it is Lipschitz (bounded slope), another seed gives another field, the same seed
    the same bits."""
    rng = np.random.default_rng(2)
    p = rng.uniform(-8, 8, (5000, 3))
    h = 1e-4
    a = noise.perlin3(p, 5)
    slope = max(np.abs(noise.perlin3(p + h * np.eye(3)[k], 5) - a).max() for k in range(3))
    assert slope / h < 4.0
    assert noise.perlin3(p, 5).tobytes() == a.tobytes()
    assert abs(np.corrcoef(noise.perlin3(p, 6), a)[0, 1]) < 0.1


def _own_cells(rings: int, sectors: int, seeds: int) -> np.ndarray:
    """(seeds, rings, sectors): a scale's noise read at its own cells' centres."""
    s = ir.NoiseScale(rings, sectors, ())
    cells = np.arange(rings * sectors)
    return np.stack(
        [noise.scale_noise(s, rings, sectors, cells, seed) for seed in range(seeds)]
    ).reshape(seeds, rings, sectors)


@pytest.mark.parametrize("grid", [(4, 8), (8, 16), (16, 32)])
def test_neighbouring_cells_of_one_scale_correlate(grid: tuple[int, int]) -> None:
    """GIVEN one scale read at the centres of its own cells (the finest scale of a style)
    WHEN the correlation over seeds of each cell with its neighbour around the ring and with
    its neighbour across rings is measured
    THEN both are clearly positive (the noise is smooth over the scalp, "far from white
    noise", §4.3), cells far apart are uncorrelated, and cells opposite each other across the
    seam at azimuth +-pi correlate like any neighbours."""
    rings, sectors = grid
    f = _own_cells(rings, sectors, 300)

    def corr(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a, b)[0, 1])

    inner = range(1, rings - 1)
    around = np.mean([corr(f[:, i, j], f[:, i, (j + 1) % sectors]) for i in inner
                      for j in range(sectors)])  # fmt: skip
    across = np.mean([corr(f[:, i, j], f[:, i + 1, j]) for i in range(1, rings - 2)
                      for j in range(sectors)])  # fmt: skip
    far = np.mean([corr(f[:, i, j], f[:, i, (j + sectors // 2) % sectors]) for i in inner
                   for j in range(sectors)])  # fmt: skip
    seam = np.mean([corr(f[:, i, 0], f[:, i, sectors - 1]) for i in inner])
    assert around > 0.3
    assert across > 0.3
    assert abs(far) < 0.1
    assert seam > 0.3


def test_the_top_of_the_scalp_is_an_ordinary_point() -> None:
    """GIVEN a fine scale (32 x 64) read at its own cells
    WHEN the cells of ring 0 (they all touch the top of the scalp) are compared
    THEN cells on opposite sides of the top (half way round the ring, a tenth of a radian,
    half a lattice spacing, apart) correlate like cells that far apart anywhere else: the
    noise is continuous where all azimuths meet; and it is not forced to the mean there."""
    f = _own_cells(32, 64, 200)
    ring0 = f[:, 0, :]
    opposite = np.mean([np.corrcoef(ring0[:, j], ring0[:, j + 32])[0, 1] for j in range(32)])
    equator = f[:, 15, :]
    apart = np.mean([np.corrcoef(equator[:, j], equator[:, j + 1])[0, 1] for j in range(63)])
    assert opposite > 0.2
    assert opposite == pytest.approx(apart, abs=0.15)
    assert float(np.std(ring0.mean(axis=1))) > 0.5


@pytest.mark.parametrize(
    ("scale", "fine"), [((4, 8), (64, 128)), ((64, 128), (64, 128)), ((3, 5), (40, 70)),
                        ((1, 1), (32, 64)), ((2, 2), (16, 16))]
)  # fmt: skip
def test_each_scale_has_unit_spread(scale: tuple[int, int], fine: tuple[int, int]) -> None:
    """GIVEN a scale's lattice read at the centres of a finer grid's cells
    WHEN the noise is normalised by noise_std (closed form)
    THEN its empirical area-weighted standard deviation over the sphere, over many seeds,
    is 1 within a few percent, and its mean is about 0."""
    rings, sectors = scale
    fine_rings, fine_sectors = fine
    cells = np.arange(fine_rings * fine_sectors)
    s = ir.NoiseScale(rings, sectors, ())
    values = np.stack(
        [noise.scale_noise(s, fine_rings, fine_sectors, cells, seed) for seed in range(300)]
    )
    _, polar = noise.cell_centres(cells, fine_rings, fine_sectors)
    area = np.sin(polar) / np.sin(polar).sum()
    var = float(np.mean(values**2 @ area))
    assert math.sqrt(var) == pytest.approx(1.0, abs=0.06)
    assert abs(float(np.mean(values @ area))) < 0.1


def test_zero_std_gives_exactly_the_mean() -> None:
    """GIVEN variations with std 0 at two scales
    WHEN curl_parameters runs
    THEN every strand's parameter is exactly base + mean (no noise)."""
    roots = grid_roots(8, 16, 3)
    curl = curl_with(
        ir.NoiseScale(2, 4, (ir.Variation("x", "A", 0.001, 0.0),)),
        ir.NoiseScale(8, 16, (ir.Variation("x", "phi0", 0.5, 0.0),
                              ir.Variation("y", "bias", -0.002, 0.0))),
    )  # fmt: skip
    xp, yp = noise.curl_parameters(curl, roots, 7)
    assert np.all(xp[:, 0] == 0.004 + 0.001)
    assert np.all(xp[:, 10] == 0.5)
    assert np.all(yp[:, 11] == -0.002)
    assert np.all(xp[:, 9] == 30.0)
    assert xp.shape == yp.shape == (len(roots), 12)


def test_noise_varies_smoothly_over_the_scalp() -> None:
    """GIVEN a coarse scale (4 x 8) read on a fine grid (64 x 128)
    WHEN curl_parameters runs
    THEN neighbouring fine cells differ far less than random pairs of cells."""
    fine_r, fine_s = 64, 128
    roots = grid_roots(fine_r, fine_s, 1)
    curl = curl_with(
        ir.NoiseScale(4, 8, (ir.Variation("x", "phi0", 0.0, 1.0),)),
        ir.NoiseScale(fine_r, fine_s, ()),
    )
    xp, _ = noise.curl_parameters(curl, roots, 11)
    field = xp[:, 10].reshape(fine_r, fine_s)
    along_ring = np.abs(np.diff(field, axis=1, append=field[:, :1])).mean()  # wraps around
    across = np.abs(np.diff(field, axis=0)).mean()
    rng = np.random.default_rng(0)
    random_pairs = np.abs(field.ravel()[rng.permutation(field.size)] - field.ravel()).mean()
    assert random_pairs > 0.5
    assert along_ring < 0.2 * random_pairs
    assert across < 0.2 * random_pairs


def test_each_strand_reads_the_noise_at_its_own_root() -> None:
    """GIVEN strands, several per cell of the finest grid, and variations at two scales
    WHEN curl_parameters runs
    THEN each strand's parameters are the noise read at its own root (`point_noise`), so
    strands of one cell differ a little, near roots nearly agree (no seams at the cells'
    edges: the noise is continuous), and distant ones differ."""
    roots = grid_roots(16, 32, 4)
    curl = curl_with(
        ir.NoiseScale(4, 8, (ir.Variation("x", "A", 0.0, 0.001),)),
        ir.NoiseScale(16, 32, (ir.Variation("x", "phi0", 0.0, 1.0),)),
    )
    xp, _ = noise.curl_parameters(curl, roots, 3)
    per_cell = xp.reshape(16 * 32, 4, 12)
    assert not np.all(per_cell[:, :, 10] == per_cell[:, :1, 10])  # within a cell: not one value
    assert len(np.unique(per_cell[:, 0, 10])) == 16 * 32
    # continuity: a root moved by 1e-4 rad changes its phase by far less than the spread
    nudged = roots + np.array([1e-4, 1e-4])
    xn, _ = noise.curl_parameters(curl, nudged, 3)
    step = np.abs(xn[:, 10] - xp[:, 10])
    assert step.max() < 0.02 * xp[:, 10].std()


def test_seeds_and_independent_streams() -> None:
    """GIVEN one curl
    WHEN curl_parameters runs with two seeds, with the same seed twice, with an added
    variation, with its scales reordered and with a Generator
    THEN seeds differ, repeats are bit-identical, adding or reordering leaves the other
    variations' values unchanged, and a Generator seed works deterministically."""
    roots = grid_roots(8, 16, 2)
    phi = ir.Variation("x", "phi0", 0.0, 1.0)
    amp = ir.Variation("x", "A", 0.0, 0.001)
    coarse = ir.NoiseScale(2, 4, (phi,))
    fine = ir.NoiseScale(8, 16, (phi,))
    a, _ = noise.curl_parameters(curl_with(coarse, fine), roots, 1)
    b, _ = noise.curl_parameters(curl_with(coarse, fine), roots, 2)
    again, _ = noise.curl_parameters(curl_with(coarse, fine), roots, 1)
    assert not np.allclose(a[:, 10], b[:, 10])
    assert a.tobytes() == again.tobytes()
    more, _ = noise.curl_parameters(
        curl_with(ir.NoiseScale(2, 4, (amp, phi)), ir.NoiseScale(8, 16, (phi, amp))), roots, 1
    )
    assert np.array_equal(more[:, 10], a[:, 10])
    assert not np.array_equal(more[:, 0], a[:, 0])
    swapped, _ = noise.curl_parameters(curl_with(fine, coarse), roots, 1)
    assert np.array_equal(swapped, a)
    once, _ = noise.curl_parameters(curl_with(fine), roots, 1)
    twice, _ = noise.curl_parameters(curl_with(ir.NoiseScale(8, 16, (phi, phi))), roots, 1)
    assert np.all(twice[:, 10] != once[:, 10])
    assert not np.allclose(twice[:, 10], 2 * once[:, 10])  # a repeat draws a new stream
    g1, _ = noise.curl_parameters(curl_with(coarse), roots, np.random.default_rng(5))
    g2, _ = noise.curl_parameters(curl_with(coarse), roots, np.random.default_rng(5))
    assert np.array_equal(g1, g2)
    ss, _ = noise.curl_parameters(curl_with(coarse), roots, np.random.SeedSequence(1))
    one, _ = noise.curl_parameters(curl_with(coarse), roots, 1)
    assert np.array_equal(ss, one)


def test_no_noise_and_bad_variations() -> None:
    """GIVEN a curl without noise, and one naming an unknown parameter
    WHEN curl_parameters runs
    THEN the first gives the base rows, the second is a ValueError."""
    roots = grid_roots(2, 2, 2)
    xp, yp = noise.curl_parameters(ir.Curl(ir.Wave(), ir.Wave(), ()), roots, 0)
    assert np.all(xp == 0.0) and np.all(yp == 0.0)
    bad = curl_with(ir.NoiseScale(2, 2, (ir.Variation("z", "A", 0.0, 1.0),)))
    with pytest.raises(ValueError):
        noise.curl_parameters(bad, roots, 0)
    empty, _ = noise.curl_parameters(curl_with(ir.NoiseScale(2, 2, ())), np.zeros((0, 2)), 0)
    assert empty.shape == (0, 12)


def test_each_lock_shifts_its_waves_by_one_phase() -> None:
    """GIVEN a curl whose roots are split into locks (`curl.locks = locks(count: 40, phase:
    90deg)`) WHEN its per-strand parameters are drawn THEN every root's x and y phase gains its
    nearest lock centre's phase (nearest in the flattened map's plane, checked by brute force),
    within [-90deg, 90deg], one value a lock, and nothing else changes."""
    roots = grid_roots(8, 16, 20)
    plain = curl_with(x=ir.Wave(A=0.004, P0=30.0))
    locked = ir.Curl(x=plain.x, y=ir.Wave(A=0.002), noise=(), preset="custom",
                     locks=ir.Locks(40, math.pi / 2))  # fmt: skip
    base = ir.Curl(x=plain.x, y=ir.Wave(A=0.002), noise=(), preset="custom")
    bx, by = noise.curl_parameters(base, roots, 5)
    lx, ly = noise.curl_parameters(locked, roots, 5)
    phi0 = ir.OFFSET_PARAMS.index("phi0")
    shift = lx[:, phi0] - bx[:, phi0]
    assert np.array_equal(ly[:, phi0] - by[:, phi0], shift)  # x and y alike
    others = [k for k in range(len(ir.OFFSET_PARAMS)) if k != phi0]
    assert np.array_equal(lx[:, others], bx[:, others])
    centres = noise.lock_centres(ir.Locks(40, math.pi / 2), 5)
    x = roots[:, 1] * np.sin(roots[:, 0])
    y = roots[:, 1] * np.cos(roots[:, 0])
    nearest = np.argmin((x[:, None] - centres[:, 0]) ** 2 + (y[:, None] - centres[:, 1]) ** 2, 1)
    assert np.allclose(shift, centres[nearest, 2], atol=1e-12)
    assert np.all(np.abs(shift) <= math.pi / 2 + 1e-12)
    assert len(np.unique(np.round(shift, 12))) <= 40
    for lock in np.unique(nearest):  # one phase a lock
        assert np.ptp(shift[nearest == lock]) < 1e-12
    assert np.hypot(centres[:, 0], centres[:, 1]).max() <= ir.LOCK_REACH


def test_the_locks_are_the_same_at_any_hair_count() -> None:
    """GIVEN the roots of a preview and ten times as many around them WHEN the locks' phases
    are drawn for each set THEN the preview's roots get the same phases in both: the locks
    come from the seed alone, so a 3,000-hair preview shows the final groom's locks."""
    locks = ir.Locks(300, math.pi)
    few = grid_roots(6, 12, 3, seed=1)
    many = np.concatenate([grid_roots(6, 12, 30, seed=2), few])
    assert np.array_equal(
        noise.lock_phases(locks, few, 9), noise.lock_phases(locks, many, 9)[-few.shape[0] :]
    )
    assert not np.array_equal(noise.lock_phases(locks, few, 9), noise.lock_phases(locks, few, 10))
