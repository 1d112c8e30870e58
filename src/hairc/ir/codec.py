"""The IR as text: the canonical JSON printer, the reader that validates and rebuilds the frozen
dataclasses, the hash that names an IR, and the fingerprint of the IR's shape.

`to_json(ir)` is the one canonical printer (sorted keys, 2-space indent, every float as the
shortest digits that read back as exactly that float, a union member's `kind` beside its
fields): golden tests, `hairc ir`, `ir_hash` and `content_hash` use it. `from_json(text,
file)` reads it back: every field present and no other, of its
type (an int where an int belongs, finite numbers, known kinds, enumerations and ranges as the
types declare them), names resolved (domains name regions of the style), the version this hairc
reads. It raises `IRError` with a positioned diagnostic (file:line:col of the offending value).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import types
import typing
from functools import cache
from typing import Annotated, Any

from .. import codes
from ..codes import Code
from ..diagnostics import Diagnostic, Span
from . import limits
from .falloffs import FALLOFFS, Falloff
from .melanin import melanin_colour
from .primitives import PRIMITIVES, Primitive
from .spec import Enum, Int, Q, VecT, params_of
from .types import AdaptiveStep, Style
from .version import IR_VERSION

Path = tuple[str | int, ...]  # a value's place in the JSON: keys and list indices

_REGISTRIES = {Primitive: PRIMITIVES, Falloff: FALLOFFS}


# ---------------------------------------------------------------- printing
class _Float(float):
    """A float that prints as the shortest text that reads back as the same float."""


def _kind(value: Any) -> str:
    return getattr(type(value), "kind", "") or ""


def _canon(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: _canon(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if _kind(value):
            out["kind"] = _kind(value)
        return out
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return _Float(value)
    if isinstance(value, (tuple, list)):
        return [_canon(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _canon(v) for k, v in value.items()}
    raise TypeError(f"not an IR value: {value!r}")


def format_float(x: float) -> str:
    if math.isnan(x) or math.isinf(x):
        raise ValueError("the IR never holds NaN or infinity")
    if x == 0.0:
        return "0.0"
    text = repr(float(x))  # the shortest round-tripping digits: the JSON is exact
    if "e" in text:
        mantissa, exponent = text.split("e")
        if "." not in mantissa:
            mantissa += ".0"
        return f"{mantissa}e{int(exponent)}"
    if "." not in text:
        text += ".0"
    return text


def _dump(value: Any, indent: int, level: int) -> str:
    pad = " " * (indent * (level + 1))
    end = " " * (indent * level)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [
            f"{pad}{json.dumps(k)}: {_dump(value[k], indent, level + 1)}" for k in sorted(value)
        ]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, list):
        if not value:
            return "[]"
        if all(isinstance(v, (_Float, int)) and not isinstance(v, bool) for v in value):
            return "[" + ", ".join(_dump(v, indent, level + 1) for v in value) + "]"
        items = [pad + _dump(v, indent, level + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    if isinstance(value, _Float):
        return format_float(value)
    return json.dumps(value)


def to_json(node: Any) -> str:
    """The canonical JSON text of an IR node (sorted keys, 2-space indent, exact floats)."""
    return _dump(_canon(node), 2, 0) + "\n"


def ir_hash(style: Style) -> str:
    """sha256 of the canonical JSON: the name of a compiled style (caches)."""
    return hashlib.sha256(to_json(style).encode()).hexdigest()


def _file_identity(path: str) -> str:
    """A file named by its base name and the sha256 of its bytes (its name if unreadable)."""
    import os

    name = os.path.basename(path)
    try:
        with open(path, "rb") as f:
            return f"{name}:{hashlib.sha256(f.read()).hexdigest()}"
    except OSError:
        return name


def content_hash(style: Style) -> str:
    """sha256 of the canonical JSON with every absolute path replaced by what it names: the
    script by its base name, a mesh or a sweep file by its base name and the hash of its bytes.
    The same script and files give the same hash wherever the project is checked out (the
    hash that outputs carry in their metadata, so that committed pictures reproduce from a
    fresh clone), and a changed mesh gives another."""
    import dataclasses
    import os

    changes: dict[str, object] = {}
    if not style.source.startswith("stdlib:"):
        changes["source"] = os.path.basename(style.source)
    path = getattr(style.head, "path", None)
    if isinstance(path, str):
        changes["head"] = dataclasses.replace(style.head, path=_file_identity(path))
    path = getattr(style.sweep, "path", None)
    if isinstance(path, str):
        changes["sweep"] = dataclasses.replace(style.sweep, path=_file_identity(path))
    return ir_hash(dataclasses.replace(style, **changes))


# ---------------------------------------------------------------- reading
class IRError(Exception):
    """An IR file that cannot be read: its diagnostic and the text it points into."""

    def __init__(self, diagnostic: Diagnostic, text: str):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic
        self.text = text


class _Invalid(Exception):
    def __init__(self, code: Code, message: str, path: Path, hint: str | None = None):
        super().__init__(message)
        self.code, self.message, self.path, self.hint = code, message, path, hint


def from_json(text: str, file: str = "<ir>") -> Style:
    """The `Style` an IR text holds, validated (see the module's rules); IRError if not."""
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except (json.JSONDecodeError, ValueError, RecursionError) as exc:
        line, col = (exc.lineno, exc.colno) if isinstance(exc, json.JSONDecodeError) else (1, 1)
        message = exc.msg if isinstance(exc, json.JSONDecodeError) else str(exc)
        if isinstance(exc, RecursionError):
            message = "its values are nested too deeply"
        diag = Diagnostic(
            codes.NOT_IR_JSON,
            f"not an IR file: {message}",
            Span.point(file, line, col),
            "IR files are written by `hairc ir SCRIPT -o NAME.ir.json`",
        )
        raise IRError(diag, text) from None
    try:
        if not isinstance(data, dict):
            raise _Invalid(codes.NOT_IR_JSON, "not an IR file: it holds no JSON object", ())
        version = data.get("version")
        if version != IR_VERSION:
            raise _Invalid(
                codes.IR_VERSION_MISMATCH,
                f"this IR has version {version!r}; this hairc reads IR version {IR_VERSION}",
                ("version",) if "version" in data else (),
                "compile the script again with this hairc: hairc ir SCRIPT -o NAME.ir.json",
            )
        try:
            style = _decode(Style, data, ())
        except RecursionError:
            raise _Invalid(
                codes.INVALID_IR, "the IR is nested too deeply to be a style", ()
            ) from None
        _check_style(style)
    except _Invalid as bad:
        diag = Diagnostic(bad.code, bad.message, _span(text, file, bad.path), bad.hint)
        raise IRError(diag, text) from None
    return style


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number the IR holds")


def _where(path: Path) -> str:
    out = ""
    for key in path:
        out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else key)
    return out or "the IR"


