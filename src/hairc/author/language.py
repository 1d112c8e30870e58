"""What the language server knows about a `.hair` buffer, with no protocol in it: its
diagnostics (those of `hairc check`), hover documentation, completions and definitions.

Everything is read from the registries the compiler and the docs read: the schemas of the
constructors and settings blocks (`compiler.schema`, the primitives and falloffs among them),
the error codes (`codes`), the head's landmarks (`ir.landmarks`) and the components (the
standard library's and the buffer's own). Types and defaults are written as the docs' tables
write them (`reference`).

Positions here are 0-based (line, character) with characters counted as Python counts them;
the server converts to and from the client's UTF-16 units (`utf16_col`, `python_col`)."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from .. import codes
from ..compiler import ast
from ..diagnostics import Diagnostic, Diagnostics, SourceCache, Span

KEYWORDS_TOP = ("import", "let", "style", "component")
KEYWORDS_BODY = ("field", "region", "use", "repeat", "let")
FUNCTION_DOCS = {
    "min": "min(a, b, ...): the smallest (same dimension)",
    "max": "max(a, b, ...): the largest (same dimension)",
    "clamp": "clamp(x, lo, hi): x limited to lo..hi",
    "sin": "sin(angle)",
    "cos": "cos(angle)",
    "tan": "tan(angle)",
    "sqrt": "sqrt(x): the square root (of an area: a length)",
    "abs": "abs(x)",
    "floor": "floor(x): the whole number at or below x",
    "norm": "norm(vector): its length",
    "uniform": "uniform(lo, hi): a random draw from the style's seed (the IR holds the value)",
    "normal": "normal(mean, std): a random draw from the style's seed (the IR holds the value)",
    "translate": "translate((x, y, z)): a transform that moves by the vector",
    "rotate": "rotate(axis: v, angle: a): a transform turning about the axis",
    "euler": "euler(x: a, y: b, z: c): turns about x, then y, then z",
    "look_at": "look_at(position: p, target: q, up: v): a transform whose +z points at q",
    "uniplanar": "uniplanar(magnitude:, period:, phase:): a curl preset, waves in one plane (§4)",
    "helix": "helix(magnitude:, period:, phase:): a curl preset, a helix (§4)",
    "dished": "dished(magnitude:, period:, phase:): a curl preset, dished waves (§4)",
}


# ---------------------------------------------------------------- positions
def _units(ch: str, encoding: str) -> int:
    if encoding == "utf-8":
        return len(ch.encode("utf-8"))
    if encoding == "utf-32":
        return 1
    return 2 if ord(ch) > 0xFFFF else 1


def utf16_col(line: str, col: int, encoding: str = "utf-16") -> int:
    """The client's column (UTF-16 code units unless the client chose another encoding) of
    Python column `col` (0-based) of `line`."""
    return sum(_units(ch, encoding) for ch in line[:col])


def python_col(line: str, units: int, encoding: str = "utf-16") -> int:
    """The Python column of the client's column `units` of `line`."""
    count = 0
    for i, ch in enumerate(line):
        if count >= units:
            return i
        count += _units(ch, encoding)
    return len(line)


def offset_of(text: str, line: int, col: int) -> int:
    lines = text.split("\n")
    if line >= len(lines):
        return len(text)
    return sum(len(x) + 1 for x in lines[:line]) + min(col, len(lines[line]))


def span_range(span: Span) -> tuple[int, int, int, int]:
    """A 1-based, end-exclusive span as 0-based (line, col, end_line, end_col)."""
    return span.line - 1, span.col - 1, span.end_line - 1, span.end_col - 1


# ---------------------------------------------------------------- diagnostics
@dataclass(frozen=True)
class Found:
    """A diagnostic, where it is (0-based, Python columns) and in which file (absolute path,
    or stdlib:NAME)."""

    diagnostic: Diagnostic
    file: str
    range: tuple[int, int, int, int]


def diagnostics(text: str, path: str) -> list[Found]:
    """The diagnostics `hairc check PATH` reports for the buffer `text` (every style
    compiled; imports read relative to PATH's folder)."""
    from ..compiler.pipeline import compile_target

    result = compile_target(path, text=text, all_styles=True)
    return [Found(d, _file_of(d.span.file), span_range(d.span)) for d in result.diagnostics]


