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
        return Dim(self.length + other.length, self.angle + other.angle)

    def __truediv__(self, other: Dim) -> Dim:
        return Dim(self.length - other.length, self.angle - other.angle)

    def half(self) -> Dim | None:
        if self.length % 2 or self.angle % 2:
            return None
        return Dim(self.length // 2, self.angle // 2)

    def describe(self) -> str:
        return describe_dim(self)


SCALAR = Dim()
LENGTH = Dim(length=1)
ANGLE = Dim(angle=1)
INV_LENGTH = Dim(length=-1)
INV_AREA = Dim(length=-2)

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
