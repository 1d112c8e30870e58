"""What changed between two grooms, in IR terms: a walk of two `ir.Style` trees side by side.

Rules:
- Primitives are matched by name (`field roller.17`), regions by name (`region fringe`), the
  head's landmarks by name; other tuples of records (lights, noise scales) by position.
- A union member whose kind changed is one change (`length: fixed -> bsp`), not a walk of its
  fields; a region's contour and a list of names are compared whole; a BSP tree node by node
  while the shapes agree (`length.above: offset 13.58 cm -> 11.64 cm`).
- Numbers are printed with the unit a person writes: lengths in mm, cm or m (the unit of the
  larger of the two values, so both read alike), angles in deg, colours as #rrggbb,
  transforms as their translation and rotation.
- Paths are compared relative to each style's own folder (`Side.root`), so the same style at
  two places (a git revision unpacked into a temporary folder) has the same IR; a file named
  by both that differs in contents is reported too. `source` and `version` are not compared.
The result is a list of `Change`s; `group` joins them per field, region or setting, one line
each ("field roller.17: strength 2 -> 2.5; twist 22 deg -> 25 deg")."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import os
import typing
from dataclasses import dataclass

from .. import ir
from ..ir.spec import Q, VecT, params_of
from ..ir.units import ANGLE, INV_AREA, INV_LENGTH, LENGTH, SCALAR, Dim

REL_TOL = 1e-9  # floats closer than this (relatively) are equal: the IR is canonical anyway


@dataclass(frozen=True)
class Change:
    """One difference: `group` names what changed (`field roller.17`, `curl`, `hairs`), `what`
    the part of it ("strength", "x.A"; "" for the whole) and `text` says how."""

    group: str
    what: str
    text: str

    def line(self) -> str:
        return f"{self.what} {self.text}" if self.what else self.text


@dataclass(frozen=True)
class Side:
    """One groom to compare and the folder its relative paths are taken from."""

    style: ir.Style
    root: str


def diff_styles(old: Side, new: Side) -> list[Change]:
    """Every difference between two styles' IR, in a stable order."""
    out: list[Change] = []
    for f in dataclasses.fields(ir.Style):
        if f.name in ("source", "version"):
            continue
        a, b = getattr(old.style, f.name), getattr(new.style, f.name)
        if f.name == "primitives":
            _named(out, "field", a, b, old, new)
        elif f.name == "regions":
            _named(out, "region", a, b, old, new)
        else:
            _walk(out, f.name, "", a, b, _dim_of(ir.Style, f.name), old, new)
    return out


def group(changes: list[Change]) -> list[str]:
    """The changes as lines: one per field or region (`field roller.17: strength 2 -> 2.5;
    twist 22 deg -> 25 deg`), one per setting otherwise (`curl.x.A: 5 mm -> 3 mm`), in the
    order they were found."""
    lines: dict[str, list[str]] = {}
    for c in changes:
        if c.group.startswith(("field ", "region ")):
            lines.setdefault(c.group, []).append(c.line())
        else:
            key = f"{c.group}.{c.what}" if c.what else c.group
            lines.setdefault(key, []).append(c.text)
    return [f"{g}: {'; '.join(parts)}" for g, parts in lines.items()]


# ---------------------------------------------------------------- the walk
def _named(out: list[Change], label: str, a: tuple, b: tuple, old: Side, new: Side) -> None:
    olds = {x.name: x for x in a}
    news = {x.name: x for x in b}
    for name in [*olds, *(n for n in news if n not in olds)]:
        g = f"{label} {name}"
        if name not in news or name not in olds:
            verb = "removed" if name not in news else "added"
            kind = f" ({_kind_text(olds.get(name) or news[name])})" if label == "field" else ""
            out.append(Change(g, "", verb + kind))
        else:
            _record(out, g, "", olds[name], news[name], old, new, skip=("name",))


def _verb(verb: str, x: object) -> str:
    kind = getattr(type(x), "kind", "")
    return f"{verb} ({kind})" if kind else verb


def _kind_text(x: object) -> str:
    kind = getattr(type(x), "kind", "")
    return kind or type(x).__name__.lower()


