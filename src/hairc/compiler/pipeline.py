"""The compiler, in order: parse -> resolve -> evaluate -> check -> lower.

parse     (parse.py)     text -> AST, syntax errors E01xx
resolve   (resolve.py)   imports, cycles, names, extends targets      E02xx, E0401
evaluate  (evaluate.py)  expressions with unit algebra, random draws,
                         extends and --set overrides -> settings tree  E03xx, E04xx
check     (check.py)     the tree against the schemas                 E03xx-E05xx
lower     (lower.py)     the checked tree -> ir.Style                  E05xx
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from .. import codes, ir
from ..diagnostics import Diagnostic, Diagnostics, SourceCache, Span
from . import ast
from .check import Context, check_style
from .evaluate import Evaluator, Override, use_notes
from .lower import Lowerer
from .parse import parse
from .resolve import Loader, ModuleInfo

_PATH = re.compile(r"[A-Za-z_][A-Za-z_0-9]*(\.([A-Za-z_][A-Za-z_0-9]*|\d+))*")


@dataclass(frozen=True)
class FileRef:
    """A file a script names: its role ("mesh" or "sweep"), absolute path and the span of the
    string that names it (for diagnostics about its contents)."""

    role: str
    path: str
    span: Span


@dataclass
class CompileResult:
    styles: list[ir.Style] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    sources: SourceCache = field(default_factory=SourceCache)
    scripts: list[str] = field(default_factory=list)  # every script file read (absolute)
    files: list[FileRef] = field(default_factory=list)  # the meshes and sweeps they name

    @property
    def inputs(self) -> list[str]:
        """Every file the compiled styles read: scripts, imports, meshes, sweeps."""
        return [*self.scripts, *(f.path for f in self.files)]

    @property
    def ok(self) -> bool:
        return not any(d.severity == "error" for d in self.diagnostics)

    @property
    def style(self) -> ir.Style | None:
        return self.styles[-1] if self.styles and self.ok else None


def parse_overrides(
    settings: list[str], diags: Diagnostics, sources: SourceCache
) -> list[Override]:
    """`--set path=value` arguments -> overrides; each is shown as the file '--set N'."""
    out = []
    for n, text in enumerate(settings, start=1):
        name = f"<--set {n}>"
        sources.add(name, text)
        path_text, eq, value_text = text.partition("=")
        path_text = path_text.strip()
        if not eq or not _PATH.fullmatch(path_text) or not value_text.strip():
            diags.error(
                codes.MALFORMED_SET,
                f"--set expects PATH=VALUE, found '{text}'",
                Span(name, 1, 1, 1, len(text) + 1),
                "e.g. --set render.camera=front or --set fields.gravity.strength=2",
            )
            continue
        offset = text.index("=") + 1
        pad = " " * (offset - len("let v="))
        module = parse(f"let v={pad}{value_text}", name, diags) if offset >= 6 else None
        if module is None and offset < 6:
            module = parse(f"let v={value_text}", name, diags)
        if module is None:
            continue
        if len(module.items) != 1 or not isinstance(module.items[0], ast.Let):
            diags.error(
                codes.MALFORMED_SET,
                f"--set value '{value_text}' is not one expression",
                Span.point(name, 1, 1),
            )
            continue
        span = Span(name, 1, 1, 1, len(path_text) + 1)
        out.append(Override(tuple(path_text.split(".")), module.items[0].value, span))
    return out


def compile_target(
    target: str,
    *,
    style: str | None = None,
    settings: list[str] | None = None,
    text: str | None = None,
    all_styles: bool = False,
) -> CompileResult:
    """Compile `target` (a path or stdlib:NAME; `text` instead of reading it). With
    `all_styles`, every style of the file is compiled (hairc check); otherwise `style`, or the
    file's last style."""
    result = CompileResult()
    diags = Diagnostics()
    loader = Loader(diags, result.sources)
    if text is not None:
        info = loader.load_text(text, target, Path(target).resolve().parent)
    else:
        info = loader.load_target(target, None, None)
    overrides = parse_overrides(settings or [], diags, result.sources)
    if info is not None:
        decls = _pick_styles(info, style, all_styles, diags)
        folders = _folders(loader)
        for decl in decls:
            compiled = _compile_style(info, decl, overrides, diags, folders, target, result)
            if compiled is not None:
                result.styles.append(compiled)
    result.scripts = loader.files()
    result.diagnostics = diags.sorted()
    return result


def _pick_styles(
    info: ModuleInfo, name: str | None, all_styles: bool, diags: Diagnostics
) -> list[ast.StyleDecl]:
    from ..diagnostics import did_you_mean

    styles = [i for i in info.module.items if isinstance(i, ast.StyleDecl)]
    if name is not None:
        if name not in info.styles:
            diags.error(
                codes.NO_SUCH_STYLE,
                f"no style '{name}' in {info.name}",
                Span.point(info.name, 1, 1),
                did_you_mean(name, info.styles) or f"styles here: {', '.join(info.styles)}",
            )
            return []
        return [info.styles[name]]
    if not styles:
        if not diags.has_errors and not all_styles:  # `check`: a file of lets is a module
            diags.error(
                codes.NO_SUCH_STYLE,
                f"{info.name} declares no style",
                Span.point(info.name, 1, 1),
                "add `style NAME { ... }` (a file of only lets is a module to import)",
            )
        return []
    return styles if all_styles else [styles[-1]]


def _folders(loader: Loader) -> dict[str, Path | None]:
    return {
        info.name: info.folder
        for info in loader._by_key.values()  # noqa: SLF001 - the loader's own cache
        if info is not None
    }


def _compile_style(
    info: ModuleInfo,
    decl: ast.StyleDecl,
    overrides: list[Override],
    diags: Diagnostics,
    folders: dict[str, Path | None],
    source: str,
    result: CompileResult,
) -> ir.Style | None:
    before = len(diags.items)
    evaluator = Evaluator(diags)
    tree, seed = evaluator.evaluate_style(info, decl, overrides)
    names = set(info.lets) | set(info.imports)
    try:
        checked = check_style(tree, Context(diags, names))
        if checked is None or len(diags.items) > before:
            return None
        lowerer = Lowerer(diags, folders, source)
        style = lowerer.style(decl.name, checked, seed)
        result.files.extend(FileRef(role, path, span) for role, path, span in lowerer.files)
        return style
    finally:
        use_notes(diags, before, evaluator.expansions)
