"""`hairc fmt`: canonical formatting from the AST, keeping every comment.

Rules: 4-space indentation; one statement per line; `name = value`, `name {` ... `}`;
spaces around binary operators and after commas and colons; at most one blank line where the
source had any; a call, list or vector that does not fit in 100 columns is broken one item per
line with a trailing comma. Literals keep the text the user wrote, so formatting never
changes a value (the tests check that the IR is unchanged and that fmt is idempotent).
Comments stay before the statement they preceded, or at the end of its line."""

from __future__ import annotations

from ..diagnostics import Diagnostics
from . import ast
from .parse import parse

WIDTH = 100
INDENT = "    "


def format_source(text: str, file: str = "<input>") -> tuple[str | None, Diagnostics]:
    diags = Diagnostics()
    module = parse(text, file, diags)
    if module is None:
        return None, diags
    return _Formatter(module).run(), diags


# ---------------------------------------------------------------- expressions
_PREC = {"+": 1, "-": 1, "*": 2, "/": 2}


def expr_text(e: ast.Expr) -> str:
    if isinstance(e, ast.Number):
        return e.text
    if isinstance(e, ast.ColourLit):
        return e.text.lower()
    if isinstance(e, ast.String):
        return e.text
    if isinstance(e, ast.Name):
        return e.dotted
    if isinstance(e, ast.Paren):
        return f"({expr_text(e.inner)})"
    if isinstance(e, ast.Unary):
        return e.op + expr_text(e.operand)
    if isinstance(e, ast.BinOp):
        return f"{expr_text(e.left)} {e.op} {expr_text(e.right)}"
    if isinstance(e, ast.Vector):
        inner = ", ".join(expr_text(x) for x in e.items)
        return f"({inner},)" if len(e.items) == 1 else f"({inner})"
    if isinstance(e, ast.ListExpr):
        return "[" + ", ".join(expr_text(x) for x in e.items) + "]"
    if isinstance(e, ast.Call):
        return f"{e.callee.dotted}(" + ", ".join(_arg_text(a) for a in e.args) + ")"
    raise AssertionError(e)


def _arg_text(a: ast.Arg) -> str:
    return f"{a.name}: {expr_text(a.value)}" if a.name else expr_text(a.value)


def _expr_lines(e: ast.Expr, prefix: str, indent: str, suffix: str = "") -> list[str]:
    """`prefix` + the expression + `suffix`, broken over lines when too wide."""
    one = prefix + expr_text(e) + suffix
    if len(indent) + len(one) <= WIDTH:
        return [indent + one]
    if isinstance(e, ast.Call) and e.args:
        opener, items, closer = f"{e.callee.dotted}(", list(e.args), ")"
    elif isinstance(e, ast.ListExpr) and e.items:
        opener, items, closer = "[", list(e.items), "]"
    elif isinstance(e, ast.Vector) and len(e.items) > 1:
        opener, items, closer = "(", list(e.items), ")"
    else:
        return [indent + one]
    lines = [indent + prefix + opener]
    inner = indent + INDENT
    for item in items:
        if isinstance(item, ast.Arg):
            head = f"{item.name}: " if item.name else ""
            lines.extend(_expr_lines(item.value, head, inner, ","))
        else:
            lines.extend(_expr_lines(item, "", inner, ","))
    lines.append(indent + closer + suffix)
    return lines