def _record(
    out: list[Change],
    g: str,
    prefix: str,
    a: object,
    b: object,
    old: Side,
    new: Side,
    skip: tuple[str, ...] = (),
) -> None:
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        if f.name in skip:
            continue
        what = f"{prefix}.{f.name}" if prefix else f.name
        va, vb = getattr(a, f.name), getattr(b, f.name)
        dim = _dim_of(type(a), f.name)
        if isinstance(a, ir.Variation) and f.name in ("mean", "std"):
            dim = _WAVE_DIMS.get(a.param, SCALAR) if a.param == b.param else None  # type: ignore[attr-defined]
        _walk(out, g, what, va, vb, dim, old, new)


def _walk(
    out: list[Change],
    g: str,
    what: str,
    a: object,
    b: object,
    dim: Dim | None,
    old: Side,
    new: Side,
) -> None:
    if dataclasses.is_dataclass(a) or dataclasses.is_dataclass(b):
        if a is None or b is None or type(a) is not type(b):
            out.append(Change(g, what, f"{_summary(a, dim)} -> {_summary(b, dim)}"))
        elif isinstance(a, ir.FixedLength | ir.FixedStep):
            if not _equal(_plain(a, old), _plain(b, new)):
                out.append(Change(g, what, f"{_summary(a, dim)} -> {_summary(b, dim)}"))
        elif isinstance(a, ir.BspLength | ir.BspSplit | ir.BspCut):
            _bsp(out, g, what, a, b)
        else:
            _record(out, g, what, a, b, old, new)
        return
    name = what.rsplit(".", 1)[-1] if what else g
    if name == "path" or name == "source":
        _path(out, g, what, a, b, old, new)
        return
    if isinstance(a, tuple) and isinstance(b, tuple):
        _tuple(out, g, what, name, a, b, dim, old, new)
        return
    if not _equal(a, b):
        out.append(Change(g, what, _arrow(a, b, dim)))


def _bsp(out: list[Change], g: str, what: str, a: object, b: object) -> None:
    """Two BSP trees node by node while their shapes agree: a node is named by its way down
    from the first split (`above`, `above.below`; the first split by its kind), its plane by
    its normal and offset (`length.above: offset 13.58 cm -> 11.64 cm`); a node that became
    another kind is one change (`length.below: cut -> split`)."""
    if isinstance(a, ir.BspLength) and isinstance(b, ir.BspLength):
        a, b = a.root, b.root
    here = what or _kind_text(a)
    if type(a) is not type(b):
        out.append(Change(g, here, f"{_kind_text(a)} -> {_kind_text(b)}"))
        return
    pa, pb = a.plane, b.plane  # type: ignore[attr-defined]
    parts = []
    if not _equal(pa.normal, pb.normal):
        parts.append(f"normal {_arrow(pa.normal, pb.normal, SCALAR)}")
    if not _equal(pa.offset, pb.offset):
        parts.append(f"offset {_arrow(pa.offset, pb.offset, LENGTH)}")
    if parts:
        out.append(Change(g, here, "; ".join(parts)))
    if isinstance(a, ir.BspSplit) and isinstance(b, ir.BspSplit):
        for side in ("above", "below"):
            _bsp(out, g, f"{what}.{side}" if what else side, getattr(a, side), getattr(b, side))


def _arrow(a: object, b: object, dim: Dim | None) -> str:
    """`a -> b`, with as many digits as it takes for the two to read differently."""
    for digits in (4, 6, 9, 12, 17):
        ta, tb = _value(a, dim, b, digits), _value(b, dim, a, digits)
        if ta != tb:
            break
    return f"{ta} -> {tb}"


def _tuple(
    out: list[Change],
    g: str,
    what: str,
    name: str,
    a: tuple,
    b: tuple,
    dim: Dim | None,
    old: Side,
    new: Side,
) -> None:
    if name == "transform" and len(a) == len(b) == 16:
        _transform(out, g, what, a, b)
    elif _is_colour(name) and len(a) == len(b) == 3:
        if not _equal(a, b):
            out.append(Change(g, what, f"{_hex(a)} -> {_hex(b)}"))
    elif name == "contour":
        if not _equal(a, b):
            n = f" ({len(a)} -> {len(b)} points)" if len(a) != len(b) else ""
            out.append(Change(g, what, f"changed{n}"))
    elif name == "landmarks":
        _named_by(out, g, what, a, b, old, new)
    elif (a or b) and all(dataclasses.is_dataclass(x) for x in (*a, *b)):
        for i in range(max(len(a), len(b))):
            w = f"{what}.{i}"
            if i >= len(a):
                out.append(Change(g, w, _verb("added", b[i])))
            elif i >= len(b):
                out.append(Change(g, w, _verb("removed", a[i])))
            else:
                _walk(out, g, w, a[i], b[i], None, old, new)
    elif not _equal(a, b):
        out.append(Change(g, what, _arrow(a, b, dim)))