def _fail(path: Path, message: str) -> typing.NoReturn:
    raise _Invalid(codes.INVALID_IR, f"{_where(path)}: {message}", path)


def _json_type(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    return "an object"


@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls, include_extras=True)


def _decode(tp: Any, v: Any, path: Path) -> Any:
    origin = typing.get_origin(tp)
    if origin is Annotated:
        inner, *meta = typing.get_args(tp)
        value = _decode(inner, v, path)
        for m in meta:
            _check_meta(m, value, path)
        return value
    if origin in (types.UnionType, typing.Union):
        options = typing.get_args(tp)
        if v is None:
            if type(None) in options:
                return None
            _fail(path, "expected a value, found null")
        real = [o for o in options if o is not type(None)]
        if len(real) == 1:
            return _decode(real[0], v, path)
        return _decode_tagged(real, v, path)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(v, list):
            _fail(path, f"expected a list, found {_json_type(v)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_decode(args[0], x, (*path, i)) for i, x in enumerate(v))
        if len(v) != len(args):
            _fail(path, f"expected {len(args)} items, found {len(v)}")
        return tuple(
            _decode(a, x, (*path, i)) for i, (a, x) in enumerate(zip(args, v, strict=True))
        )
    if tp is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            _fail(path, f"expected a number, found {_json_type(v)}")
        if not math.isfinite(v):
            _fail(path, "expected a finite number")
        return float(v)
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            _fail(path, f"expected a whole number, found {_json_type(v)}")
        return v
    if tp is bool:
        if not isinstance(v, bool):
            _fail(path, f"expected true or false, found {_json_type(v)}")
        return v
    if tp is str:
        if not isinstance(v, str):
            _fail(path, f"expected a string, found {_json_type(v)}")
        return v
    if tp in _REGISTRIES:
        return _decode_tagged(list(_REGISTRIES[tp]), v, path)
    if dataclasses.is_dataclass(tp):
        return _decode_record(tp, v, path)
    raise TypeError(f"the IR reader has no rule for {tp!r}")  # a type the IR never uses


def _decode_tagged(options: list[type], v: Any, path: Path) -> Any:
    by_kind = {o.kind: o for o in options}
    if not isinstance(v, dict):
        _fail(path, f"expected an object, found {_json_type(v)}")
    kind = v.get("kind")
    if kind not in by_kind:
        known = ", ".join(sorted(by_kind))
        if kind is None:
            _fail(path, f"no kind given; expected one of {known}")
        _fail((*path, "kind"), f"{kind!r} is no kind hairc knows here; expected one of {known}")
    return _decode_record(by_kind[kind], v, path)


def _decode_record(cls: type, v: Any, path: Path) -> Any:
    if not isinstance(v, dict):
        _fail(path, f"expected an object, found {_json_type(v)}")
    hints = _hints(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    kind = getattr(cls, "kind", "") or ""
    allowed = set(fields) | ({"kind"} if kind else set())
    for key in v:
        if key not in allowed:
            _fail((*path, key), f"unknown field '{key}' in {kind or cls.__name__}")
    missing = [f for f in fields if f not in v]
    if missing:
        _fail(path, f"{kind or cls.__name__} lacks {', '.join(repr(m) for m in missing)}")
    if kind and v.get("kind") != kind:
        _fail((*path, "kind"), f"expected kind {kind!r}")
    values = {name: _decode(hints[name], v[name], (*path, name)) for name in fields}
    obj = cls(**values)
    for p in params_of(cls) if kind else ():  # registry parameters carry their ranges
        _check_meta(p.type, values[p.name], (*path, p.name))
    return obj


def _check_meta(meta: Any, value: Any, path: Path) -> None:
    if isinstance(meta, Q) and isinstance(value, float) and not meta.contains(value):
        _fail(path, f"{value:g} is outside the range {_range(meta)}")
    elif isinstance(meta, Int) and isinstance(value, int) and not meta.contains(value):
        _fail(path, f"{value} is outside {meta.lo}..{meta.hi}")
    elif isinstance(meta, Enum) and value not in meta.choices:
        _fail(path, f"{value!r} is not one of {', '.join(meta.choices)}")
    elif isinstance(meta, int) and not isinstance(meta, bool) and len(value) != meta:
        _fail(path, f"expected {meta} numbers, found {len(value)}")
    elif isinstance(meta, VecT) and meta.unit and not any(value):
        _fail(path, f"{meta.unit} must not be the zero vector")


def _range(q: Q) -> str:
    lo = "-inf" if q.lo is None else f"{q.lo:g}"
    hi = "inf" if q.hi is None else f"{q.hi:g}"
    left = "(" if q.lo_open or q.lo is None else "["
    right = ")" if q.hi_open or q.hi is None else "]"
    return f"{left}{lo}, {hi}{right}"


def _check_style(style: Style) -> None:
    """What the types alone do not say: names unique and resolved, shares, unit normals, the
    hair colour that of its melanin."""
    names = [r.name for r in style.regions]
    if not names:
        _fail(("regions",), "a style has at least one region")
    for i, name in enumerate(names):
        if name in names[:i]:
            _fail(("regions", i, "name"), f"region '{name}' is listed twice")
    shares = sum(r.share for r in style.regions if r.share is not None)
    if shares > 1.0 + 1e-9:
        _fail(("regions",), f"the regions' shares add up to {shares:g}, over 1")
    if len(style.primitives) > limits.MAX_PRIMITIVES:
        _fail(("primitives",), f"over the primitive limit of {limits.MAX_PRIMITIVES}")
    seen: set[str] = set()
    for i, prim in enumerate(style.primitives):
        if prim.name in seen:
            _fail(("primitives", i, "name"), f"primitive '{prim.name}' is listed twice")
        seen.add(prim.name)
        for region in prim.domain:
            if region not in names:
                _fail(("primitives", i, "domain"), f"no region '{region}' in this style")
    for i, region in enumerate(style.regions):
        if len(region.contour) < 3:
            _fail(("regions", i, "contour"), "a contour needs at least 3 points")
    for path, normal in _planes(style):
        if abs(math.sqrt(sum(c * c for c in normal)) - 1.0) > 1e-6:
            _fail(path, "a plane's normal must have unit length")
    if isinstance(style.step, AdaptiveStep) and style.step.min_size > style.step.max_size:
        _fail(("step", "min_size"), "an adaptive step's min_size must not exceed its max_size")
    melanin = style.render.hair_melanin
    if melanin is not None:
        expected = melanin_colour(melanin.eumelanin, melanin.pheomelanin)
        if math.dist(style.render.hair_colour, expected) > 1e-5:
            shown = ", ".join(f"{c:g}" for c in expected)
            _fail(("render", "hair_colour"), f"is not the colour of hair_melanin ({shown})")
    camera = style.render.camera
    if math.dist(camera.eye, camera.target) < 1e-6:
        _fail(("render", "camera", "eye"), "the camera's eye and target coincide")
    if not any(camera.up):
        _fail(("render", "camera", "up"), "the camera's up must not be the zero vector")


def _planes(style: Style) -> list[tuple[Path, tuple[float, ...]]]:
    out: list[tuple[Path, tuple[float, ...]]] = []

    def walk(node: Any, path: Path) -> None:
        if hasattr(node, "plane"):
            out.append(((*path, "plane", "normal"), node.plane.normal))
        for key in ("root", "above", "below"):
            if hasattr(node, key):
                walk(getattr(node, key), (*path, key))

    walk(style.length, ("length",))
    for i, region in enumerate(style.regions):
        if region.length is not None:
            walk(region.length, ("regions", i, "length"))
    return out


# ---------------------------------------------------------------- positions of errors
_WS = re.compile(r"[ \t\n\r]*")


def _offset(text: str, path: Path) -> tuple[int, int]:
    """(start, end) offsets of the value at `path` in the JSON text (as far as it exists)."""
    decoder = json.JSONDecoder()
    pos = _WS.match(text, 0).end()  # type: ignore[union-attr]
    try:
        for key in path:
            if isinstance(key, str):
                if text[pos] != "{":
                    break
                pos = _WS.match(text, pos + 1).end()  # type: ignore[union-attr]
                found = False
                while text[pos] == '"':
                    name, end = json.decoder.scanstring(text, pos + 1)
                    pos = _WS.match(text, end).end() + 1  # type: ignore[union-attr]
                    pos = _WS.match(text, pos).end()  # type: ignore[union-attr]
                    if name == key:
                        found = True
                        break
                    _, pos = decoder.raw_decode(text, pos)
                    pos = _WS.match(text, pos).end()  # type: ignore[union-attr]
                    if text[pos] == ",":
                        pos = _WS.match(text, pos + 1).end()  # type: ignore[union-attr]
                if not found:
                    break
            else:
                if text[pos] != "[":
                    break
                pos = _WS.match(text, pos + 1).end()  # type: ignore[union-attr]
                for _ in range(key):
                    _, pos = decoder.raw_decode(text, pos)
                    pos = _WS.match(text, pos).end() + 1  # type: ignore[union-attr]
                    pos = _WS.match(text, pos).end()  # type: ignore[union-attr]
        _, end = decoder.raw_decode(text, pos)
    except (IndexError, ValueError):
        end = pos + 1
    return pos, end


def _span(text: str, file: str, path: Path) -> Span:
    start, end = _offset(text, path)
    line = text.count("\n", 0, start) + 1
    col = start - (text.rfind("\n", 0, start) + 1) + 1
    line_end = text.find("\n", start)
    stop = end if line_end < 0 or end <= line_end else line_end
    return Span(file, line, col, line, col + max(1, stop - start))


# ---------------------------------------------------------------- the shape
def shape_fingerprint() -> tuple[str, dict[str, str]]:
    """The IR's shape: (a digest of every type reachable from Style other than the registries'
    kinds, {kind: a digest of that kind's fields}), over field names, types and enumerations
    (ranges and docs are not shape). A registry kind's digest covers its own fields, so a new
    kind adds an entry and leaves the others (and the core) as they were."""
    core: list[str] = []
    kinds: dict[str, str] = {}
    seen: set[Any] = set()

    def describe(tp: Any) -> str:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            inner, *meta = typing.get_args(tp)
            extra = [f"enum{m.choices}" for m in meta if isinstance(m, Enum)]
            extra += [f"len{m}" for m in meta if isinstance(m, int) and not isinstance(m, bool)]
            return describe(inner) + "".join(f"[{e}]" for e in extra)
        if origin in (types.UnionType, typing.Union):
            return "|".join(sorted(describe(a) for a in typing.get_args(tp)))
        if origin is tuple:
            return "tuple[" + ",".join(describe(a) if a is not Ellipsis else "..."
                                       for a in typing.get_args(tp)) + "]"  # fmt: skip
        if tp in _REGISTRIES:
            if tp not in seen:
                seen.add(tp)
                for member in _REGISTRIES[tp]:
                    kinds[f"{tp.__name__.lower()}:{member.kind}"] = _digest([record(member)])
            return f"<{tp.__name__}>"
        if dataclasses.is_dataclass(tp):
            if tp not in seen:
                seen.add(tp)
                core.append(record(tp))
            return tp.__name__
        return getattr(tp, "__name__", repr(tp))

    def record(cls: type) -> str:
        hints = _hints(cls)
        fields = ",".join(f"{f.name}:{describe(hints[f.name])}" for f in dataclasses.fields(cls))
        return f"{cls.__name__}({getattr(cls, 'kind', '') or ''}){{{fields}}}"

    describe(Style)
    return _digest(core), dict(sorted(kinds.items()))


def _digest(lines: list[str]) -> str:
    return hashlib.sha256("\n".join(sorted(lines)).encode()).hexdigest()[:16]
