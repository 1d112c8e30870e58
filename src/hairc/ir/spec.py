"""The vocabulary of parameter types: what a parameter accepts (dimension, range, choices) and
its default in the language.

Registry entries (primitives.py, falloffs.py) declare their parameters with `param(...)`; the
compiler's checker enforces these types, the docs print them and `from_json` checks IR values
against their ranges. Defaults here are the language's: the IR itself always holds every value."""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

from .units import ANGLE, INV_AREA, INV_LENGTH, LENGTH, SCALAR, Dim

REQUIRED: Any = type("Required", (), {"__repr__": lambda self: "REQUIRED"})()


# ---------------------------------------------------------------- types
@dataclass(frozen=True)
class Q:
    """A number of dimension `dim`, optionally bounded."""

    dim: Dim
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, x: float) -> bool:
        too_low = self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo)
        too_high = self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi)
        return not (too_low or too_high)


@dataclass(frozen=True)
class Int:
    lo: int | None = None
    hi: int | None = None
    limit: str = ""  # names the budget when `hi` is one (E0506 instead of E0503)

    def contains(self, n: int) -> bool:
        return (self.lo is None or n >= self.lo) and (self.hi is None or n <= self.hi)


@dataclass(frozen=True)
class BoolT:
    pass


@dataclass(frozen=True)
class StrT:
    pass


@dataclass(frozen=True)
class ColourT:
    pass


@dataclass(frozen=True)
class Enum:
    choices: tuple[str, ...]


@dataclass(frozen=True)
class VecT:
    """n components of one type (or a tuple of n types); with `unit` (what the vector is, for
    messages) a direction: it must not be zero and the compiler normalises it."""

    n: int
    elem: object
    unit: str = ""


@dataclass(frozen=True)
class ListT:
    elem: object
    min_len: int = 0
    max_len: int = 100_000


@dataclass(frozen=True)
class ObjT:
    """A constructor value of one of `choices` (kind names, or a `Registry`: any of its kinds);
    a bare name of a kind with no required parameters (e.g. `builtin`, `none`) means that
    constructor with its defaults."""

    choices: Any

    @property
    def kinds(self) -> tuple[str, ...]:
        c = self.choices
        return tuple(c) if isinstance(c, tuple) else c.kinds()


@dataclass(frozen=True)
class OneOf:
    options: tuple[object, ...]


@dataclass(frozen=True)
class TransformT:
    pass


@dataclass(frozen=True)
class RegionRefs:
    """A list of region names (a primitive's domain)."""


@dataclass(frozen=True)
class Optional:
    inner: object  # `none` is allowed and is the default


@dataclass(frozen=True)
class Param:
    name: str
    type: object
    default: object = REQUIRED
    doc: str = ""


# ---------------------------------------------------------------- registry fields
def param(type_: object, default: object = REQUIRED, doc: str = "") -> Any:
    """A dataclass field of a registry entry: its type and language default. A default that is
    a plain value is the Python constructor's default too (the IR's JSON always holds every
    value); a default that the compiler resolves (a kind's name, None for "derived") is not."""
    meta = {"param": (type_, default, doc)}
    if isinstance(default, (bool, int, float)) or (
        isinstance(default, tuple) and all(isinstance(x, (int, float)) for x in default)
    ):
        return dataclasses.field(default=default, metadata=meta)
    return dataclasses.field(metadata=meta)


@functools.cache
def params_of(cls: type) -> tuple[Param, ...]:
    """The parameters a registry class declares with `param(...)`, in declaration order."""
    out = []
    for f in dataclasses.fields(cls):
        if "param" in f.metadata:
            type_, default, doc = f.metadata["param"]
            out.append(Param(f.name, type_, default, doc))
    return tuple(out)


@functools.cache
def own_params(cls: type, base: type) -> tuple[Param, ...]:
    """The parameters of `cls` that its registry base class does not declare."""
    common = {p.name for p in params_of(base)}
    return tuple(p for p in params_of(cls) if p.name not in common)


# ---------------------------------------------------------------- common types
LEN = Q(LENGTH)
POS_LEN = Q(LENGTH, lo=0.0, lo_open=True)
NONNEG_LEN = Q(LENGTH, lo=0.0)
ANG = Q(ANGLE)
NUM = Q(SCALAR)
POS_NUM = Q(SCALAR, lo=0.0, lo_open=True)
NONNEG_NUM = Q(SCALAR, lo=0.0)
FRACTION = Q(SCALAR, lo=0.0, hi=1.0)
INV_LEN = Q(INV_LENGTH)
INV_AR = Q(INV_AREA)
VEC3 = VecT(3, NUM)
VEC3_LEN = VecT(3, LEN)
TWIST = Q(ANGLE, lo=-math.pi / 2, hi=math.pi / 2)


def describe_type(t: Any) -> str:
    """The type as the diagnostics and the docs name it."""
    from .units import describe_dim

    if isinstance(t, Q):
        return describe_dim(t.dim)
    if isinstance(t, Int):
        return "a whole number"
    if isinstance(t, BoolT):
        return "true or false"
    if isinstance(t, StrT):
        return "a string"
    if isinstance(t, ColourT):
        return "a colour #rrggbb"
    if isinstance(t, Enum):
        return "one of " + ", ".join(t.choices)
    if isinstance(t, VecT):
        return f"a vector of {t.n} components"
    if isinstance(t, ListT):
        return "a list [...]"
    if isinstance(t, ObjT):
        return " or ".join(f"{k}(...)" for k in t.kinds)
    if isinstance(t, OneOf):
        return " or ".join(describe_type(o) for o in t.options)
    if isinstance(t, TransformT):
        return "a transform (translate, rotate, euler, look_at)"
    if isinstance(t, RegionRefs):
        return "a list of region names"
    if isinstance(t, Optional):
        return describe_type(t.inner) + " or none"
    return str(t)


__all__ = [
    "ANG",
    "FRACTION",
    "INV_AR",
    "INV_LEN",
    "LEN",
    "NONNEG_LEN",
    "NONNEG_NUM",
    "NUM",
    "POS_LEN",
    "POS_NUM",
    "REQUIRED",
    "TWIST",
    "VEC3",
    "VEC3_LEN",
    "BoolT",
    "ColourT",
    "Enum",
    "Int",
    "ListT",
    "ObjT",
    "OneOf",
    "Optional",
    "Param",
    "Q",
    "RegionRefs",
    "StrT",
    "TransformT",
    "VecT",
    "describe_type",
    "own_params",
    "param",
    "params_of",
    "ANGLE",
    "LENGTH",
    "SCALAR",
    "Dim",
]
