"""Spatial terms of field strength (§3.1), one registry entry each: uniform, Eq. (1), Eq. (2),
exponential, and products of them.

An entry is its IR type (a frozen dataclass whose fields are its parameters, declared with
`spec.param`: the checker's schema and the docs read them), its factor record for the tracer's
numba kernel (`code` and `record()`: `trace.falloff_factor` has one branch per code), its
numpy form (`values`, the reference the kernel is tested against) and where it vanishes
(`support`). Every falloff is a function of r in metres (for the ellipsoidal charge, the
Eq. (3) parameter).

Eq. (1) is singular at r = r0. It never returns NaN or infinity: the distance r - r0 is clamped
below at IP_MIN_DISTANCE (1 micrometre) and the power at IP_MAX_VALUE (1e30), so points at or
inside r0 see a large, finite, direction-dominating magnitude, as the paper intends ("hairs close
to this singular point are deformed dominantly by the field primitive").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from .base import Registry
from .spec import NONNEG_LEN, NUM, POS_LEN, ListT, ObjT, Q, param
from .units import SCALAR

IP_MIN_DISTANCE = 1e-6  # metres: Eq. (1) uses max(r - r0, this)
IP_MAX_VALUE = 1e30  # Eq. (1)'s power term never exceeds this

Record4 = tuple[float, float, float, float]

FALLOFFS: Registry[type[Falloff]] = Registry("falloff")


@dataclass(frozen=True, kw_only=True)
class Falloff:
    """A spatial term: a product of leaf factors (a leaf is its own only factor)."""

    kind: ClassVar[str] = ""
    code: ClassVar[int] = -1  # the kernel's factor code; -1: not a leaf
    summary: ClassVar[str] = ""
    positional: ClassVar[int] = 0  # leading parameters a call may give without names
    # cross-parameter rules the checker enforces: (holds(values), parameter to blame, message)
    rules: ClassVar[tuple[tuple[Callable[[dict], bool], str, str], ...]] = ()

    def leaves(self) -> tuple[Falloff, ...]:
        """The leaf factors whose product this falloff is (nested products flattened)."""
        return (self,)

    def record(self) -> Record4:
        """The four parameters the kernel's factor branch reads."""
        raise TypeError(f"{self.kind} is not a leaf factor")

    def values(self, r: Any) -> Any:
        """numpy: this leaf's value at distances r (an array, metres)."""
        raise TypeError(f"{self.kind} is not a leaf factor")

    def support(self) -> float:
        """The radius from which this leaf is exactly 0 (0: everywhere; inf: never)."""
        return math.inf


@FALLOFFS.register
@dataclass(frozen=True, kw_only=True)
class ConstantFalloff(Falloff):
    """A uniform spatial term."""

    kind = "constant"
    code = 0
    positional = 1
    summary = "uniform spatial term"
    value: float = param(NUM, 1.0, "the term's value")

    def record(self) -> Record4:
        return (float(self.value), 0.0, 0.0, 0.0)

    def values(self, r: Any) -> Any:
        return self.value

    def support(self) -> float:
        return 0.0 if self.value == 0.0 else math.inf


@FALLOFFS.register
@dataclass(frozen=True, kw_only=True)
class InversePowerFalloff(Falloff):
    """Eq. (1): IP(r) = s0 / (r - r0)^e, r in metres."""

    kind = "inverse_power"
    code = 1
    summary = "Eq. (1): s0 / (r - r0)^e"
    s0: float = param(NUM, 1.0, "strength at unit distance")
    r0: float = param(NONNEG_LEN, 0.0, "the singular radius")
    e: float = param(Q(SCALAR, lo=0.0), 2.0, "the power")

    def record(self) -> Record4:
        return (float(self.s0), float(self.r0), float(self.e), 0.0)

    def values(self, r: Any) -> Any:
        import numpy as np

        d = np.maximum(r - self.r0, IP_MIN_DISTANCE)
        with np.errstate(over="ignore"):
            power = np.minimum(d ** (-self.e), IP_MAX_VALUE)
        return self.s0 * power

    def support(self) -> float:
        return 0.0 if self.s0 == 0.0 else math.inf


