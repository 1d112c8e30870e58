"""Examples of every registered kind, drawn from the registry's own parameter specs, so that a
test over "every primitive" covers a kind the day it is registered (not a test module)."""

from __future__ import annotations

import numpy as np

from hairc import ir
from hairc.ir.spec import Int, Q, VecT, own_params
from hairc.ir.units import ANGLE, LENGTH


def example_value(t: object, rng: np.random.Generator, size: float) -> object:
    """A value inside the spec type `t`: lengths of about `size` metres, angles within their
    range (or +-1 rad), plain numbers about 1; directions are random unit vectors."""
    if isinstance(t, VecT):
        v = rng.normal(size=t.n)
        return tuple(float(x) for x in v / np.linalg.norm(v))
    if isinstance(t, Int):  # a whole number in its range
        return int(rng.integers(t.lo, (t.hi if t.hi is not None else t.lo + 3) + 1))
    assert isinstance(t, Q), t
    if t.dim == LENGTH:
        lo, hi = 0.3 * size, size
    elif t.dim == ANGLE:
        lo, hi = -1.0, 1.0
    else:
        lo, hi = 0.5, 2.0
    if t.lo is not None:
        lo = max(lo, t.lo)
    if t.hi is not None:
        hi = min(hi, t.hi)
    if hi <= lo:  # a narrow range: its middle
        lo, hi = t.lo if t.lo is not None else hi - 1.0, t.hi if t.hi is not None else lo + 1.0
    span = hi - lo
    return float(rng.uniform(lo + 0.05 * span, hi - 0.05 * span))


def example_primitive(
    cls: type[ir.Primitive], rng: np.random.Generator, size: float = 0.1, **common: object
) -> ir.Primitive:
    """An instance of a registered kind with every parameter drawn by `example_value`; `common`
    sets name, strength, falloff, transform or domain (defaults: unit, constant, identity)."""
    values = {p.name: example_value(p.type, rng, size) for p in own_params(cls, ir.Primitive)}
    base = {
        "name": cls.kind,
        "strength": 1.0,
        "falloff": ir.ConstantFalloff(),
        "transform": ir.IDENTITY,
        "domain": ("all",),
    }
    base.update(common)
    return cls(**base, **values)