def _file_of(shown: str) -> str:
    if shown.startswith(("stdlib:", "<")):
        return shown
    return os.path.abspath(shown)


# ---------------------------------------------------------------- the buffer around a position
@dataclass
class Context:
    """What encloses a position: the settings block path (`["render"]`, `["region"]`,
    `[]` at a style's top, None outside any style or component), the innermost call's callee
    and the text of the argument being written, and the statement's text so far."""

    block: list[str] | None
    callee: str | None
    arg_text: str
    line_text: str
    in_comment: bool = False


def context_at(text: str, offset: int) -> Context:
    stack: list[dict] = []  # {"kind": "{" | "(" | "[", "head": ..., "sep": offset}
    i, n = 0, min(offset, len(text))
    in_comment = False
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            if j == -1 or j >= n:
                in_comment = True
                break
            i = j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            if j == -1 or j + 2 > n:
                in_comment = True
                break
            i = j + 2
            continue
        if c == '"':
            j = i + 1
            while j < n and text[j] not in '"\n':
                j += 2 if text[j] == "\\" else 1
            if j >= n:
                in_comment = True  # inside a string: nothing to offer
                break
            i = j + 1
            continue
        if c == "{":
            line_start = max(text.rfind("\n", 0, i), text.rfind("{", 0, i), text.rfind("}", 0, i))
            stack.append({"kind": "{", "head": text[line_start + 1 : i].strip(), "sep": i})
        elif c == "(":
            m = re.search(r"([A-Za-z_][\w.]*)\s*$", text[max(0, i - 80) : i])
            stack.append({"kind": "(", "head": m.group(1) if m else None, "sep": i})
        elif c == "[":
            stack.append({"kind": "[", "head": None, "sep": i})
        elif c in "})]":
            if stack:
                stack.pop()
        elif c == "," and stack:
            stack[-1]["sep"] = i
        i += 1
    block = _block_path([s["head"] for s in stack if s["kind"] == "{"])
    callee, arg_text = None, ""
    if stack and stack[-1]["kind"] == "(":
        callee = stack[-1]["head"]
        arg_text = text[stack[-1]["sep"] + 1 : n]
    line_start = max(text.rfind("\n", 0, n), text.rfind("{", 0, n), text.rfind("}", 0, n))
    return Context(block, callee, arg_text, text[line_start + 1 : n], in_comment)


def _block_path(heads: list[str]) -> list[str] | None:
    if not heads:
        return None
    path: list[str] = []
    for h in heads:
        words = h.split()
        if not words:
            continue
        if words[0] in ("style", "component"):
            path = []
        elif words[0] == "region":
            path = ["region"]
        elif words[0] == "repeat":
            continue
        else:
            path = path + words[0].split(".")
    return path


def word_at(text: str, offset: int) -> tuple[str, int, int] | None:
    """The dotted name under `offset`: (name, start, end) offsets, or None."""
    pattern = re.compile(r"[A-Za-z_][A-Za-z_0-9]*(?:\.[A-Za-z_0-9]+)*")
    line_start = text.rfind("\n", 0, offset) + 1
    line_end = text.find("\n", offset)
    line_end = len(text) if line_end == -1 else line_end
    for m in pattern.finditer(text, line_start, line_end):
        if m.start() <= offset <= m.end():
            return m.group(0), m.start(), m.end()
    return None


def _part_at(name: str, start: int, offset: int) -> int:
    """Which part of a dotted name `offset` is in."""
    return name[: max(0, offset - start)].count(".")


# ---------------------------------------------------------------- the schemas
def _schemas():
    from ..compiler import schema

    return schema


def setting_schema(block: list[str] | None):
    """The schema of the settings written in `block` (None: not in a style)."""
    schema = _schemas()
    if block is None:
        return None
    current = schema.STYLE
    for part in block:
        if part == "region":
            current = schema.REGION
        elif part in schema.BLOCKS:
            current = schema.BLOCKS[part]
        else:
            return None
    return current