def _named_by(
    out: list[Change], g: str, what: str, a: tuple, b: tuple, old: Side, new: Side
) -> None:
    olds = {x.name: x for x in a}
    news = {x.name: x for x in b}
    for n in [*olds, *(k for k in news if k not in olds)]:
        if n not in news or n not in olds:
            verb = "removed" if n not in news else "added"
            out.append(Change(g, f"{what}.{n}", verb))
        else:
            _record(out, g, f"{what}.{n}", olds[n], news[n], old, new, skip=("name",))


def _transform(out: list[Change], g: str, what: str, a: tuple, b: tuple) -> None:
    if _equal(a, b):
        return
    ta, tb = (a[3], a[7], a[11]), (b[3], b[7], b[11])
    parts = []
    if not _equal(ta, tb):
        parts.append(f"translation {_arrow(ta, tb, LENGTH)}")
    ra = [a[0:3], a[4:7], a[8:11]]
    rb = [b[0:3], b[4:7], b[8:11]]
    if not _equal(tuple(x for r in ra for x in r), tuple(x for r in rb for x in r)):
        # the angle of the rotation that takes one frame to the other: trace(Ra^T Rb) = 1 + 2 cos
        trace = sum(ra[i][j] * rb[i][j] for i in range(3) for j in range(3))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0))))
        parts.append(f"turned by {angle:.3g} deg" if angle >= 0.01 else "scaled")
    out.append(Change(g, what, f"changed ({'; '.join(parts) or 'changed'})"))


def _path(out: list[Change], g: str, what: str, a: object, b: object, old: Side, new: Side):
    ra, rb = _relative(a, old), _relative(b, new)
    if ra != rb:
        out.append(Change(g, what, f"{ra} -> {rb}"))
    elif isinstance(a, str) and isinstance(b, str) and _digest(a) != _digest(b):
        out.append(Change(g, what, f"{ra}: contents changed"))


def _relative(p: object, side: Side) -> object:
    if not isinstance(p, str) or not os.path.isabs(p):
        return p
    rel = os.path.relpath(p, side.root)
    return rel.replace(os.sep, "/")


def _digest(path: str) -> str | None:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


def _plain(x: object, side: Side) -> object:
    """A record as nested tuples, its paths relative (for comparing whole)."""
    if dataclasses.is_dataclass(x):
        return (type(x).__name__,) + tuple(
            (f.name, _plain(getattr(x, f.name), side)) for f in dataclasses.fields(x)
        )
    if isinstance(x, tuple):
        return tuple(_plain(v, side) for v in x)
    return _relative(x, side) if isinstance(x, str) else x


def _equal(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float | int) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=1e-15)
    if isinstance(a, int) and isinstance(b, float) and not isinstance(a, bool):
        return _equal(b, a)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return a == b


# ---------------------------------------------------------------- values as a person writes them
def _summary(x: object, dim: Dim | None) -> str:
    if x is None:
        return "none"
    if isinstance(x, ir.FixedLength):
        return _value(x.length, LENGTH)
    if isinstance(x, ir.FixedStep):
        return _value(x.size, LENGTH)
    if dataclasses.is_dataclass(x):
        if hasattr(x, "preset") and getattr(x, "preset", "custom") != "custom":
            return str(x.preset)  # type: ignore[attr-defined]
        return _kind_text(x)
    return _value(x, dim)


