"""Smoothly varying random offset parameters over the scalp (§4.3).

The grid of a scale is polar over the flattened scalp map: `rings` cells along the polar angle
over [0, pi] (ring 0 touches the top of the scalp), `sectors` cells around the top over azimuth
[-pi, pi) (sector 0 starts at -pi, the back). Cell index = ring * sectors + sector.

Each scale's noise is 2D gradient (Perlin) noise on a lattice whose points are that scale's cell
corners: lattice coordinates u = (azimuth + pi) / 2pi * sectors (periodic with period
`sectors`) and v = polar / pi * rings. The lattice row v == 0 (the top of the scalp, where all
azimuths meet) has zero gradients, so every scale is continuous over the top. Noise is read at
the centre of each cell of the finest grid (the scale with the most cells), so strands from one
finest cell share their parameters (§4.4), and divided by its expected standard deviation over
those centres (area weighted, computed in closed form), so each scale has unit spread.

Random streams are keyed by (rings, sectors, axis, parameter, repeat) under the seed, so adding
or reordering variations does not reshuffle the others.
"""

from __future__ import annotations

import math

import numpy as np

from hairc import ir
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


def _lattice(
    azimuth: np.ndarray, polar: np.ndarray, rings: int, sectors: int
) -> tuple[np.ndarray, np.ndarray]:
    u = (np.asarray(azimuth, dtype=np.float64) + math.pi) / (2.0 * math.pi) * sectors
    v = np.asarray(polar, dtype=np.float64) / math.pi * rings
    return u, v