def _param_line(p) -> str:
    from ..reference import _default, _type  # the docs' tables' wording

    doc = f" — {p.doc}" if p.doc else ""
    return f"- `{p.name}`: {_type(p)}, default {_default(p)}{doc}"


def _param_doc(p, owner: str) -> str:
    from ..reference import _default, _type

    out = [f"**{owner}.{p.name}**: {_type(p)}", "", f"default: {_default(p)}"]
    if p.doc:
        out += ["", p.doc]
    return "\n".join(out)


def _schema_doc(s) -> str:
    from ..ir import FALLOFFS, PRIMITIVES

    family = "primitive" if s.kind in PRIMITIVES else "falloff" if s.kind in FALLOFFS else None
    title = f"**{s.kind}**" + (f" ({family})" if family else "")
    lines = [title, ""]
    if s.doc:
        lines += [s.doc, ""]
    lines += [_param_line(p) for p in s.params] or ["no parameters"]
    return "\n".join(lines)


def _code_doc(code: str) -> str | None:
    c = codes.CODES.get(code)
    if c is None:
        return None
    return f"**{c}: {c.title}**\n\n{c.explanation}"


# ---------------------------------------------------------------- modules of the buffer
def load_module(text: str, path: str):
    """The buffer's module with its imports bound (resolve's ModuleInfo), or None when it
    does not parse."""
    from ..compiler.resolve import Loader

    loader = Loader(Diagnostics(), SourceCache())
    return loader.load_text(text, path, Path(path).resolve().parent)


def module_path(info) -> str:
    """The file a loaded module was read from."""
    from ..compiler.resolve import components_folder, stdlib_folder

    if info.name == "stdlib:components":
        return str(components_folder() / "components.hair")
    if info.name.startswith("stdlib:"):
        return str(stdlib_folder() / f"{info.name[len('stdlib:') :]}.hair")
    return os.path.abspath(info.name)


def _component(info, parts: list[str]):
    from ..compiler.resolve import find_component

    return find_component(info, ast.Name(tuple(parts), Span("", 1, 1, 1, 1)))


def _component_doc(found) -> str:
    from ..compiler.fmt import param_text

    mod, decl = found
    summary = _comment_before(mod, decl)
    sig = f"{decl.name}({', '.join(param_text(p) for p in decl.params)})"
    return f"**component** `{sig}`" + (f"\n\n{summary}" if summary else "")


def _comment_before(mod, decl) -> str:
    comments = {c.span.line: c.text for c in mod.module.comments if c.span.col == 1}
    first, lines = decl.span.line, []
    while first - 1 in comments:
        first -= 1
        lines.insert(0, comments[first].removeprefix("//").strip())
    return " ".join(lines)


# ---------------------------------------------------------------- hover
_CODE = re.compile(r"\bE\d{4}\b")


def hover(
    text: str, path: str, line: int, col: int, found: list[Found] | None = None
) -> tuple[str, tuple[int, int, int, int] | None] | None:
    """Markdown documentation of what is at (line, col), and the range it is about."""
    offset = offset_of(text, line, col)
    here = [
        f for f in (found or []) if f.file == os.path.abspath(path) and _inside(f.range, line, col)
    ]
    code_docs = [d for d in (_code_doc(f.diagnostic.code) for f in here) if d]
    line_start = text.rfind("\n", 0, offset) + 1
    line_end = text.find("\n", offset)
    end = len(text) if line_end < 0 else line_end
    for m in _CODE.finditer(text, line_start, end):
        if m.start() <= offset <= m.end() and _code_doc(m.group(0)):
            return _code_doc(m.group(0)) or "", _range_of(text, m.start(), m.end())
    word = word_at(text, offset)
    doc = None
    where = None
    if word is not None:
        name, start, end = word
        doc = _hover_word(text, path, name, start, end, offset)
        where = _range_of(text, start, end)
    if code_docs:
        doc = "\n\n---\n\n".join(([doc] if doc else []) + code_docs)
    return (doc, where) if doc else None


def _inside(r: tuple[int, int, int, int], line: int, col: int) -> bool:
    return (r[0], r[1]) <= (line, col) <= (r[2], r[3])


