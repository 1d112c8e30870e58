"""Spatial terms of field strength (§3.1): uniform, Eq. (1), Eq. (2), exponential, products.

Every falloff is a function of r in metres (or, for the ellipsoidal charge, the Eq. (3) parameter).
`evaluate_falloff` is the numpy form; `flatten_falloff` turns a falloff into factor records
(code, 4 parameters) that the tracer's numba kernel evaluates (`trace.falloff_factor`).

Eq. (1) is singular at r = r0. We never return NaN or infinity: the distance r - r0 is clamped
below at `IP_MIN_DISTANCE` (1 micrometre) and the power at `IP_MAX_VALUE` (1e30), so points at or
inside r0 see a large, finite, direction-dominating magnitude, as the paper intends ("hairs close
to this singular point are deformed dominantly by the field primitive").
"""

from __future__ import annotations

import math

import numpy as np

from hairc.compiler import ir

IP_MIN_DISTANCE = 1e-6  # metres: Eq. (1) uses max(r - r0, this)
IP_MAX_VALUE = 1e30  # Eq. (1)'s power term never exceeds this

CONSTANT = 0
INVERSE_POWER = 1
SMOOTH = 2
EXPONENTIAL = 3


def flatten_falloff(falloff: ir.Falloff) -> list[tuple[int, tuple[float, float, float, float]]]:
    """The falloff as a product of factor records (code, (p0, p1, p2, p3)); nested products
    are flattened."""
    if isinstance(falloff, ir.ConstantFalloff):
        return [(CONSTANT, (float(falloff.value), 0.0, 0.0, 0.0))]
    if isinstance(falloff, ir.InversePowerFalloff):
        return [(INVERSE_POWER, (float(falloff.s0), float(falloff.r0), float(falloff.e), 0.0))]
    if isinstance(falloff, ir.SmoothFalloff):
        f = falloff
        return [(SMOOTH, (float(f.s0), float(f.s1), float(f.r0), float(f.r1)))]
    if isinstance(falloff, ir.ExponentialFalloff):
        return [(EXPONENTIAL, (float(falloff.s0), float(falloff.scale), 0.0, 0.0))]
    if isinstance(falloff, ir.ProductFalloff):
        out: list[tuple[int, tuple[float, float, float, float]]] = []
        for factor in falloff.factors:
            out.extend(flatten_falloff(factor))
        return out
    raise TypeError(f"not a falloff: {falloff!r}")


def _inverse_power(s0: float, r0: float, e: float, r: np.ndarray) -> np.ndarray:
    d = np.maximum(r - r0, IP_MIN_DISTANCE)
    with np.errstate(over="ignore"):
        power = np.minimum(d ** (-e), IP_MAX_VALUE)
    return s0 * power


def _smooth(s0: float, s1: float, r0: float, r1: float, r: np.ndarray) -> np.ndarray:
    # Eq. (2); a degenerate band (r1 <= r0) is a step at r0.
    width = r1 - r0
    if width <= 0.0:
        return np.where(r <= r0, s0, s1)
    blend = 0.5 * (s0 + s1) + 0.5 * (s0 - s1) * np.cos((r - r0) / width * np.pi)
    return np.where(r <= r0, s0, np.where(r >= r1, s1, blend))


def _exponential(s0: float, scale: float, r: np.ndarray) -> np.ndarray:
    return s0 * np.exp(-r / max(scale, 1e-300))


def evaluate_falloff(falloff: ir.Falloff, r: np.ndarray) -> np.ndarray:
    """float64 array of the falloff at distances `r` (metres), same shape as `r`."""
    r = np.asarray(r, dtype=np.float64)
    out = np.ones_like(r)
    for code, (p0, p1, p2, p3) in flatten_falloff(falloff):
        if code == CONSTANT:
            out = out * p0
        elif code == INVERSE_POWER:
            out = out * _inverse_power(p0, p1, p2, r)
        elif code == SMOOTH:
            out = out * _smooth(p0, p1, p2, p3, r)
        else:
            out = out * _exponential(p0, p1, r)
    return out


def support_radius(falloff: ir.Falloff) -> float:
    """The radius beyond which the falloff is exactly 0 (math.inf when it never is).

    Eq. (2) with s1 == 0 vanishes from r1 on; a product vanishes where any factor does (the
    smallest such radius); a factor that is identically 0 gives 0."""
    radius = math.inf
    for code, (p0, p1, _p2, p3) in flatten_falloff(falloff):
        if code in (CONSTANT, INVERSE_POWER, EXPONENTIAL) and p0 == 0.0:
            return 0.0
        if code == SMOOTH:
            if p0 == 0.0 and p1 == 0.0:
                return 0.0
            if p1 == 0.0:
                radius = min(radius, max(p3, _p2))
    return radius
