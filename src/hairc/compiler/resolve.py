"""Stage 2, resolve: load a file and everything it imports; bind names.

Rules:
- `import "x.hair"` is relative to the importing file's folder; `import "stdlib:NAME"` is a style
  of the standard library. The alias defaults to the file's stem.
- An import cycle is an error (E0203) naming the chain; at most MAX_IMPORTS modules load.
- Within a module, `let`, `style` and import aliases share one namespace (duplicates: E0204).
- `extends` must name a style: `NAME` in this module or `alias.NAME` of an import (E0205).
- A call must name a built-in function or constructor (E0401, with did-you-mean).
- A dotted name `alias.member` must name a `let` of that module (E0201); `head.NAME` names a
  landmark of the reference head (`ir.landmarks`), unless a module is imported as `head`.
- `use NAME(...)` names a component of this module, `use alias.NAME(...)` one of an import; a
  bare NAME that this module does not define is looked up in the standard library's components
  (`stdlib:components`, loaded only then); none of them: E0213.
Bare names that are no binding stay symbols (enumeration choices); `check` validates them."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .. import codes
from ..diagnostics import Diagnostics, SourceCache, Span, did_you_mean
from ..files import input_problem
from ..ir.landmarks import REFERENCE, REFERENCE_CENTROID
from . import ast
from .parse import parse
from .values import PARAMETER_TYPES

MAX_IMPORTS = 256
# `head.NAME` in an expression: a landmark of the reference head, or its scalp centroid
LANDMARK_POINTS = {**REFERENCE, "centroid": REFERENCE_CENTROID}
MAX_SOURCE_BYTES = 4 * 1024 * 1024


@dataclass(eq=False)
class ModuleInfo:
    name: str  # as shown in diagnostics
    folder: Path | None  # for relative imports and file arguments
    module: ast.Module
    imports: dict[str, ModuleInfo] = field(default_factory=dict)
    lets: dict[str, ast.Let] = field(default_factory=dict)
    styles: dict[str, ast.StyleDecl] = field(default_factory=dict)
    components: dict[str, ast.ComponentDecl] = field(default_factory=dict)
    prelude: ModuleInfo | None = None  # the stdlib's components, when a `use` needs them


COMPONENTS = "stdlib:components"  # the standard library's components (a module, no style)


def stdlib_names() -> list[str]:
    """The standard library's styles (`stdlib:components` is a module of components, not a
    style, and is not among them)."""
    folder = resources.files("hairc.stdlib_styles")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".hair"))


def stdlib_text(name: str) -> str | None:
    package = "hairc.stdlib_components" if name == "components" else "hairc.stdlib_styles"
    leaf = "components.hair" if name == "components" else f"{name}.hair"
    f = resources.files(package).joinpath(leaf)
    return f.read_text(encoding="utf-8") if f.is_file() else None


def stdlib_folder() -> Path:
    return Path(__file__).resolve().parent.parent / "stdlib_styles"


def components_folder() -> Path:
    return Path(__file__).resolve().parent.parent / "stdlib_components"


def read_source(
    target: str, diags: Diagnostics, span: Span | None = None, shown: str | None = None
) -> tuple[str, str] | None:
    """(the name diagnostics show, the text) of a script: a file, or `stdlib:NAME`; None with
    the diagnostic reported when it cannot be read (E0202, E0208, E0209). `span` is the import
    that names it, if any; `shown` the name to show (default: the path as given)."""
    if target.startswith("stdlib:"):
        name = target[len("stdlib:") :]
        text = stdlib_text(name) if name.replace("_", "").isalnum() else None
        if text is None:
            diags.error(
                codes.UNKNOWN_STDLIB_STYLE,
                f"no style '{name}' in the standard library",
                span or Span.point(target, 1, 1),
                did_you_mean(name, stdlib_names()) or "`hairc styles` lists the standard library",
            )
            return None
        return target, text
    shown = shown or target
    where = span or Span.point(shown, 1, 1)
    hint = "paths in `import` are relative to the importing file" if span else "check the name"
    problem = input_problem(target, limit=2**62)
    if problem is not None:
        diags.error(codes.UNREADABLE_SCRIPT, f"cannot read '{shown}': it {problem}", where, hint)
        return None
    if _starts_with(target, b"HAIR"):
        diags.error(
            codes.UNREADABLE_SCRIPT,
            f"cannot read '{shown}': it is a cyHair strand file (it starts with HAIR), "
            "not a script",
            where,
            "scripts are UTF-8 text; cyHair files are what `hairc build -o x.hair` writes",
        )
        return None
    size = os.stat(target).st_size
    if size > MAX_SOURCE_BYTES:
        diags.error(
            codes.SCRIPT_TOO_LARGE,
            f"'{shown}' is {size} bytes; scripts are limited to {MAX_SOURCE_BYTES} bytes",
            where,
            "split it into modules and import them",
        )
        return None
    try:
        with open(target, "rb") as f:
            data = f.read(MAX_SOURCE_BYTES + 1)
        text = data.decode("utf-8")
    except OSError as exc:
        reason = exc.strerror or str(exc)
        diags.error(codes.UNREADABLE_SCRIPT, f"cannot read '{shown}': {reason}", where, hint)
        return None
    except UnicodeDecodeError:
        reason, hint = "it is not UTF-8 text", "a script is a text file in UTF-8"
        diags.error(codes.UNREADABLE_SCRIPT, f"cannot read '{shown}': {reason}", where, hint)
        return None
    return shown, text


def _starts_with(path: str, magic: bytes) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(magic)) == magic
    except OSError:
        return False


class Loader:
    """Loads modules once each, detects cycles, and keeps every source text for diagnostics."""

    def __init__(self, diags: Diagnostics, sources: SourceCache):
        self.diags = diags
        self.sources = sources
        self._by_key: dict[str, ModuleInfo | None] = {}
        self._loading: list[str] = []

    # ------------------------------------------------------------ entry points
    def files(self) -> list[str]:
        """The absolute paths of every script file loaded (the target and its imports)."""
        return [key[len("file:") :] for key in self._by_key if key.startswith("file:")]

    def load_text(self, text: str, name: str, folder: Path | None) -> ModuleInfo | None:
        key = f"text:{name}"
        return self._load(key, name, folder, text)

    def load_target(self, target: str, span: Span | None, base: Path | None) -> ModuleInfo | None:
        """A command-line FILE argument or an import target."""
        if target.startswith("stdlib:"):
            found = read_source(target, self.diags, span)
            if found is None:
                return None
            name, text = found
            folder = components_folder() if target == COMPONENTS else stdlib_folder()
            return self._load(name, name, folder, text)
        path = (base / target) if base is not None and not os.path.isabs(target) else Path(target)
        shown = _display_path(path)
        key = f"file:{os.path.normcase(os.path.abspath(path))}"
        if key in self._by_key or key in self._loading:
            return self._load(key, shown, path.parent, None, span)
        found = read_source(str(path), self.diags, span, shown)
        if found is None:
            return None
        return self._load(key, shown, path.parent, found[1], span)

    # ------------------------------------------------------------ internals
    def _load(
        self,
        key: str,
        name: str,
        folder: Path | None,
        text: str | None,
        span: Span | None = None,
    ) -> ModuleInfo | None:
        if key in self._loading:
            chain = self._loading[self._loading.index(key) :] + [key]
            shown = " -> ".join(_key_name(k) for k in chain)
            self.diags.error(
                codes.IMPORT_CYCLE,
                f"import cycle: {shown}",
                span or Span.point(name, 1, 1),
                "move what both files need into a third file that neither imports",
            )
            return None
        if key in self._by_key:
            return self._by_key[key]
        if len(self._by_key) + len(self._loading) >= MAX_IMPORTS:
            self.diags.error(
                codes.IMPORT_LIMIT,
                f"more than {MAX_IMPORTS} modules imported (the import limit)",
                span or Span.point(name, 1, 1),
                "a style needs few modules; look for an import that pulls in too much",
            )
            return None
        assert text is not None
        self.sources.add(name, text)
        module = parse(text, name, self.diags)
        if module is None:
            self._by_key[key] = None
            return None
        info = ModuleInfo(name, folder, module)
        self._loading.append(key)
        try:
            self._bind(info)
        finally:
            self._loading.pop()
        self._by_key[key] = info
        _check_references(info, self.diags)
        return info

    def _bind(self, info: ModuleInfo) -> None:
        seen: dict[str, Span] = {}

        def declare(name: str, span: Span) -> bool:
            if name in seen:
                self.diags.error(
                    codes.DEFINED_TWICE,
                    f"'{name}' is defined twice in this file",
                    span,
                    "rename one of them",
                    notes=[(seen[name], "first defined here")],
                )
                return False
            seen[name] = span
            return True

        for item in info.module.items:
            if isinstance(item, ast.Import):
                alias = item.alias or _default_alias(item.target)
                target = self.load_target(item.target, item.span, info.folder)
                if declare(alias, item.span) and target is not None:
                    info.imports[alias] = target
            elif isinstance(item, ast.Let):
                if declare(item.name, item.name_span):
                    info.lets[item.name] = item
            elif isinstance(item, ast.StyleDecl) and declare(item.name, item.name_span):
                info.styles[item.name] = item
            elif isinstance(item, ast.ComponentDecl) and declare(item.name, item.name_span):
                info.components[item.name] = item
        needs_prelude = any(
            len(u.component.parts) == 1 and u.component.parts[0] not in info.components
            for u in _uses(info.module)
        )
        if needs_prelude and info.name != COMPONENTS:
            info.prelude = self.load_target(COMPONENTS, None, None)


def _default_alias(target: str) -> str:
    stem = target[len("stdlib:") :] if target.startswith("stdlib:") else Path(target).stem
    return "".join(c if c.isalnum() or c == "_" else "_" for c in stem) or "module"


def _display_path(path: Path) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return rel if not rel.startswith("..") else str(path)


def _key_name(key: str) -> str:
    kind, _, rest = key.partition(":")
    if kind == "file":
        return _display_path(Path(rest))
    return rest if kind == "text" else key


def _uses(module: ast.Module) -> list[ast.Use]:
    """Every `use` statement of the module, in styles and components, at any depth."""
    out: list[ast.Use] = []
    stack: list[ast.Stmt] = []
    for item in module.items:
        if isinstance(item, (ast.StyleDecl, ast.ComponentDecl)):
            stack.extend(item.body)
    while stack:
        s = stack.pop()
        if isinstance(s, ast.Use):
            out.append(s)
        elif isinstance(s, (ast.Block, ast.RegionDecl, ast.Repeat)):
            stack.extend(s.body)
    return out


def find_component(info: ModuleInfo, ref: ast.Name) -> tuple[ModuleInfo, ast.ComponentDecl] | None:
    """The component `ref` names: this module's, an import's (`alias.NAME`), or the standard
    library's (a bare NAME this module does not define)."""
    if len(ref.parts) == 1:
        decl = info.components.get(ref.parts[0])
        if decl is not None:
            return info, decl
        if info.prelude is not None and ref.parts[0] in info.prelude.components:
            return info.prelude, info.prelude.components[ref.parts[0]]
        return None
    if len(ref.parts) == 2 and ref.parts[0] in info.imports:
        mod = info.imports[ref.parts[0]]
        decl = mod.components.get(ref.parts[1])
        return (mod, decl) if decl else None
    return None


