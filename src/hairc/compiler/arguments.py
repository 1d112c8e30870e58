"""Binding a call's arguments to parameters: the one binder of built-in functions (evaluate)
and constructors (check).

Rules, in the order they are checked:
- positional arguments come first (E0406); no name is given twice (E0404);
- at most `max_positional` arguments go by position, onto the leading parameters (E0405);
- a named argument names a parameter (E0402, with did-you-mean; each one reported);
- every required parameter is given (E0403: one diagnostic lists them all).
A call that breaks a rule is reported and binds nothing (None)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from .. import codes
from ..diagnostics import Diagnostics, Span, did_you_mean
from ..ir.spec import REQUIRED, Param
from .values import Value

Bound = dict[str, tuple[Value, Span]]


def split_arguments(
    callee: str, args: Sequence[tuple[str | None, Value, Span]], diags: Diagnostics
) -> tuple[list[tuple[Value, Span]], Bound] | None:
    """(positional, named) arguments of a call written as `args` ((name or None, value, span)
    in source order); None after reporting an out-of-order or repeated argument."""
    positional: list[tuple[Value, Span]] = []
    named: Bound = {}
    for key, value, span in args:
        if key is None:
            if named:
                diags.error(
                    codes.POSITIONAL_AFTER_NAMED,
                    f"positional argument after named ones in {callee}",
                    span,
                    "put positional arguments first",
                )
                return None
            positional.append((value, span))
        elif key in named:
            diags.error(codes.DUPLICATE_ARGUMENT, f"argument '{key}' given twice in {callee}", span)
            return None
        else:
            named[key] = (value, span)
    return positional, named


def bind_arguments(
    callee: str,
    positional: Sequence[tuple[Value, Span]],
    named: Mapping[str, tuple[Value, Span]],
    params: Sequence[Param],
    max_positional: int,
    span: Span,
    diags: Diagnostics,
) -> Bound | None:
    """The arguments by parameter name (defaults are not filled in); None after reporting."""
    names, required = _signature(params)
    if len(positional) <= max_positional and named.keys() <= names.keys():
        bound: Bound = dict(zip(names, positional, strict=False))  # the common case, fast
        if not bound.keys() & named.keys():
            bound.update(named)
            if all(r in bound for r in required):
                return bound
    return _bind_slowly(callee, positional, named, params, max_positional, span, diags)


_SIGNATURES: dict[int, tuple[Sequence[Param], dict[str, None], tuple[str, ...]]] = {}


def _signature(params: Sequence[Param]) -> tuple[dict[str, None], tuple[str, ...]]:
    """(parameter names in order, the required ones) of a parameter list, computed once per
    list (schemas and built-ins keep theirs for the whole run)."""
    found = _SIGNATURES.get(id(params))
    if found is None or found[0] is not params:
        names = dict.fromkeys(p.name for p in params)
        required = tuple(p.name for p in params if p.default is REQUIRED)
        found = _SIGNATURES[id(params)] = (params, names, required)
    return found[1], found[2]


def _bind_slowly(
    callee: str,
    positional: Sequence[tuple[Value, Span]],
    named: Mapping[str, tuple[Value, Span]],
    params: Sequence[Param],
    max_positional: int,
    span: Span,
    diags: Diagnostics,
) -> Bound | None:
    """The binding with every rule checked and reported (see the module doc)."""
    names = [p.name for p in params]
    if len(positional) > max_positional:
        extra = positional[max_positional][1]
        if max_positional == 0:
            diags.error(
                codes.TOO_MANY_POSITIONAL,
                f"{callee} takes only named arguments",
                extra,
                f"name it, e.g. {names[0]}: ... (arguments: {', '.join(names)})" if names else None,
            )
        else:
            diags.error(
                codes.TOO_MANY_POSITIONAL,
                f"{callee} takes at most {max_positional} positional argument"
                f"{'s' if max_positional > 1 else ''}, got {len(positional)}",
                extra,
                "name the others",
            )
        return None
    bound: Bound = dict(zip(names, positional, strict=False))
    failed = False
    for key, (value, vspan) in named.items():
        if key not in names:
            diags.error(
                codes.UNKNOWN_ARGUMENT,
                f"unknown argument '{key}' in {callee}",
                vspan,
                did_you_mean(key, names) or f"known: {', '.join(names) or 'none'}",
            )
            failed = True
        elif key in bound:
            message = f"argument '{key}' given twice in {callee}"
            diags.error(codes.DUPLICATE_ARGUMENT, message, vspan)
            failed = True
        else:
            bound[key] = (value, vspan)
    if failed:
        return None
    missing = [p.name for p in params if p.default is REQUIRED and p.name not in bound]
    if missing:
        diags.error(
            codes.MISSING_ARGUMENT,
            f"{callee} needs {', '.join(repr(m) for m in missing)}",
            span,
            "add " + ", ".join(f"`{m}: ...`" for m in missing),
        )
        return None
    return bound