@FALLOFFS.register
@dataclass(frozen=True, kw_only=True)
class SmoothFalloff(Falloff):
    """Eq. (2): s0 up to r0, cosine blend to s1 at r1, s1 beyond."""

    kind = "smooth"
    code = 2
    summary = "Eq. (2): s0 inside r0, a cosine to s1 at r1"
    rules = ((lambda v: v["r0"] < v["r1"], "r0", "r0 must be less than r1"),)
    s0: float = param(NUM, 1.0, "the value inside r0")
    s1: float = param(NUM, 0.0, "the value beyond r1")
    r0: float = param(NONNEG_LEN, doc="where the blend starts")
    r1: float = param(POS_LEN, doc="where the blend ends (r0 < r1)")

    def record(self) -> Record4:
        return (float(self.s0), float(self.s1), float(self.r0), float(self.r1))

    def values(self, r: Any) -> Any:
        import numpy as np

        s0, s1, r0, r1 = self.s0, self.s1, self.r0, self.r1
        width = r1 - r0
        if width <= 0.0:  # a degenerate band is a step at r0
            return np.where(r <= r0, s0, s1)
        blend = 0.5 * (s0 + s1) + 0.5 * (s0 - s1) * np.cos((r - r0) / width * np.pi)
        return np.where(r <= r0, s0, np.where(r >= r1, s1, blend))

    def support(self) -> float:
        if self.s0 == 0.0 and self.s1 == 0.0:
            return 0.0
        if self.s1 == 0.0:
            return max(self.r1, self.r0)
        return math.inf


@FALLOFFS.register
@dataclass(frozen=True, kw_only=True)
class ExponentialFalloff(Falloff):
    """s0 * exp(-r / scale)."""

    kind = "exponential"
    code = 3
    summary = "s0 * exp(-r / scale)"
    s0: float = param(NUM, 1.0, "the value at r = 0")
    scale: float = param(POS_LEN, doc="the distance over which it falls by e")

    def record(self) -> Record4:
        return (float(self.s0), float(self.scale), 0.0, 0.0)

    def values(self, r: Any) -> Any:
        import numpy as np

        return self.s0 * np.exp(-r / max(self.scale, 1e-300))

    def support(self) -> float:
        return 0.0 if self.s0 == 0.0 else math.inf


@FALLOFFS.register
@dataclass(frozen=True, kw_only=True)
class ProductFalloff(Falloff):
    """The product of its factors (Eq. 1 x Eq. 2 is the paper's example)."""

    kind = "product"
    summary = "the product of falloffs (`a * b` in a script)"
    factors: tuple[Falloff, ...] = param(ListT(ObjT(FALLOFFS), 2), doc="the factors")

    def leaves(self) -> tuple[Falloff, ...]:
        return tuple(leaf for f in self.factors for leaf in f.leaves())


FALLOFF_TYPE = ObjT(FALLOFFS)  # a parameter that takes a falloff of any kind


def factor_records(falloff: Falloff) -> list[tuple[int, Record4]]:
    """The falloff as a product of kernel factor records (code, (p0, p1, p2, p3))."""
    return [(leaf.code, leaf.record()) for leaf in falloff.leaves()]


def evaluate_falloff(falloff: Falloff, r: Any) -> Any:
    """float64 array of the falloff at distances `r` (metres), same shape as `r` (numpy)."""
    import numpy as np

    r = np.asarray(r, dtype=np.float64)
    out = np.ones_like(r)
    for leaf in falloff.leaves():
        out = out * leaf.values(r)
    return out


def support_radius(falloff: Falloff) -> float:
    """The radius beyond which the falloff is exactly 0 (math.inf when it never is): Eq. (2)
    with s1 == 0 vanishes from r1 on; a product vanishes where any factor does."""
    return min((leaf.support() for leaf in falloff.leaves()), default=math.inf)