def component_candidates(info: ModuleInfo) -> list[str]:
    """The components a `use` in `info` may name (for did-you-mean)."""
    out = list(info.components)
    out += [f"{a}.{c}" for a, m in info.imports.items() for c in m.components]
    if info.prelude is not None:
        out += [c for c in info.prelude.components if c not in info.components]
    return out


def find_style(info: ModuleInfo, ref: ast.Name) -> tuple[ModuleInfo, ast.StyleDecl] | None:
    if len(ref.parts) == 1:
        decl = info.styles.get(ref.parts[0])
        return (info, decl) if decl else None
    if len(ref.parts) == 2 and ref.parts[0] in info.imports:
        mod = info.imports[ref.parts[0]]
        decl = mod.styles.get(ref.parts[1])
        return (mod, decl) if decl else None
    return None


def _check_references(info: ModuleInfo, diags: Diagnostics) -> None:
    """Static name checks: extends targets, callees, alias members."""
    from .builtins import CALLABLE_NAMES

    def visit_expr(e: ast.Expr) -> None:
        if isinstance(e, ast.Call):
            name = e.callee.dotted
            if name not in CALLABLE_NAMES:
                diags.error(
                    codes.UNKNOWN_FUNCTION,
                    f"unknown function '{name}'",
                    e.callee.span,
                    did_you_mean(name, CALLABLE_NAMES),
                )
            for a in e.args:
                visit_expr(a.value)
        elif isinstance(e, ast.Name) and len(e.parts) > 1:
            head, member = e.parts[0], e.parts[1]
            if head == "head" and head not in info.imports:
                if len(e.parts) != 2 or member not in LANDMARK_POINTS:
                    diags.error(
                        codes.UNKNOWN_NAME,
                        f"'{e.dotted}': the head has no landmark '{'.'.join(e.parts[1:])}'",
                        e.span,
                        did_you_mean(member, LANDMARK_POINTS)
                        or "landmarks: " + ", ".join(LANDMARK_POINTS),
                    )
            elif head in info.imports:
                mod = info.imports[head]
                if len(e.parts) != 2 or member not in mod.lets:
                    kind = "a style, not a value" if member in mod.styles else "not defined there"
                    diags.error(
                        codes.UNKNOWN_NAME,
                        f"'{e.dotted}': '{member}' of module '{head}' is {kind}",
                        e.span,
                        did_you_mean(member, mod.lets)
                        or f"{head} defines: " + (", ".join(sorted(mod.lets)) or "no lets"),
                    )
            else:
                diags.error(
                    codes.UNKNOWN_NAME,
                    f"unknown module '{head}' in '{e.dotted}'",
                    e.span,
                    did_you_mean(head, info.imports) or "import the module first",
                )
        elif isinstance(e, (ast.Vector, ast.ListExpr)):
            for x in e.items:
                visit_expr(x)
        elif isinstance(e, ast.BinOp):
            visit_expr(e.left)
            visit_expr(e.right)
        elif isinstance(e, (ast.Unary,)):
            visit_expr(e.operand)
        elif isinstance(e, ast.Paren):
            visit_expr(e.inner)

    def visit_body(body: tuple[ast.Stmt, ...]) -> None:
        for s in body:
            if isinstance(s, (ast.Assign, ast.FieldDecl, ast.Let)):
                visit_expr(s.value)
            elif isinstance(s, ast.Use):
                for a in s.args:
                    visit_expr(a.value)
                if find_component(info, s.component) is None:
                    names = component_candidates(info)
                    diags.error(
                        codes.UNKNOWN_COMPONENT,
                        f"no component '{s.component.dotted}' in scope",
                        s.component.span,
                        did_you_mean(s.component.dotted, names)
                        or "`hairc components` lists the standard library's components",
                    )
            elif isinstance(s, ast.Repeat):
                visit_expr(s.count)
                visit_body(s.body)
            elif isinstance(s, (ast.Block, ast.RegionDecl)):
                visit_body(s.body)

    for item in info.module.items:
        if isinstance(item, ast.Let):
            visit_expr(item.value)
        elif isinstance(item, ast.ComponentDecl):
            seen: set[str] = set()
            for p in item.params:
                if p.default is not None:
                    visit_expr(p.default)
                if p.name in seen:
                    diags.error(codes.DEFINED_TWICE, f"parameter '{p.name}' is declared twice",
                                p.span, "rename one of them")  # fmt: skip
                seen.add(p.name)
                if p.type is not None and p.type not in PARAMETER_TYPES:
                    diags.error(
                        codes.UNKNOWN_TYPE,
                        f"parameter '{p.name}' of {item.name}() has the unknown type '{p.type}'",
                        p.type_span or p.span,
                        did_you_mean(p.type, PARAMETER_TYPES)
                        or "types: " + ", ".join(PARAMETER_TYPES),
                    )
                if p.type is None and p.default is None:
                    diags.error(
                        codes.UNKNOWN_TYPE,
                        f"parameter '{p.name}' of {item.name}() has neither a type nor a default",
                        p.span,
                        f"e.g. {p.name}: length, or {p.name} = 10cm",
                    )
            visit_body(item.body)
        elif isinstance(item, ast.StyleDecl):
            if item.extends is not None and find_style(info, item.extends) is None:
                candidates = list(info.styles) + [
                    f"{a}.{s}" for a, m in info.imports.items() for s in m.styles
                ]
                diags.error(
                    codes.EXTENDS_NON_STYLE,
                    f"'{item.name}' extends '{item.extends.dotted}', which is no style in scope",
                    item.extends.span,
                    did_you_mean(item.extends.dotted, candidates)
                    or "import the file that defines it, then write `extends alias.NAME`",
                )
            visit_body(item.body)
