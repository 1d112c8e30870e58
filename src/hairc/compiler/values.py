"""Values of the language after evaluation: numbers with dimensions (SI magnitudes), strings,
colours, symbols, vectors, lists, transforms, constructor objects and setting records.

A style evaluates to one `Record` (its settings tree); `check` validates it against the schemas
and `lower` turns it into the IR. Every value keeps the span of the expression that made it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..diagnostics import Span
from ..ir.units import ANGLE, LENGTH, SCALAR, Dim, describe_dim

# unit -> (SI factor, dimension)
UNITS: dict[str, tuple[float, Dim]] = {
    "m": (1.0, LENGTH),
    "cm": (0.01, LENGTH),
    "mm": (0.001, LENGTH),
    "um": (1e-6, LENGTH),
    "deg": (math.pi / 180.0, ANGLE),
    "rad": (1.0, ANGLE),
    "%": (0.01, SCALAR),
}


def format_quantity(value: float, d: Dim) -> str:
    if d == LENGTH:
        return f"{value * 100:g}cm" if abs(value) < 1 else f"{value:g}m"
    if d == ANGLE:
        return f"{math.degrees(value):g}deg"
    if d == SCALAR:
        return f"{value:g}"
    return f"{value:g} ({describe_dim(d)})"


@dataclass(slots=True, unsafe_hash=True)
class Num:
    """A number and its dimension. Immutable by convention, not frozen: nothing sets a
    number's fields after it is made, and a style with repeats makes tens of thousands of
    them, each in 0.2 us with plain slot stores instead of 0.8 us through a frozen class's
    setters (hashable and compared by its fields as a frozen one)."""

    value: float  # SI
    dim: Dim
    span: Span
    integral: bool = False  # written as an integer literal without unit (or made of such)


@dataclass(frozen=True)
class Str:
    value: str
    span: Span


@dataclass(frozen=True)
class Colour:
    rgb: tuple[float, float, float]
    span: Span


@dataclass(frozen=True)
class Bool:
    value: bool
    span: Span


@dataclass(frozen=True)
class Sym:
    """A bare name that is no binding: an enumeration choice such as `front` or `poisson`."""

    name: str
    span: Span


@dataclass(frozen=True, init=False)
class Vec:
    items: tuple[Value, ...]
    span: Span

    def __init__(self, items: tuple[Value, ...], span: Span):
        d = self.__dict__  # the generated __init__, without its object.__setattr__ calls
        d["items"], d["span"] = items, span


@dataclass(frozen=True)
class ListV:
    items: tuple[Value, ...]
    span: Span


@dataclass(frozen=True)
class Transform:
    matrix: tuple[float, ...]  # 16, row-major, local -> world
    span: Span


@dataclass
class Obj:
    """A constructor call such as `point_charge(strength: 2)`: its arguments, not yet checked.
    Mutable while a style body is applied (a later `curl.x.R = ...` sets an argument)."""

    kind: str
    args: dict[str, Value]
    positional: list[Value]
    span: Span
    arg_spans: dict[str, Span] = field(default_factory=dict)
    preset: str = ""


@dataclass
class Record:
    """A block of settings (`render { ... }`, a region, the style itself)."""

    entries: dict[str, Value]
    span: Span
    entry_spans: dict[str, Span] = field(default_factory=dict)


Value = Num | Str | Colour | Bool | Sym | Vec | ListV | Transform | Obj | Record


# the types a component parameter may declare (E0215 for another)
PARAMETER_TYPES = {
    "number": "a plain number",
    "length": "a length",
    "angle": "an angle",
    "point": "a point (a vector of three lengths)",
    "direction": "a direction (a vector of three plain numbers)",
    "vector": "a vector",
    "colour": "a colour",
    "string": "a string",
    "bool": "a boolean",
    "transform": "a transform",
    "falloff": "a falloff",
    "field": "a field primitive",
    "list": "a list",
    "name": "a name (a choice such as front)",
    "any": "any value",
}


def type_name(v: Value) -> str:
    if isinstance(v, Num):
        return describe_dim(v.dim)
    return {
        Str: "a string",
        Colour: "a colour",
        Bool: "a boolean",
        Sym: f"the name '{getattr(v, 'name', '')}'",
        Vec: "a vector",
        ListV: "a list",
        Transform: "a transform",
        Obj: f"{getattr(v, 'kind', '')}(...)",
        Record: "a block of settings",
    }[type(v)]


def deep_copy(v: Value) -> Value:
    """Objects and records are mutable while a body applies: copy before sharing a binding."""
    if isinstance(v, Obj):
        return Obj(
            v.kind,
            {k: deep_copy(a) for k, a in v.args.items()},
            [deep_copy(a) for a in v.positional],
            v.span,
            dict(v.arg_spans),
            v.preset,
        )
    if isinstance(v, Record):
        return Record({k: deep_copy(a) for k, a in v.entries.items()}, v.span, dict(v.entry_spans))
    if isinstance(v, (ListV, Vec)):
        if all(isinstance(a, _IMMUTABLE) for a in v.items):
            return v  # nothing inside to copy (a vector of numbers, mostly)
        return type(v)(tuple(deep_copy(a) for a in v.items), v.span)
    return v


_IMMUTABLE = (Num, Str, Colour, Bool, Sym, Transform)
