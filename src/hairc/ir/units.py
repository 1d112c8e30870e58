"""Dimensions of quantities: the exponents of length and angle.

The language checks units by these (`2cm + 3deg` is an error); the IR holds every quantity in SI
(metres, radians) and its parameter specs (`spec.Q`) name the dimension they expect."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Dim:
    """Exponents of length and angle; Dim() is a plain number."""

    length: int = 0
    angle: int = 0

    def __mul__(self, other: Dim) -> Dim:
        return _dim(self.length + other.length, self.angle + other.angle)

    def __truediv__(self, other: Dim) -> Dim:
        return _dim(self.length - other.length, self.angle - other.angle)

    def half(self) -> Dim | None:
        if self.length % 2 or self.angle % 2:
            return None
        return _dim(self.length // 2, self.angle // 2)

    def describe(self) -> str:
        return describe_dim(self)


_CANONICAL: dict[tuple[int, int], Dim] = {}


def _dim(length: int, angle: int) -> Dim:
    """The one Dim of these exponents that arithmetic returns: products and quotients are made
    once each, and equal dimensions are mostly the same object (`a is b` before `a == b`)."""
    d = _CANONICAL.get((length, angle))
    if d is None:
        d = _CANONICAL[(length, angle)] = Dim(length, angle)
    return d


SCALAR = _dim(0, 0)
LENGTH = _dim(1, 0)
ANGLE = _dim(0, 1)
INV_LENGTH = _dim(-1, 0)
INV_AREA = _dim(-2, 0)

_NAMES = {
    SCALAR: "a plain number",
    LENGTH: "a length",
    ANGLE: "an angle",
    INV_LENGTH: "an inverse length (1/length)",
    INV_AREA: "an inverse area (1/length^2)",
    Dim(2, 0): "an area",
}


def describe_dim(d: Dim) -> str:
    if d in _NAMES:
        return _NAMES[d]
    parts = []
    if d.length:
        parts.append(f"m^{d.length}")
    if d.angle:
        parts.append(f"rad^{d.angle}")
    return "a quantity in " + " ".join(parts)
