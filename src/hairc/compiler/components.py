"""The standard library's components, as `hairc components` and the docs list them.

The components themselves are `.hair` source (`stdlib_components/components.hair`); a `use`
expands them in `evaluate`. This module only reads their declarations: each one's name, its
parameters (as written), the comment line before it (its summary) and its source text."""

from __future__ import annotations

from dataclasses import dataclass

from ..diagnostics import Diagnostics
from . import ast
from .fmt import param_text
from .parse import parse
from .resolve import COMPONENTS, stdlib_text


@dataclass(frozen=True)
class ComponentInfo:
    name: str
    params: tuple[str, ...]  # `name: type = default`, as written
    summary: str  # the comment before the declaration (its lines joined)
    source: str  # the declaration's text, with its comment

    @property
    def signature(self) -> str:
        return f"{self.name}({', '.join(self.params)})"


def stdlib_components() -> list[ComponentInfo]:
    """Every component of `stdlib:components`, in the file's order."""
    text = stdlib_text(COMPONENTS.removeprefix("stdlib:"))
    assert text is not None, "the standard library's components are missing"
    diags = Diagnostics()
    module = parse(text, COMPONENTS, diags)
    assert module is not None, diags.items
    lines = text.splitlines()
    comments = {c.span.line: c.text for c in module.comments if c.span.col == 1}
    out = []
    for item in module.items:
        if not isinstance(item, ast.ComponentDecl):
            continue
        first = item.span.line
        summary: list[str] = []
        while first - 1 in comments:
            first -= 1
            summary.insert(0, comments[first].removeprefix("//").strip())
        params = tuple(param_text(p) for p in item.params)
        source = "\n".join(lines[first - 1 : item.span.end_line])
        out.append(ComponentInfo(item.name, params, " ".join(summary), source))
    return out