def _value(x: object, dim: Dim | None, other: object = None, digits: int = 4) -> str:
    """`x` in the unit a person writes (the unit of the larger of x and `other`, so that both
    sides of an arrow read alike)."""
    if x is None:
        return "none"
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, str):
        return x
    if isinstance(x, float):
        ref = max(abs(x), abs(other) if isinstance(other, float | int) else 0.0)
        return _number(x, dim or SCALAR, ref, digits=digits)
    if isinstance(x, tuple) and all(isinstance(v, float | int) for v in x):
        ref = max([0.0] + [abs(v) for v in (*x, *(other or ())) if isinstance(v, float | int)])
        unit = _unit(dim or SCALAR, ref)
        nums = ", ".join(_number(float(v), dim or SCALAR, ref, True, digits) for v in x)
        return f"({nums}){' ' + unit if unit else ''}"
    if isinstance(x, tuple):
        return "[" + ", ".join(_value(v, dim, None, digits) for v in x) + "]"
    return str(x)


def _is_colour(name: str) -> bool:
    return "colour" in name or name == "background"


def _hex(c: tuple) -> str:
    return "#" + "".join(f"{round(v * 255):02x}" for v in c)


def _unit(dim: Dim, ref: float) -> str:
    if dim == LENGTH:
        return "mm" if ref < 0.01 else "cm" if ref < 1.0 else "m"
    if dim == ANGLE:
        return "deg"
    if dim == INV_LENGTH:
        return "/m"
    if dim == INV_AREA:
        return "/m^2"
    return ""


_SCALE = {"mm": 1000.0, "cm": 100.0, "m": 1.0, "deg": 180.0 / math.pi}


def _number(x: float, dim: Dim, ref: float, bare: bool = False, digits: int = 4) -> str:
    unit = _unit(dim, ref)
    v = x * _SCALE.get(unit, 1.0)
    text = f"{v:.{digits}g}"
    if text in ("-0", "0"):
        text = "0"
    return text if bare or not unit or text == "0" else f"{text} {unit}"


# ---------------------------------------------------------------- dimensions of the IR's fields
# Fields whose dimension the IR's types do not say (SI floats documented in comments).
_EXTRA_DIMS: dict[tuple[str, str], Dim] = {
    ("FixedLength", "length"): LENGTH,
    ("FixedStep", "size"): LENGTH,
    ("AdaptiveStep", "min_size"): LENGTH,
    ("AdaptiveStep", "max_size"): LENGTH,
    ("AdaptiveStep", "tolerance"): LENGTH,
    ("Plane", "offset"): LENGTH,
    ("ContourPoint", "azimuth"): ANGLE,
    ("ContourPoint", "polar"): ANGLE,
    ("Camera", "eye"): LENGTH,
    ("Camera", "target"): LENGTH,
    ("Camera", "fov"): ANGLE,
    ("Render", "root_width"): LENGTH,
    ("Render", "tip_width"): LENGTH,
    ("Render", "tinted_shift"): ANGLE,
    ("Collision", "margin"): LENGTH,
    ("Landmark", "point"): LENGTH,
    ("CurveSweep", "scale"): LENGTH,
    ("MeshHead", "scale"): LENGTH,
    **{("DiamondLength", k): LENGTH for k in ("top", "bottom", "front", "back", "left", "right")},
}


def _wave_dims() -> dict[str, Dim]:
    from ..compiler.schema import WAVE_PARAMS

    return dict(WAVE_PARAMS)


_WAVE_DIMS = _wave_dims()


@functools.cache
def _dims(cls: type) -> dict[str, Dim]:
    out: dict[str, Dim] = {}
    if cls is ir.Wave:
        out.update(_WAVE_DIMS)
    for p in params_of(cls):  # registry entries: primitives, falloffs
        t = p.type
        if isinstance(t, Q):
            out[p.name] = t.dim
        elif isinstance(t, VecT) and isinstance(t.elem, Q):
            out[p.name] = t.elem.dim
    try:
        hints = typing.get_type_hints(cls, include_extras=True)
    except Exception:  # noqa: BLE001 - a type the hints cannot be read from: no dimensions
        hints = {}
    for name, hint in hints.items():
        for meta in getattr(hint, "__metadata__", ()):
            if isinstance(meta, Q) and meta.dim != SCALAR:
                out.setdefault(name, meta.dim)
    for (cname, field_name), dim in _EXTRA_DIMS.items():
        if cname == cls.__name__:
            out.setdefault(field_name, dim)
    return out


def _dim_of(cls: type, name: str) -> Dim | None:
    return _dims(cls).get(name)


def quantity(x: object, dim: Dim | None, other: object = None) -> str:
    """`x` as a person writes it (in the unit of the larger of x and `other`)."""
    return _value(x, dim, other)