def _range_of(text: str, start: int, end: int) -> tuple[int, int, int, int]:
    line = text.count("\n", 0, start)
    col = start - (text.rfind("\n", 0, start) + 1)
    end_line = text.count("\n", 0, end)
    end_col = end - (text.rfind("\n", 0, end) + 1)
    return line, col, end_line, end_col


def _hover_word(text: str, path: str, name: str, start: int, end: int, offset: int) -> str | None:
    from ..compiler.builtins import FUNCTIONS
    from ..ir.landmarks import LANDMARKS

    schema = _schemas()
    ctx = context_at(text, start)
    after = text[end : end + 40].lstrip()
    before = text[max(0, start - 40) : start]
    parts = name.split(".")
    if parts[0] == "head" and len(parts) == 2 and parts[1] in LANDMARKS:
        azimuth, polar, what = LANDMARKS[parts[1]]
        place = f"map place {azimuth:g}deg, {polar:g}deg"
        return f"**head.{parts[1]}**: a landmark of the reference head, {what} ({place})"
    if re.search(r"\buse\s+$", before):
        info = load_module(text, path)
        found = _component(info, parts) if info else None
        return _component_doc(found) if found else None
    if after.startswith("(") and len(parts) == 1:
        if name in schema.SCHEMAS:
            return _schema_doc(schema.SCHEMAS[name])
        if name in FUNCTIONS:
            return f"**{name}** (function)\n\n{FUNCTION_DOCS.get(name, '')}"
    if ctx.callee and after.startswith(":") and len(parts) == 1:
        return _arg_doc(text, path, ctx.callee, name)
    at_statement = ctx.block is not None and not ctx.callee and not ctx.line_text.strip()
    if at_statement and after.startswith(("=", "{")):
        return _setting_doc(ctx.block + parts)
    info = load_module(text, path)
    if info is not None:
        return _name_doc(info, parts, _part_at(name, start, offset))
    return None


def _arg_doc(text: str, path: str, callee: str, arg: str) -> str | None:
    schema = _schemas()
    if callee in schema.SCHEMAS:
        p = schema.SCHEMAS[callee].by_name.get(arg)
        return _param_doc(p, callee) if p else None
    info = load_module(text, path)
    found = _component(info, callee.split(".")) if info else None
    if found:
        from ..compiler.fmt import param_text

        for p in found[1].params:
            if p.name == arg:
                return f"**{callee}.{arg}**: `{param_text(p)}` (a parameter of the component)"
    return None


def _setting_doc(path: list[str]) -> str | None:
    schema = _schemas()
    *blocks, name = path
    owner = setting_schema(blocks)
    if owner is not None and name in owner.by_name:
        label = ".".join(blocks) or "style"
        return _param_doc(owner.by_name[name], label)
    if owner is not None and name in schema.BLOCKS:
        s = schema.BLOCKS[name]
        return f"**{name}** {{ ... }}: {s.doc}\n\n" + "\n".join(_param_line(p) for p in s.params)
    if name in schema.WAVE_PARAMS and len(blocks) >= 1:
        wave = schema.SCHEMAS["wave"]
        return _param_doc(wave.by_name[name], ".".join(blocks))
    return None


def _name_doc(info, parts: list[str], part: int) -> str | None:
    from ..compiler.fmt import expr_text

    if len(parts) >= 2 and parts[0] in info.imports:
        mod = info.imports[parts[0]]
        if part == 0:
            return f"**import** `{mod.name}` as `{parts[0]}`"
        member = parts[1]
        if member in mod.lets:
            return f"`let {member} = {expr_text(mod.lets[member].value)}` (in {mod.name})"
        if member in mod.styles:
            return f"**style** `{member}` (in {mod.name})"
        if member in mod.components:
            return _component_doc((mod, mod.components[member]))
        return None
    name = parts[0]
    if name in info.lets:
        return f"`let {name} = {expr_text(info.lets[name].value)}`"
    if name in info.styles:
        return f"**style** `{name}`"
    if name in info.components:
        return _component_doc((info, info.components[name]))
    if name in info.imports:
        return f"**import** `{info.imports[name].name}` as `{name}`"
    return None


