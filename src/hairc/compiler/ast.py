"""The AST: frozen dataclasses with source spans. No lark object ever appears here."""

from __future__ import annotations

from dataclasses import dataclass

from ..diagnostics import Span


# ---------------------------------------------------------------- expressions
@dataclass(frozen=True)
class Number:
    text: str  # as written, e.g. "2.5cm" (fmt keeps it)
    value: float  # the magnitude as written, before the unit
    unit: str  # "" when none
    span: Span


@dataclass(frozen=True)
class ColourLit:
    text: str  # "#rrggbb"
    span: Span


@dataclass(frozen=True)
class String:
    value: str
    text: str  # with quotes and escapes, as written
    span: Span


@dataclass(frozen=True)
class Name:
    parts: tuple[str, ...]
    span: Span

    @property
    def dotted(self) -> str:
        return ".".join(self.parts)


@dataclass(frozen=True)
class Arg:
    name: str | None
    value: Expr
    span: Span
    name_span: Span | None = None


@dataclass(frozen=True)
class Call:
    callee: Name
    args: tuple[Arg, ...]
    span: Span


@dataclass(frozen=True)
class Vector:
    items: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class ListExpr:
    items: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class BinOp:
    op: str  # + - * /
    left: Expr
    right: Expr
    span: Span


@dataclass(frozen=True)
class Unary:
    op: str  # - +
    operand: Expr
    span: Span


@dataclass(frozen=True)
class Paren:
    """Kept so that fmt prints the parentheses the user wrote."""

    inner: Expr
    span: Span


Expr = Number | ColourLit | String | Name | Call | Vector | ListExpr | BinOp | Unary | Paren


# ---------------------------------------------------------------- statements
@dataclass(frozen=True)
class Assign:
    path: tuple[str, ...]
    value: Expr
    span: Span
    path_span: Span


@dataclass(frozen=True)
class Block:
    path: tuple[str, ...]
    body: tuple[Stmt, ...]
    span: Span
    path_span: Span


@dataclass(frozen=True)
class RegionDecl:
    name: str
    body: tuple[Stmt, ...]
    span: Span
    name_span: Span


@dataclass(frozen=True)
class FieldDecl:
    name: str
    value: Expr
    span: Span
    name_span: Span


@dataclass(frozen=True)
class Repeat:
    count: Expr
    var: str | None
    body: tuple[Stmt, ...]
    span: Span


@dataclass(frozen=True)
class Let:
    name: str
    value: Expr
    span: Span
    name_span: Span


@dataclass(frozen=True)
class Use:
    """`use NAME(args) as ALIAS`: a component's statements, applied here."""

    component: Name
    args: tuple[Arg, ...]
    alias: str | None
    span: Span
    alias_span: Span | None = None

    @property
    def prefix(self) -> str:
        """What the component's fields and regions are named under: the alias, else the
        component's own name."""
        return self.alias or self.component.parts[-1]


Stmt = Assign | Block | RegionDecl | FieldDecl | Repeat | Let | Use


# ---------------------------------------------------------------- top level
@dataclass(frozen=True)
class Import:
    target: str  # "stdlib:NAME" or a relative path
    alias: str | None
    span: Span


@dataclass(frozen=True)
class StyleDecl:
    name: str
    extends: Name | None
    body: tuple[Stmt, ...]
    span: Span
    name_span: Span


@dataclass(frozen=True)
class Param:
    """One parameter of a component: `name: type = default` (type and default optional, not
    both absent)."""

    name: str
    type: str | None
    default: Expr | None
    span: Span
    type_span: Span | None = None


@dataclass(frozen=True)
class ComponentDecl:
    name: str
    params: tuple[Param, ...]
    body: tuple[Stmt, ...]
    span: Span
    name_span: Span


Item = Import | Let | StyleDecl | ComponentDecl


@dataclass(frozen=True)
class Comment:
    text: str
    span: Span


@dataclass(frozen=True)
class Module:
    file: str
    items: tuple[Item, ...]
    comments: tuple[Comment, ...]
