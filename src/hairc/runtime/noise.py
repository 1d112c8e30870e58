"""Smoothly varying random offset parameters over the scalp (§4.3).

The grid of a scale is polar over the flattened scalp map: `rings` cells along the polar angle
over [0, pi] (ring 0 touches the top of the scalp), `sectors` cells around the top over azimuth
[-pi, pi) (sector 0 starts at -pi, the back). Cell index = ring * sectors + sector.

"Random hair curliness is far from white noise" (§4.3): each scale's noise is 3D gradient
(Perlin) noise read on the unit sphere of directions from the scalp centroid, on a lattice
LATTICE_CELLS times coarser than the scale's cells (the lattice spacing is LATTICE_CELLS times
the geometric mean of a cell's polar and equatorial azimuthal extent, in radians). So one scale
varies smoothly over about two of its own cells and neighbouring cells correlate (a lattice as fine
as the cells, read at the cell centres, leaves neighbours exactly uncorrelated by symmetry);
and on the sphere the top of the scalp, where all azimuths meet, is an ordinary point, with no
seam at azimuth +-pi. The lattice is shifted by a seeded offset. Noise is read at the centre of
each cell of the finest grid (the scale with the most cells), so strands from one finest cell
share their parameters (§4.4), and divided by its expected standard deviation over those
centres (area weighted, in closed form over the random gradients), so each scale has unit
spread.

Random streams are keyed by (rings, sectors, axis, parameter, repeat) under the seed, so adding
or reordering variations does not reshuffle the others.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc import ir
from hairc.runtime import parallel
from hairc.runtime.kernel_ops import HELPER, max2
from hairc.runtime.streams import Seed, seed_sequence, substream

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_PARAM_INDEX = {name: k for k, name in enumerate(ir.OFFSET_PARAMS)}


# ---------------------------------------------------------------- the polar grid
def cell_index(root_map: np.ndarray, rings: int, sectors: int) -> np.ndarray:
    """int64 (N,): the cell (ring * sectors + sector) of each (azimuth, polar) row."""
    _check_grid(rings, sectors)
    m = np.asarray(root_map, dtype=np.float64).reshape(-1, 2)
    ring = np.clip(np.floor(m[:, 1] / math.pi * rings), 0, rings - 1).astype(np.int64)
    sector = np.floor((m[:, 0] + math.pi) / (2.0 * math.pi) * sectors).astype(np.int64)
    return ring * sectors + np.mod(sector, sectors)


def cell_centres(cells: np.ndarray, rings: int, sectors: int) -> tuple[np.ndarray, np.ndarray]:
    """(azimuth, polar) float64 of the centres of the given cells."""
    _check_grid(rings, sectors)
    cells = np.asarray(cells, dtype=np.int64)
    ring, sector = np.divmod(cells, sectors)
    azimuth = -math.pi + (sector + 0.5) * (2.0 * math.pi / sectors)
    polar = (ring + 0.5) * (math.pi / rings)
    return azimuth, polar


def _check_grid(rings: int, sectors: int) -> None:
    if rings < 1 or sectors < 1:
        raise ValueError(f"a polar grid needs rings, sectors >= 1, got {rings} x {sectors}")


LATTICE_CELLS = 2.0  # a scale's noise lattice spacing, in that scale's cells


def lattice_spacing(rings: int, sectors: int) -> float:
    """The noise lattice spacing of a (rings x sectors) scale on the unit sphere: LATTICE_CELLS
    times the geometric mean of a cell's polar extent pi / rings and its azimuthal extent at
    the equator 2 pi / sectors."""
    _check_grid(rings, sectors)
    return LATTICE_CELLS * math.sqrt((math.pi / rings) * (2.0 * math.pi / sectors))


def _directions(azimuth: np.ndarray, polar: np.ndarray) -> np.ndarray:
    """(N, 3) unit directions of flattened-map points (scalp.flatten's convention)."""
    a = np.asarray(azimuth, dtype=np.float64)
    p = np.asarray(polar, dtype=np.float64)
    s = np.sin(p)
    return np.stack([s * np.sin(a), np.cos(p), s * np.cos(a)], axis=-1)


def _lattice_points(
    azimuth: np.ndarray, polar: np.ndarray, rings: int, sectors: int, seed: Seed
) -> np.ndarray:
    """(N, 3) lattice coordinates of map points for a scale: direction / spacing + a seeded
    offset in [0, 1)^3 (so the lattice does not line up with the crown or the axes)."""
    state = seed_sequence(seed).generate_state(6, np.uint64)
    shift = (state[3:6] >> np.uint64(11)).astype(np.float64) / 2.0**53
    return _directions(azimuth, polar) / lattice_spacing(rings, sectors) + shift


# ---------------------------------------------------------------- Perlin noise
def _fade(f: np.ndarray) -> np.ndarray:
    return f * f * f * (f * (f * 6.0 - 15.0) + 10.0)


_CORNERS = tuple((a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1))


def _cell(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    base = np.floor(p)
    return base.astype(np.int64), p - base


def perlin3(points: np.ndarray, seed: Seed) -> np.ndarray:
    """3D gradient noise [Perlin 1985] at (N, 3) points in lattice units: one gradient per
    integer lattice point, uniformly distributed over the unit sphere from a hash of the point
    and the seed; quintic fade, trilinear blend. Zero at lattice points; raw values about
    +-1. Same seed and points give the same bits."""
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    k0, k1, k2 = seed_sequence(seed).generate_state(3, np.uint64)
    out = np.empty(p.shape[0])
    parallel.over(len(p), _perlin3_kernel, p, k0, k1, k2, out, grain=1024)
    return out


@njit(**HELPER, forceinline=True)
def _mix(z):
    """The splitmix64 finaliser of one uint64 (wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(**parallel.KERNEL)
def _perlin3_kernel(lo, hi, points, k0, k1, k2, out):
    """`perlin3` per point: each corner's gradient from the splitmix64 hash of its lattice
    point (the int64 coordinates' bits) and the seed's three keys, z and the angle about it
    from the hash's high and low 24 bits; the corners in `_CORNERS` order, every product
    and sum in the order the closed form writes them."""
    for n in range(lo, hi):
        b0 = math.floor(points[n, 0])
        b1 = math.floor(points[n, 1])
        b2 = math.floor(points[n, 2])
        f0 = points[n, 0] - b0
        f1 = points[n, 1] - b1
        f2 = points[n, 2] - b2
        i0 = np.int64(b0)
        i1 = np.int64(b1)
        i2 = np.int64(b2)
        s0 = f0 * f0 * f0 * (f0 * (f0 * 6.0 - 15.0) + 10.0)
        s1 = f1 * f1 * f1 * (f1 * (f1 * 6.0 - 15.0) + 10.0)
        s2 = f2 * f2 * f2 * (f2 * (f2 * 6.0 - 15.0) + 10.0)
        total = 0.0
        for corner in range(8):
            c0 = corner >> 2
            c1 = (corner >> 1) & 1
            c2 = corner & 1
            h = _mix(np.uint64(i0 + c0) * _GOLDEN + k0)
            h = _mix(h ^ (np.uint64(i1 + c1) * _GOLDEN + k1))
            h = _mix(h ^ (np.uint64(i2 + c2) * _GOLDEN + k2))
            z = np.float64(h >> np.uint64(40)) * (2.0 / 2.0**24) - 1.0
            angle = np.float64(h & np.uint64(0xFFFFFF)) * (2.0 * math.pi / 2.0**24)
            r = math.sqrt(max2(1.0 - z * z, 0.0))
            dot = r * math.cos(angle) * (f0 - c0) + r * math.sin(angle) * (f1 - c1) + z * (f2 - c2)
            w = (s0 if c0 == 1 else 1.0 - s0) * (s1 if c1 == 1 else 1.0 - s1)
            w = w * (s2 if c2 == 1 else 1.0 - s2)
            total += w * dot
        out[n] = total


def perlin3_variance(points: np.ndarray) -> np.ndarray:
    """float64 (N,): the variance of `perlin3` at each point over the random gradients:
    independent unit gradients uniform on the sphere give Var(g . d) = |d|^2 / 3, so
    Var = sum over the 8 corners of w^2 |d|^2 / 3."""
    index, frac = _cell(points)
    fade = _fade(frac)
    var = np.zeros(index.shape[0])
    for corner in _CORNERS:
        c = np.asarray(corner)
        w = np.prod(np.where(c == 1, fade, 1.0 - fade), axis=1)
        var += w * w * np.sum((frac - c) ** 2, axis=1)
    return var / 3.0


def noise_std(rings: int, sectors: int, fine_rings: int, fine_sectors: int, seed: Seed) -> float:
    """The expected standard deviation of the (rings x sectors) scale's `perlin3` read at the
    centres of the (fine_rings x fine_sectors) cells, area weighted (sin polar): the square
    root of the area-weighted mean of `perlin3_variance` at those points (which depends on
    the seed only through the lattice's offset)."""
    _check_grid(fine_rings, fine_sectors)
    azimuth, polar = cell_centres(np.arange(fine_rings * fine_sectors), fine_rings, fine_sectors)
    var = perlin3_variance(_lattice_points(azimuth, polar, rings, sectors, seed))
    area = np.sin(polar)
    return math.sqrt(float(var @ area) / float(area.sum()))


def scale_noise(
    scale: ir.NoiseScale,
    fine_rings: int,
    fine_sectors: int,
    cells: np.ndarray,
    seed: Seed,
) -> np.ndarray:
    """float64: unit-spread noise of `scale` at the centres of the given finest-grid cells."""
    azimuth, polar = cell_centres(cells, fine_rings, fine_sectors)
    raw = perlin3(_lattice_points(azimuth, polar, scale.rings, scale.sectors, seed), seed)
    return raw / noise_std(scale.rings, scale.sectors, fine_rings, fine_sectors, seed)


def point_noise(
    scale: ir.NoiseScale,
    fine_rings: int,
    fine_sectors: int,
    azimuth: np.ndarray,
    polar: np.ndarray,
    seed: Seed,
) -> np.ndarray:
    """float64: the noise of `scale` read at each root's own map place, in the unit spread of
    `scale_noise` (the same field; normalised over the finest grid's cell centres). Read per
    root, neighbouring strands differ a little and cells leave no seams: read per cell, every
    strand of a cell had one phase and the cells showed as a plaid of highlights."""
    raw = perlin3(_lattice_points(azimuth, polar, scale.rings, scale.sectors, seed), seed)
    return raw / noise_std(scale.rings, scale.sectors, fine_rings, fine_sectors, seed)


def finest_scale(curl: ir.Curl) -> ir.NoiseScale | None:
    """The scale with the most cells (the first of equals); None without noise."""
    if not curl.noise:
        return None
    return max(curl.noise, key=lambda s: s.rings * s.sectors)


# ---------------------------------------------------------------- locks
_LOCKS_KEY = 0x4C4F434B  # "LOCK": the locks' substream of the curl's seed


def lock_centres(locks: ir.Locks, seed: Seed) -> np.ndarray:
    """float64 (count, 3): each lock's centre in the flattened scalp map's plane (polar sin
    azimuth, polar cos azimuth), uniform by area over the disc of radius LOCK_REACH, and its
    phase, uniform in [-phase, phase]; drawn from the curl's seed alone (the same locks at
    any hair count)."""
    rng = np.random.default_rng(substream(seed, _LOCKS_KEY))
    radius = ir.LOCK_REACH * np.sqrt(rng.random(locks.count))
    angle = rng.uniform(-math.pi, math.pi, locks.count)
    phase = rng.uniform(-locks.phase, locks.phase, locks.count)
    return np.stack([radius * np.sin(angle), radius * np.cos(angle), phase], axis=1)


def lock_of(centres: np.ndarray, root_map: np.ndarray) -> np.ndarray:
    """int64 (N,): the index of each root's nearest lock centre in the map's plane (the lower
    index among equals), root_map (N, 2) (azimuth, polar)."""
    rm = np.asarray(root_map, dtype=np.float64).reshape(-1, 2)
    x = np.ascontiguousarray(rm[:, 1] * np.sin(rm[:, 0]))
    y = np.ascontiguousarray(rm[:, 1] * np.cos(rm[:, 0]))
    out = np.empty(rm.shape[0], dtype=np.int64)
    c = np.ascontiguousarray(centres[:, :2], dtype=np.float64)
    cx, cy = np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1])
    parallel.over(len(x), _nearest, x, y, cx, cy, out, grain=256)
    return out


@njit(**parallel.KERNEL)
def _nearest(lo, hi, x, y, cx, cy, out):
    """out[i]: the first j of the least (x[i] - cx[j])^2 + (y[i] - cy[j])^2."""
    for i in range(lo, hi):
        best = np.inf
        k = 0
        for j in range(cx.shape[0]):
            dx = x[i] - cx[j]
            dy = y[i] - cy[j]
            d = dx * dx + dy * dy
            if d < best:
                best = d
                k = j
        out[i] = k


def lock_phases(locks: ir.Locks, root_map: np.ndarray, seed: Seed) -> np.ndarray:
    """float64 (N,): the phase each root's lock adds to its waves (`ir.Locks`)."""
    centres = lock_centres(locks, seed)
    return centres[lock_of(centres, root_map), 2]


# ---------------------------------------------------------------- per-strand parameters
def curl_parameters(
    curl: ir.Curl, root_map: np.ndarray, seed: Seed
) -> tuple[np.ndarray, np.ndarray]:
    """§4.3: float64 (N, 12) offset parameters for x and y (ir.OFFSET_PARAMS order): the
    base values curl.x / curl.y plus, for every scale and variation, mean + std * noise read
    at the strand's root (`point_noise`)."""
    root_map = np.asarray(root_map, dtype=np.float64).reshape(-1, 2)
    n = root_map.shape[0]
    rows = [np.array([getattr(w, k) for k in ir.OFFSET_PARAMS]) for w in (curl.x, curl.y)]
    params = [np.tile(r, (n, 1)) for r in rows]
    if curl.locks is not None and n:
        shift = lock_phases(curl.locks, root_map, seed)
        for p in params:
            p[:, _PARAM_INDEX["phi0"]] += shift
    fine = finest_scale(curl)
    if fine is None or n == 0:
        return params[0], params[1]
    root = seed_sequence(seed)  # once: a Generator is drawn from only here
    seen: dict[tuple[int, int, int, int], int] = {}
    for scale in curl.noise:
        _check_grid(scale.rings, scale.sectors)
        for var in scale.variations:
            if var.axis not in ("x", "y") or var.param not in _PARAM_INDEX:
                raise ValueError(f"no offset parameter {var.axis}.{var.param}")
            axis = 0 if var.axis == "x" else 1
            k = _PARAM_INDEX[var.param]
            key = (scale.rings, scale.sectors, axis, k)
            repeat = seen.get(key, 0)
            seen[key] = repeat + 1
            if var.std == 0.0:
                params[axis][:, k] += var.mean
                continue
            seed_k = substream(root, *key, repeat)
            noise = point_noise(scale, fine.rings, fine.sectors, root_map[:, 0], root_map[:, 1],
                                seed_k)  # fmt: skip
            params[axis][:, k] += var.mean + var.std * noise
    return params[0], params[1]