# ---------------------------------------------------------------- completion
@dataclass(frozen=True)
class Item:
    label: str
    kind: str  # "setting", "parameter", "constructor", "function", "keyword", "let",
    # "component", "module", "landmark", "value"
    detail: str = ""
    insert: str | None = None


def complete(text: str, path: str, line: int, col: int) -> list[Item]:
    """What may be written at (line, col)."""
    from ..compiler.builtins import FUNCTIONS
    from ..ir.landmarks import LANDMARKS

    schema = _schemas()
    offset = offset_of(text, line, col)
    ctx = context_at(text, offset)
    if ctx.in_comment:
        return []
    prefix = ctx.line_text
    info = None

    def module():
        nonlocal info
        if info is None:
            info = load_module(text, path) or False
        return info or None

    m = re.search(r"([A-Za-z_]\w*)\.(\w*)$", prefix)
    if m and not re.search(r"\d\.\w*$", prefix):
        alias = m.group(1)
        if alias == "head":
            return [Item(n, "landmark", what) for n, (_, _, what) in LANDMARKS.items()] + [
                Item("centroid", "landmark", "the scalp centroid")
            ]
        mod = module()
        if mod is not None and alias in mod.imports:
            target = mod.imports[alias]
            items = [Item(n, "let", f"let in {target.name}") for n in target.lets]
            items += [
                Item(n, "component", f"component in {target.name}") for n in target.components
            ]
            items += [Item(n, "style", f"style in {target.name}") for n in target.styles]
            return items
    if re.search(r"\buse\s+\w*$", prefix):
        mod = module()
        out = []
        if mod is not None:
            out += [Item(n, "component", "component") for n in mod.components]
            out += [
                Item(a, "module", f"import {m.name}")
                for a, m in mod.imports.items()
                if m.components
            ]
            if mod.prelude is not None:
                out += [Item(n, "component", "standard library") for n in mod.prelude.components]
        if not out or all(i.detail != "standard library" for i in out):
            from ..compiler.components import stdlib_components

            out += [Item(c.name, "component", c.summary[:80]) for c in stdlib_components()]
        return out
    if ctx.callee is not None and re.fullmatch(r"\s*\w*", ctx.arg_text):
        params = _callee_params(ctx.callee, module)
        items = [Item(name, "parameter", detail, f"{name}: ") for name, detail in params]
        return items + _values(ctx, module())
    if ctx.callee is None and re.fullmatch(r"\s*[\w.]*", prefix):
        if ctx.block is None:
            return [Item(k, "keyword") for k in KEYWORDS_TOP]
        owner = setting_schema(ctx.block)
        items = []
        if owner is not None:
            from ..reference import _type

            items = [
                Item(p.name, "setting", _type(p))
                for p in owner.params
                if p.type not in ("regions", "fields")  # declared by `region`, `field`
            ]
        if ctx.block == [] or ctx.block == ["region"]:
            items += [Item(k, "keyword") for k in KEYWORDS_BODY]
        return items
    out = _values(ctx, module())
    out += [Item(k, "constructor", s.doc[:80]) for k, s in schema.SCHEMAS.items() if k != "none"]
    out += [Item(k, "function", FUNCTION_DOCS.get(k, "")) for k in FUNCTIONS]
    out += [Item("head", "module", "the reference head's landmarks: head.crown, ...")]
    return out


def _callee_params(callee: str, module) -> list[tuple[str, str]]:
    schema = _schemas()
    if callee in schema.SCHEMAS:
        from ..reference import _type

        return [(p.name, _type(p)) for p in schema.SCHEMAS[callee].params]
    mod = module()
    found = _component(mod, callee.split(".")) if mod is not None else None
    if found:
        from ..compiler.fmt import param_text

        return [(p.name, param_text(p)) for p in found[1].params]
    return []