# ---------------------------------------------------------------- statements and comments
class _Formatter:
    def __init__(self, module: ast.Module):
        self.module = module
        self.comments = sorted(module.comments, key=lambda c: (c.span.line, c.span.col))
        self.next = 0
        self.out: list[str] = []

    # comments ---------------------------------------------------------
    def _take_before(self, line: int, col: int = 1) -> list[ast.Comment]:
        taken = []
        while self.next < len(self.comments):
            c = self.comments[self.next]
            if (c.span.line, c.span.col) < (line, col):
                taken.append(c)
                self.next += 1
            else:
                break
        return taken

    def _take_trailing(self, line: int) -> str:
        if self.next < len(self.comments):
            c = self.comments[self.next]
            if c.span.line == line and "\n" not in c.text:
                self.next += 1
                return "  " + c.text
        return ""

    def _emit_comments(self, comments: list[ast.Comment], indent: str, prev_end: int) -> int:
        for c in comments:
            if prev_end and c.span.line - prev_end > 1 and self.out and self.out[-1].strip():
                self.out.append("")
            for i, line in enumerate(c.text.split("\n")):
                self.out.append((indent if i == 0 else "") + line.rstrip())
            prev_end = c.span.end_line
        return prev_end

    # the module ---------------------------------------------------------
    def run(self) -> str:
        prev_end = 0
        prev_kind = None
        for item in self.module.items:
            lead = self._take_before(item.span.line)
            kind = type(item)
            first_line = lead[0].span.line if lead else item.span.line
            blocks = (ast.StyleDecl, ast.ComponentDecl)
            if self.out and (
                kind in blocks
                or prev_kind in blocks
                or kind is not prev_kind
                or first_line - prev_end > 1
            ):
                self.out.append("")
            prev_end = self._emit_comments(lead, "", 0)
            if isinstance(item, ast.Import):
                alias = f" as {item.alias}" if item.alias else ""
                text = f"import {_quote(item.target)}{alias}"
                self.out.append(text + self._take_trailing(item.span.end_line))
            elif isinstance(item, ast.Let):
                self._simple(f"let {item.name} = ", item.value, item.span, "")
            elif isinstance(item, ast.ComponentDecl):
                params = ", ".join(param_text(p) for p in item.params)
                header = f"component {item.name}({params})"
                if len(header) + 2 > WIDTH:  # one parameter a line, with a trailing comma
                    inner = "".join(f"\n{INDENT}{param_text(p)}," for p in item.params)
                    header = f"component {item.name}({inner}\n)"
                self._block(header, item.body, item.span, "")
            else:
                extends = f" extends {item.extends.dotted}" if item.extends else ""
                self._block(f"style {item.name}{extends}", item.body, item.span, "")
            prev_end = item.span.end_line
            prev_kind = kind
        rest = self._take_before(10**9)
        if rest:
            if self.out:
                self.out.append("")
            self._emit_comments(rest, "", 0)
        while self.out and not self.out[-1].strip():
            self.out.pop()
        return "\n".join(self.out) + "\n" if self.out else ""

    def _simple(self, prefix: str, value: ast.Expr, span, indent: str) -> None:
        inner = self._take_before(span.end_line, span.end_col)
        self._emit_comments(inner, indent, 0)
        lines = _expr_lines(value, prefix, indent)
        lines[-1] += self._take_trailing(span.end_line)
        self.out.extend(lines)

    def _block(self, header: str, body: tuple[ast.Stmt, ...], span, indent: str) -> None:
        header_line = span.line
        trailing = (
            self._take_trailing(header_line) if not body or body[0].span.line > header_line else ""
        )
        if not body:
            inner = self._take_before(span.end_line, span.end_col)
            if not inner:
                self.out.append(
                    f"{indent}{header} {{}}" + trailing + self._take_trailing(span.end_line)
                )
                return
            self.out.append(f"{indent}{header} {{" + trailing)
            self._emit_comments(inner, indent + INDENT, 0)
            self.out.append(f"{indent}}}" + self._take_trailing(span.end_line))
            return
        self.out.append(f"{indent}{header} {{" + trailing)
        self._body(body, indent + INDENT, header_line)
        rest = self._take_before(span.end_line, span.end_col - 1)
        self._emit_comments(rest, indent + INDENT, body[-1].span.end_line)
        self.out.append(f"{indent}}}" + self._take_trailing(span.end_line))

    def _body(self, body: tuple[ast.Stmt, ...], indent: str, prev_end: int) -> None:
        first = True
        for stmt in body:
            lead = self._take_before(stmt.span.line, stmt.span.col)
            first_line = lead[0].span.line if lead else stmt.span.line
            if not first and first_line - prev_end > 1:
                self.out.append("")
            self._emit_comments(lead, indent, 0)
            self._stmt(stmt, indent)
            prev_end = stmt.span.end_line
            first = False

    def _stmt(self, s: ast.Stmt, indent: str) -> None:
        if isinstance(s, ast.Assign):
            self._simple(".".join(s.path) + " = ", s.value, s.span, indent)
        elif isinstance(s, ast.Let):
            self._simple(f"let {s.name} = ", s.value, s.span, indent)
        elif isinstance(s, ast.FieldDecl):
            self._simple(f"field {s.name} = ", s.value, s.span, indent)
        elif isinstance(s, ast.Block):
            self._block(".".join(s.path), s.body, s.span, indent)
        elif isinstance(s, ast.RegionDecl):
            self._block(f"region {s.name}", s.body, s.span, indent)
        elif isinstance(s, ast.Repeat):
            var = f" as {s.var}" if s.var else ""
            self._block(f"repeat {expr_text(s.count)}{var}", s.body, s.span, indent)
        elif isinstance(s, ast.Use):
            inner = self._take_before(s.span.end_line, s.span.end_col)
            self._emit_comments(inner, indent, 0)
            call = ast.Call(s.component, s.args, s.span)
            alias = f" as {s.alias}" if s.alias else ""
            lines = _expr_lines(call, "use ", indent, alias)
            lines[-1] += self._take_trailing(s.span.end_line)
            self.out.extend(lines)


def param_text(p: ast.Param) -> str:
    """A component parameter as written canonically: `name: type = default`."""
    kind = f": {p.type}" if p.type else ""
    default = f" = {expr_text(p.default)}" if p.default is not None else ""
    return p.name + kind + default


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
