"""Built-in functions evaluated while a style is evaluated: arithmetic helpers, random draws,
rigid transforms, and the curliness presets of §4.1 (which expand into `offset(...)`).

Constructors (`point_charge(...)`, `render` blocks, ...) are not here: they stay objects and
`check` validates them against `schema.SCHEMAS`."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NoReturn

from .. import codes
from ..codes import Code
from ..diagnostics import Diagnostics, Span
from ..ir.presets import preset_waves
from ..ir.spec import REQUIRED, Param
from .arguments import bind_arguments, split_arguments
from .schema import SCHEMAS
from .values import ANGLE, LENGTH, SCALAR, Dim, Num, Obj, Transform, Value, Vec, type_name


class EvalError(Exception):
    """Aborts the evaluation of one expression; the diagnostic is already reported."""


@dataclass
class CallContext:
    diags: Diagnostics
    span: Span
    draw: Callable[[], float]  # a uniform draw in [0, 1) from the statement's stream
    gauss: Callable[[float, float], float]

    def fail(
        self, code: Code, message: str, span: Span | None = None, hint: str | None = None
    ) -> NoReturn:
        self.diags.error(code, message, span or self.span, hint)
        raise EvalError(message)


Args = list[tuple[str | None, Value, Span]]


@functools.cache
def _specs(params: tuple[tuple[str, object], ...]) -> tuple[Param, ...]:
    return tuple(Param(p, None, d) for p, d in params)


def _bind(ctx: CallContext, name: str, args: Args, params: list[tuple[str, object]]) -> dict:
    """The arguments by parameter name, defaults filled in (arguments.py has the rules);
    params: (name, default or REQUIRED)."""
    split = split_arguments(f"{name}()", args, ctx.diags)
    if split is None:
        raise EvalError(name)
    specs = _specs(tuple(params))
    bound = bind_arguments(f"{name}()", *split, specs, len(specs), ctx.span, ctx.diags)
    if bound is None:
        raise EvalError(name)
    for p, default in params:
        bound.setdefault(p, (default, ctx.span))
    return bound


def _num(ctx: CallContext, v: Value, span: Span, dim: Dim | None = None, what: str = "") -> Num:
    if not isinstance(v, Num):
        ctx.fail(codes.WRONG_TYPE, f"expected a number{what}, found {type_name(v)}", span)
    if dim is None or v.dim is dim:  # `is`: mostly the very Dim expected
        return v
    if v.dim != dim and not (v.value == 0 and v.dim == SCALAR):
        from .values import describe_dim

        ctx.fail(
            codes.WRONG_UNIT,
            f"expected {describe_dim(dim)}{what}, found {describe_dim(v.dim)}",
            span,
            _unit_hint(dim),
        )
    return v


def _unit_hint(dim: Dim) -> str | None:
    if dim == LENGTH:
        return "write a length with a unit: mm, cm or m (e.g. 2cm)"
    if dim == ANGLE:
        return "write an angle with a unit: deg or rad (e.g. 30deg)"
    return None


def _vec3(ctx: CallContext, v: Value, span: Span, dim: Dim) -> tuple[float, float, float]:
    if not isinstance(v, Vec) or len(v.items) != 3:
        ctx.fail(codes.WRONG_TYPE, f"expected a vector (x, y, z), found {type_name(v)}", span)
    return tuple(_num(ctx, x, x.span, dim).value for x in v.items)  # type: ignore[return-value]


def _same_dim(ctx: CallContext, name: str, values: list[tuple[Value, Span]]) -> list[Num]:
    nums = [_num(ctx, v, s) for v, s in values]
    for n in nums[1:]:
        if n.dim != nums[0].dim:
            ctx.fail(
                codes.MISMATCHED_UNITS,
                f"{name}() mixes {n.dim.describe()} with {nums[0].dim.describe()}",
                n.span,
            )
    return nums


# ---------------------------------------------------------------- numeric functions
def _minmax(fn):
    def impl(ctx: CallContext, args: Args) -> Value:
        name = fn.__name__
        if len(args) < 1:
            ctx.fail(codes.MISSING_ARGUMENT, f"{name}() needs at least one argument", ctx.span)
        for key, _, span in args:
            if key is not None:
                ctx.fail(codes.UNKNOWN_ARGUMENT, f"{name}() takes no named arguments", span)
        nums = _same_dim(ctx, name, [(v, s) for _, v, s in args])
        best = fn(nums, key=lambda n: n.value)
        return Num(best.value, best.dim, ctx.span, all(n.integral for n in nums))

    return impl


def _clamp(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "clamp", args, [("x", REQUIRED), ("lo", REQUIRED), ("hi", REQUIRED)])
    x, lo, hi = _same_dim(ctx, "clamp", [b["x"], b["lo"], b["hi"]])
    if lo.value > hi.value:
        ctx.fail(codes.VALUE_OUT_OF_RANGE, "clamp() needs lo <= hi", ctx.span)
    return Num(min(max(x.value, lo.value), hi.value), x.dim, ctx.span)


def _trig(fn, name):
    def impl(ctx: CallContext, args: Args) -> Value:
        b = _bind(ctx, name, args, [("x", REQUIRED)])
        x = _num(ctx, *b["x"])
        if x.dim not in (ANGLE, SCALAR):
            ctx.fail(codes.WRONG_UNIT, f"{name}() takes an angle, found {x.dim.describe()}", x.span)
        return Num(fn(x.value), SCALAR, ctx.span)

    return impl


def _sqrt(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "sqrt", args, [("x", REQUIRED)])
    x = _num(ctx, *b["x"])
    half = x.dim.half()
    if half is None:
        ctx.fail(codes.WRONG_UNIT, f"sqrt() of {x.dim.describe()} has no unit", x.span)
    if x.value < 0:
        ctx.fail(codes.OUT_OF_RANGE_RESULT, "sqrt() of a negative number", x.span)
    return Num(math.sqrt(x.value), half, ctx.span)


def _abs(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "abs", args, [("x", REQUIRED)])
    x = _num(ctx, *b["x"])
    return Num(abs(x.value), x.dim, ctx.span, x.integral)


def _norm(ctx: CallContext, args: Args) -> Value:
    """The length of a vector whose components are one kind of quantity (a plain 0 fits any):
    norm((3cm, 4cm, 0)) = 5cm."""
    b = _bind(ctx, "norm", args, [("v", REQUIRED)])
    v, span = b["v"]
    if not isinstance(v, Vec) or not v.items:
        ctx.fail(codes.WRONG_TYPE, f"norm() takes a vector, found {type_name(v)}", span)
    assert isinstance(v, Vec)
    nums = [_num(ctx, x, x.span) for x in v.items]
    dims = {n.dim for n in nums if not (n.value == 0 and n.dim == SCALAR)}
    if len(dims) > 1:
        ctx.fail(codes.MISMATCHED_UNITS, "norm() of a vector that mixes kinds of quantity", span)
    dim = dims.pop() if dims else SCALAR
    value = math.sqrt(sum(n.value * n.value for n in nums))
    if not math.isfinite(value):
        ctx.fail(codes.OUT_OF_RANGE_RESULT, "the result is too large to represent", span)
    return Num(value, dim, ctx.span)


def _floor(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "floor", args, [("x", REQUIRED)])
    x = _num(ctx, *b["x"], dim=SCALAR)
    return Num(float(math.floor(x.value)), SCALAR, ctx.span, True)


# ---------------------------------------------------------------- random draws
def _uniform(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "uniform", args, [("lo", REQUIRED), ("hi", REQUIRED)])
    lo, hi = _same_dim(ctx, "uniform", [b["lo"], b["hi"]])
    if hi.value < lo.value:
        ctx.fail(codes.VALUE_OUT_OF_RANGE, "uniform(lo, hi) needs lo <= hi", ctx.span)
    return Num(lo.value + (hi.value - lo.value) * ctx.draw(), lo.dim, ctx.span)


def _normal(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "normal", args, [("mean", REQUIRED), ("std", REQUIRED)])
    mean, std = _same_dim(ctx, "normal", [b["mean"], b["std"]])
    if std.value < 0:
        ctx.fail(codes.VALUE_OUT_OF_RANGE, "normal(mean, std) needs std >= 0", std.span)
    return Num(ctx.gauss(mean.value, std.value), mean.dim, ctx.span)


# ---------------------------------------------------------------- transforms
def mat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, b12, b13, b14, b15 = b
    out: list[float] = []
    for r in (0, 4, 8, 12):
        x, y, z, w = a[r], a[r + 1], a[r + 2], a[r + 3]
        out += (
            x * b0 + y * b4 + z * b8 + w * b12,
            x * b1 + y * b5 + z * b9 + w * b13,
            x * b2 + y * b6 + z * b10 + w * b14,
            x * b3 + y * b7 + z * b11 + w * b15,
        )
    return _snap(tuple(out))


def _snap(m: tuple[float, ...]) -> tuple[float, ...]:
    """Round away float dust (cos 90deg = 6e-17) so the IR prints the same on every machine."""
    return tuple([0.0 if -1e-12 < v < 1e-12 else v for v in m])


def _rotation(axis: tuple[float, float, float], angle: float) -> tuple[float, ...]:
    x, y, z = axis
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return _snap((
        t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0,
        t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0,
        t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0,
        0.0, 0.0, 0.0, 1.0,
    ))  # fmt: skip


def _unit(ctx: CallContext, v: tuple[float, float, float], span: Span, what: str):
    n = math.sqrt(sum(c * c for c in v))
    if n < 1e-12:
        ctx.fail(codes.VALUE_OUT_OF_RANGE, f"{what} must not be the zero vector", span)
    return (v[0] / n, v[1] / n, v[2] / n)


def _translate(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "translate", args, [("offset", REQUIRED)])
    x, y, z = _vec3(ctx, *b["offset"], dim=LENGTH)
    m = (1.0, 0.0, 0.0, x, 0.0, 1.0, 0.0, y, 0.0, 0.0, 1.0, z, 0.0, 0.0, 0.0, 1.0)
    return Transform(m, ctx.span)


def _rotate(ctx: CallContext, args: Args) -> Value:
    b = _bind(ctx, "rotate", args, [("axis", REQUIRED), ("angle", REQUIRED)])
    axis = _unit(ctx, _vec3(ctx, *b["axis"], dim=SCALAR), b["axis"][1], "the rotation axis")
    angle = _num(ctx, *b["angle"], dim=ANGLE).value
    return Transform(_rotation(axis, angle), ctx.span)


def _euler(ctx: CallContext, args: Args) -> Value:
    """Rotation about x, then y, then z (fixed axes): R = Rz Ry Rx."""
    b = _bind(ctx, "euler", args, [("x", 0.0), ("y", 0.0), ("z", 0.0)])
    angles = []
    for key in ("x", "y", "z"):
        v, span = b[key]
        angles.append(0.0 if isinstance(v, float) else _num(ctx, v, span, dim=ANGLE).value)
    m: tuple[float, ...] | None = None
    for axis, angle in zip(
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), angles, strict=True
    ):
        if angle != 0.0:
            r = _rotation(axis, angle)
            m = r if m is None else mat_mul(r, m)
    return Transform(m or _rotation((1.0, 0.0, 0.0), 0.0), ctx.span)


def _look_at(ctx: CallContext, args: Args) -> Value:
    """A frame at `position` whose local +z points at `target` and local +y towards `up`."""
    b = _bind(ctx, "look_at", args, [("position", REQUIRED), ("target", REQUIRED), ("up", None)])
    p = _vec3(ctx, *b["position"], dim=LENGTH)
    t = _vec3(ctx, *b["target"], dim=LENGTH)
    up_v, up_span = b["up"]
    up = (0.0, 1.0, 0.0) if up_v is None else _vec3(ctx, up_v, up_span, dim=SCALAR)
    gap = (t[0] - p[0], t[1] - p[1], t[2] - p[2])
    if not all(math.isfinite(g) for g in gap):
        ctx.fail(codes.OUT_OF_RANGE_RESULT, "look_at(): position and target are too far apart")
    z = _unit(ctx, gap, ctx.span, "target - position")
    x = (up[1] * z[2] - up[2] * z[1], up[2] * z[0] - up[0] * z[2], up[0] * z[1] - up[1] * z[0])
    if math.sqrt(sum(c * c for c in x)) < 1e-9:
        x = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
        x = (x[1] * z[2] - x[2] * z[1], x[2] * z[0] - x[0] * z[2], x[0] * z[1] - x[1] * z[0])
    x = _unit(ctx, x, ctx.span, "the frame's x axis")
    y = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
    m = (
        x[0], y[0], z[0], p[0],
        x[1], y[1], z[1], p[1],
        x[2], y[2], z[2], p[2],
        0.0, 0.0, 0.0, 1.0,
    )  # fmt: skip
    return Transform(m, ctx.span)


# ---------------------------------------------------------------- curliness presets (§4.1)
def _preset(name: str):
    def impl(ctx: CallContext, args: Args) -> Value:
        b = _bind(
            ctx,
            name,
            args,
            [("magnitude", REQUIRED), ("period", REQUIRED), ("phase", None), ("noise", None)],
        )
        mag = _num(ctx, *b["magnitude"], dim=LENGTH, what=" for the magnitude").value
        period = _num(ctx, *b["period"], dim=LENGTH, what=" for the period").value
        if period <= 0:
            ctx.fail(codes.VALUE_OUT_OF_RANGE, f"{name}() needs a period > 0", b["period"][1])
        ph_v, ph_span = b["phase"]
        phase = 0.0 if ph_v is None else _num(ctx, ph_v, ph_span, dim=ANGLE).value
        x, y = preset_waves(name, mag, period, phase)
        s = ctx.span
        offset = Obj(
            "offset",
            {"x": _wave_obj(x, s), "y": _wave_obj(y, s)},
            [],
            s,
            {"x": s, "y": s},
            preset=name,
        )
        noise_v, noise_span = b["noise"]
        if noise_v is not None:
            offset.args["noise"] = noise_v
            offset.arg_spans["noise"] = noise_span
        return offset

    return impl


def _wave_obj(params: dict[str, float], span: Span) -> Obj:
    from .schema import WAVE_PARAMS

    args: dict[str, Value] = {k: Num(v, WAVE_PARAMS[k], span) for k, v in params.items()}
    return Obj("wave", args, [], span, {k: span for k in args})


FUNCTIONS: dict[str, Callable[[CallContext, Args], Value]] = {
    "min": _minmax(min),
    "max": _minmax(max),
    "clamp": _clamp,
    "sin": _trig(math.sin, "sin"),
    "cos": _trig(math.cos, "cos"),
    "tan": _trig(math.tan, "tan"),
    "sqrt": _sqrt,
    "abs": _abs,
    "floor": _floor,
    "norm": _norm,
    "uniform": _uniform,
    "normal": _normal,
    "translate": _translate,
    "rotate": _rotate,
    "euler": _euler,
    "look_at": _look_at,
    "uniplanar": _preset("uniplanar"),
    "helix": _preset("helix"),
    "dished": _preset("dished"),
}


# ---------------------------------------------------------------- the common calls, fast
# A call with only positional arguments, the right number of them and of the right kinds (what
# a repeat body mostly makes): the same value as its FUNCTIONS entry, without binding the
# arguments by name; None for any other call, which the FUNCTIONS entry then evaluates (and
# reports). A random draw happens only once the call is known to be well formed.
Fast = Callable[[CallContext, list[Value]], Value | None]


def _fast_minmax(fn) -> Fast:
    def fast(ctx: CallContext, values: list[Value]) -> Value | None:
        if not values or not all(isinstance(v, Num) for v in values):
            return None
        nums: list[Num] = values  # type: ignore[assignment]
        dim = nums[0].dim
        if not all(n.dim == dim for n in nums):
            return None
        best = fn(nums, key=_value)
        return Num(best.value, best.dim, ctx.span, all(n.integral for n in nums))

    return fast


def _value(n: Num) -> float:
    return n.value


def _fast_trig(fn) -> Fast:
    def fast(ctx: CallContext, values: list[Value]) -> Value | None:
        if len(values) != 1:
            return None
        x = values[0]
        if not isinstance(x, Num):
            return None
        d = x.dim  # identity first: a dataclass's == is a Python call
        if d is not ANGLE and d is not SCALAR and d not in _TRIG:
            return None
        return Num(fn(x.value), SCALAR, ctx.span)

    return fast


_TRIG = (ANGLE, SCALAR)


def _fast_sqrt(ctx: CallContext, values: list[Value]) -> Value | None:
    if len(values) != 1 or not isinstance(x := values[0], Num) or x.value < 0:
        return None
    half = x.dim.half()
    return None if half is None else Num(math.sqrt(x.value), half, ctx.span)


def _fast_abs(ctx: CallContext, values: list[Value]) -> Value | None:
    if len(values) != 1 or not isinstance(x := values[0], Num):
        return None
    return Num(abs(x.value), x.dim, ctx.span, x.integral)


def _fast_uniform(ctx: CallContext, values: list[Value]) -> Value | None:
    if len(values) != 2:
        return None
    lo, hi = values
    if not (isinstance(lo, Num) and isinstance(hi, Num) and (hi.dim is lo.dim or hi.dim == lo.dim)):
        return None
    if hi.value < lo.value:
        return None
    return Num(lo.value + (hi.value - lo.value) * ctx.draw(), lo.dim, ctx.span)


def _fast_normal(ctx: CallContext, values: list[Value]) -> Value | None:
    if len(values) != 2:
        return None
    mean, std = values
    if not (
        isinstance(mean, Num)
        and isinstance(std, Num)
        and (std.dim is mean.dim or std.dim == mean.dim)
    ):
        return None
    if std.value < 0:
        return None
    return Num(ctx.gauss(mean.value, std.value), mean.dim, ctx.span)


FAST_FUNCTIONS: dict[str, Fast] = {
    "min": _fast_minmax(min),
    "max": _fast_minmax(max),
    "sin": _fast_trig(math.sin),
    "cos": _fast_trig(math.cos),
    "tan": _fast_trig(math.tan),
    "sqrt": _fast_sqrt,
    "abs": _fast_abs,
    "uniform": _fast_uniform,
    "normal": _fast_normal,
}

RANDOM_FUNCTIONS = frozenset({"uniform", "normal"})
CONSTRUCTORS = frozenset(k for k in SCHEMAS if k != "none")
CALLABLE_NAMES = frozenset(FUNCTIONS) | CONSTRUCTORS