def _values(ctx: Context, info) -> list[Item]:
    """The module's names usable in an expression, and the current setting's choices."""
    out: list[Item] = []
    if info is not None:
        out += [Item(n, "let", "let") for n in info.lets]
        out += [Item(a, "module", f"import {m.name}") for a, m in info.imports.items()]
    m = re.match(r"\s*([\w.]+)\s*=", ctx.line_text)
    if m and ctx.block is not None:
        *blocks, name = ctx.block + m.group(1).split(".")
        owner = setting_schema(blocks)
        p = owner.by_name.get(name) if owner is not None else None
        if p is not None:
            out += [Item(c, "value", f"a choice of {name}") for c in _choices(p.type)]
    return out + [Item("true", "value"), Item("false", "value"), Item("none", "value")]


def _choices(t) -> list[str]:
    from ..ir.spec import Enum, ObjT, OneOf, Optional

    if isinstance(t, Enum):
        return list(t.choices)
    if isinstance(t, ObjT):
        return list(t.kinds)
    if isinstance(t, OneOf):
        return [c for o in t.options for c in _choices(o)]
    if isinstance(t, Optional):
        return _choices(t.inner)
    return []


# ---------------------------------------------------------------- definition
def definition(text: str, path: str, line: int, col: int) -> tuple[str, Span] | None:
    """(the file, the span) that what is at (line, col) names: an import's file, a let, a
    style, a component (the buffer's, an import's or the standard library's)."""
    offset = offset_of(text, line, col)
    info = load_module(text, path)
    if info is None:
        return None
    line_text = text.split("\n")[line] if line < len(text.split("\n")) else ""
    m = re.match(r'\s*import\s+"([^"]*)"', line_text)
    if m:
        alias = None
        for item in info.module.items:
            if isinstance(item, ast.Import) and item.span.line == line + 1:
                from ..compiler.resolve import _default_alias

                alias = item.alias or _default_alias(item.target)
        if alias in info.imports:
            return module_path(info.imports[alias]), Span("", 1, 1, 1, 1)
        return None
    word = word_at(text, offset)
    if word is None:
        return None
    name, start, _ = word
    parts = name.split(".")
    part = _part_at(name, start, offset)
    before = text[max(0, start - 40) : start]
    if re.search(r"\buse\s+$", before):
        found = _component(info, parts)
        if found:
            return module_path(found[0]), found[1].name_span
        return None
    if len(parts) >= 2 and parts[0] in info.imports:
        mod = info.imports[parts[0]]
        if part == 0:
            return module_path(mod), Span("", 1, 1, 1, 1)
        return _member(mod, parts[1])
    local = _local_binding(info.module, parts[0], line + 1, col + 1)
    if local is not None:
        return path, local
    hit = _member(info, parts[0])
    if hit is not None:
        return path, hit[1]
    if parts[0] in info.imports:
        return module_path(info.imports[parts[0]]), Span("", 1, 1, 1, 1)
    return None


def _local_binding(module: ast.Module, name: str, line: int, col: int) -> Span | None:
    """The span of the nearest binding of `name` in the style or component around (line,
    col) (1-based): a `let` written before it in an enclosing body, a `repeat` variable, a
    component's parameter."""

    def contains(span: Span) -> bool:
        return (span.line, span.col) <= (line, col) <= (span.end_line, span.end_col)

    def search(body: tuple) -> Span | None:
        found = None
        for stmt in body:
            if isinstance(stmt, ast.Let) and stmt.name == name and stmt.span.line <= line:
                found = stmt.name_span
            inner = getattr(stmt, "body", None)
            if inner is not None and contains(stmt.span):
                if isinstance(stmt, ast.Repeat) and stmt.var == name:
                    found = stmt.span
                deeper = search(inner)
                found = deeper or found
        return found

    for item in module.items:
        if isinstance(item, ast.StyleDecl | ast.ComponentDecl) and contains(item.span):
            hit = search(item.body)
            if hit is None and isinstance(item, ast.ComponentDecl):
                hit = next((p.span for p in item.params if p.name == name), None)
            return hit
    return None


def _member(mod, name: str) -> tuple[str, Span] | None:
    for table in (mod.lets, mod.styles, mod.components):
        if name in table:
            return module_path(mod), table[name].name_span
    return None


# ---------------------------------------------------------------- formatting
def format_text(text: str, path: str) -> str | None:
    """`hairc fmt`'s text of the buffer; None when it does not parse."""
    from ..compiler.fmt import format_source

    out, _ = format_source(text, path)
    return out