def _mix(z: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser on uint64 arrays (wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


# ---------------------------------------------------------------- Perlin noise
def _fade(f: np.ndarray) -> np.ndarray:
    return f * f * f * (f * (f * 6.0 - 15.0) + 10.0)


def perlin2(
    u: np.ndarray,
    v: np.ndarray,
    period_u: int,
    seed: Seed,
    *,
    pin_v0: bool = True,
) -> np.ndarray:
    """2D gradient noise [Perlin 1985] at (u, v) in lattice units, periodic in u with the
    integer period `period_u`. Gradients are unit vectors at hashed random angles, one per
    lattice point (i mod period_u, j); with `pin_v0` the row j == 0 has zero gradients (the
    noise vanishes along v == 0). Quintic fade. Raw values: about +-0.7, zero at lattice
    points. Same seed and points give the same bits."""
    if period_u < 1:
        raise ValueError(f"period_u must be >= 1, got {period_u}")
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    shape = np.broadcast_shapes(u.shape, v.shape)
    u = np.broadcast_to(u, shape).ravel()
    v = np.broadcast_to(v, shape).ravel()
    k0, k1 = seed_sequence(seed).generate_state(2, np.uint64)
    fu0 = np.floor(u)
    fv0 = np.floor(v)
    fu = u - fu0
    fv = v - fv0
    i0 = np.mod(fu0.astype(np.int64), period_u)
    i1 = np.mod(i0 + 1, period_u)
    j0 = fv0.astype(np.int64)
    j1 = j0 + 1

    def corner(i: np.ndarray, j: np.ndarray, du: np.ndarray, dv: np.ndarray) -> np.ndarray:
        h = _mix(i.astype(np.uint64) * _GOLDEN + k0)
        h = _mix(h ^ (j.view(np.uint64) * _GOLDEN + k1))
        angle = (h >> np.uint64(11)).astype(np.float64) * (2.0 * math.pi / 2.0**53)
        dot = np.cos(angle) * du + np.sin(angle) * dv
        return np.where(j == 0, 0.0, dot) if pin_v0 else dot

    n00 = corner(i0, j0, fu, fv)
    n10 = corner(i1, j0, fu - 1.0, fv)
    n01 = corner(i0, j1, fu, fv - 1.0)
    n11 = corner(i1, j1, fu - 1.0, fv - 1.0)
    su = _fade(fu)
    sv = _fade(fv)
    lo = n00 + su * (n10 - n00)
    hi = n01 + su * (n11 - n01)
    return (lo + sv * (hi - lo)).reshape(shape)


def noise_std(
    rings: int, sectors: int, fine_rings: int, fine_sectors: int, *, pin_v0: bool = True
) -> float:
    """The expected standard deviation of `perlin2` on the lattice of a (rings x sectors)
    scale, read at the centres of the (fine_rings x fine_sectors) cells, area weighted
    (sin polar). Closed form: with independent uniformly random gradient directions,
    Var(g . d) = |d|^2 / 2, so Var = sum over corners of w^2 |d|^2 / 2; the grid of centres is
    a tensor product, so the mean separates into azimuth and polar factors."""
    _check_grid(rings, sectors)
    _check_grid(fine_rings, fine_sectors)
    azimuth = -math.pi + (np.arange(fine_sectors) + 0.5) * (2.0 * math.pi / fine_sectors)
    polar = (np.arange(fine_rings) + 0.5) * (math.pi / fine_rings)
    u, v = _lattice(azimuth, polar, rings, sectors)
    fu = u - np.floor(u)
    su = _fade(fu)
    if sectors == 1:  # both azimuth corners are the same lattice point: one gradient
        x_terms = [(1.0, float(np.mean((fu - su) ** 2)))]
    else:
        x_terms = [
            (float(np.mean((1 - su) ** 2)), float(np.mean((1 - su) ** 2 * fu**2))),
            (float(np.mean(su**2)), float(np.mean(su**2 * (fu - 1) ** 2))),
        ]
    j0 = np.floor(v)
    fv = v - j0
    sv = _fade(fv)
    area = np.sin(polar)
    area = area / area.sum()
    low = area * ((j0 != 0) if pin_v0 else 1.0)
    y_terms = [
        (float(np.sum(low * (1 - sv) ** 2)), float(np.sum(low * (1 - sv) ** 2 * fv**2))),
        (float(np.sum(area * sv**2)), float(np.sum(area * sv**2 * (fv - 1) ** 2))),
    ]
    var = 0.5 * sum(xw * yd + xd * yw for xw, xd in x_terms for yw, yd in y_terms)
    return math.sqrt(var)


def scale_noise(
    scale: ir.NoiseScale,
    fine_rings: int,
    fine_sectors: int,
    cells: np.ndarray,
    seed: Seed,
) -> np.ndarray:
    """float64: unit-spread noise of `scale` at the centres of the given finest-grid cells."""
    azimuth, polar = cell_centres(cells, fine_rings, fine_sectors)
    u, v = _lattice(azimuth, polar, scale.rings, scale.sectors)
    raw = perlin2(u, v, scale.sectors, seed)
    return raw / noise_std(scale.rings, scale.sectors, fine_rings, fine_sectors)


def finest_scale(curl: ir.Curl) -> ir.NoiseScale | None:
    """The scale with the most cells (the first of equals); None without noise."""
    if not curl.noise:
        return None
    return max(curl.noise, key=lambda s: s.rings * s.sectors)


# ---------------------------------------------------------------- per-strand parameters
def curl_parameters(
    curl: ir.Curl, root_map: np.ndarray, seed: Seed
) -> tuple[np.ndarray, np.ndarray]:
    """§4.3: float64 (N, 12) offset parameters for x and y (ir.OFFSET_PARAMS order): the
    base values curl.x / curl.y plus, for every scale and variation, mean + std * noise read
    at the centre of the strand's finest-grid cell."""
    root_map = np.asarray(root_map, dtype=np.float64).reshape(-1, 2)
    n = root_map.shape[0]
    rows = [np.array([getattr(w, k) for k in ir.OFFSET_PARAMS]) for w in (curl.x, curl.y)]
    params = [np.tile(r, (n, 1)) for r in rows]
    fine = finest_scale(curl)
    if fine is None or n == 0:
        return params[0], params[1]
    cells, inverse = np.unique(cell_index(root_map, fine.rings, fine.sectors), return_inverse=True)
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
            noise = scale_noise(scale, fine.rings, fine.sectors, cells, seed_k)
            params[axis][:, k] += (var.mean + var.std * noise)[inverse]
    return params[0], params[1]
