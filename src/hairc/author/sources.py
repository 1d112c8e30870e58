"""Where a style to compare comes from: a script, an IR file, or `git:REV:PATH`.

`git:REV:PATH` reads PATH as `git show REV:PATH` does (PATH from the top of the repository, or
from the current folder when it starts with `./` or `../`). The script is unpacked into a
temporary folder laid out as the repository is, with everything it needs from that revision:
the scripts it imports (relative to the importing script's folder, recursively) and the files
its strings name (meshes, sweeps, maps) where the revision has them; a file the revision lacks
but the working tree has is used from the working tree. Diagnostics name the files as
`git:REV:PATH`."""

from __future__ import annotations

import dataclasses
import os
import posixpath
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from .. import ir
from ..diagnostics import Diagnostic, SourceCache, Span, render_all

GIT = "git:"


class SourceError(Exception):
    """A side that cannot be read; `code` is the exit code (1: no such file or revision,
    2: a malformed argument, 3: git itself cannot run). The message is printed as is."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


@dataclass
class Loaded:
    """A compiled side: the style, the folder its relative paths are read from, and what to
    call it."""

    style: ir.Style
    root: str
    label: str
    inputs: list[str] = field(default_factory=list)  # the files it read


def load(
    spec: str,
    *,
    style: str | None = None,
    settings: list[str] | None = None,
    text: str | None = None,
    shown: str | None = None,
    workdir: str | None = None,
) -> Loaded:
    """Compile one side (a path, `stdlib:NAME`, NAME.ir.json or `git:REV:PATH`); `text` reads
    the script from there instead (named `spec`, its imports relative to spec's folder).
    Diagnostics go to stderr; SourceError when it has errors or cannot be read."""
    if spec.startswith(GIT) and text is None:
        if workdir is None:
            raise ValueError("git: sources need a workdir to unpack into")
        return _load_git(spec, style, settings, workdir)
    if spec.lower().endswith(".json") and text is None:
        return _load_ir(spec, style, settings)
    return _compile(spec, style, settings, text, shown or spec, {})


def _compile(
    target: str,
    style: str | None,
    settings: list[str] | None,
    text: str | None,
    label: str,
    rename: dict[str, str],
) -> Loaded:
    from ..compiler.pipeline import compile_target

    result = compile_target(target, style=style, settings=settings or [], text=text)
    if result.diagnostics:
        diags, sources = result.diagnostics, result.sources
        if rename:
            diags, sources = _renamed(diags, sources, rename)
        sys.stderr.write(render_all(diags, sources))
    if result.style is None:
        wrong_set = any(d.span.file.startswith("<--set") for d in result.diagnostics)
        raise SourceError("", 2 if wrong_set else 1)
    if target.startswith("stdlib:"):
        from ..compiler.resolve import stdlib_folder

        root = str(stdlib_folder())
    else:
        root = os.path.dirname(os.path.abspath(target))
    return Loaded(result.style, root, label, result.inputs)


def _load_ir(path: str, style: str | None, settings: list[str] | None) -> Loaded:
    from ..compiler.resolve import read_source
    from ..diagnostics import Diagnostics

    if style or settings:
        raise SourceError(
            f"hairc: error: {path} is compiled IR: --style and --set apply to scripts", 2
        )
    diags = Diagnostics()
    found = read_source(path, diags)
    if found is None:
        sys.stderr.write(render_all(diags.sorted(), SourceCache()))
        raise SourceError("", 1)
    shown, text = found
    try:
        style_ir = ir.from_json(text, shown)
    except ir.IRError as exc:
        sources = SourceCache()
        sources.add(shown, exc.text)
        sys.stderr.write(render_all([exc.diagnostic], sources))
        raise SourceError("", 1) from None
    # the IR's paths are the script's folder joined with what it wrote: relative to that
    source = style_ir.source
    root = (
        os.path.dirname(source) if os.path.isabs(source) else os.path.dirname(os.path.abspath(path))
    )
    return Loaded(style_ir, root, path, [path])


# ---------------------------------------------------------------- git:REV:PATH
def parse_git(spec: str) -> tuple[str, str]:
    """(REV, PATH) of `git:REV:PATH`; SourceError (exit 2) when malformed."""
    rev, sep, path = spec[len(GIT) :].partition(":")
    if not sep or not rev or not path:
        raise SourceError(
            f"hairc: error: {spec!r}: expected git:REV:PATH, as git:HEAD:style.hair", 2
        )
    return rev, path


def _git(args: list[str], cwd: str | None = None) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(["git", *args], cwd=cwd, capture_output=True, check=False)
    except OSError as exc:
        raise SourceError(f"hairc: error: cannot run git: {exc.strerror or exc}", 3) from None


def _git_text(args: list[str]) -> str:
    done = _git(args)
    if done.returncode != 0:
        message = done.stderr.decode("utf-8", "replace").strip().splitlines()
        raise SourceError(f"hairc: error: git {' '.join(args)}: {' '.join(message[:1])}", 1)
    return done.stdout.decode("utf-8", "replace").strip()


def repo_path(path: str) -> tuple[str, str]:
    """(the repository's top folder, PATH from it) as `git show REV:PATH` reads PATH."""
    top = _git_text(["rev-parse", "--show-toplevel"])
    if path.startswith(("./", "../")) or path in (".", ".."):
        prefix = _git_text(["rev-parse", "--show-prefix"])
        path = posixpath.normpath(posixpath.join(prefix, path))
    return top, path.lstrip("/")


def _blob(rev: str, path: str) -> bytes | None:
    done = _git(["cat-file", "blob", f"{rev}:{path}"])
    return done.stdout if done.returncode == 0 else None


def _load_git(spec: str, style: str | None, settings: list[str] | None, workdir: str) -> Loaded:
    rev, path = parse_git(spec)
    top, rel = repo_path(path)
    data = _blob(rev, rel)
    if data is None:
        done = _git(["cat-file", "-e", f"{rev}:{rel}"])
        why = done.stderr.decode("utf-8", "replace").strip().splitlines()[:1]
        raise SourceError(f"hairc: error: cannot read {spec}: {' '.join(why) or 'no such file'}", 1)
    root = tempfile.mkdtemp(prefix="rev-", dir=workdir)
    rename: dict[str, str] = {}
    _unpack(rev, rel, data, root, top, rename, depth=0)
    target = os.path.join(root, *rel.split("/"))
    loaded = _compile(target, style, settings, None, spec, rename)
    loaded.root = os.path.dirname(target)
    return loaded


MAX_UNPACKED = 256  # scripts and files unpacked from one revision (the compiler's import limit)


def _unpack(
    rev: str, rel: str, data: bytes, root: str, top: str, rename: dict[str, str], depth: int
) -> None:
    """Write `rel` (its bytes `data`) under `root`; for a script, fetch what it names."""
    out = os.path.join(root, *rel.split("/"))
    if out in rename or len(rename) >= MAX_UNPACKED:
        return
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "wb") as f:
        f.write(data)
    rename[out] = f"git:{rev}:{rel}"
    if not rel.endswith(".hair") or data.startswith(b"HAIR"):
        return
    from ..compiler import ast
    from ..compiler.parse import parse
    from ..diagnostics import Diagnostics

    try:
        module = parse(data.decode("utf-8"), rel, Diagnostics())
    except UnicodeDecodeError:
        return
    if module is None:
        return
    folder = posixpath.dirname(rel)
    for name in _named_files(module, ast):
        if name.startswith("stdlib:") or os.path.isabs(name):
            continue
        dep = posixpath.normpath(posixpath.join(folder, name))
        if dep.startswith("../"):
            continue
        blob = _blob(rev, dep)
        if blob is not None:
            _unpack(rev, dep, blob, root, top, rename, depth + 1)
        elif os.path.exists(os.path.join(top, dep)):  # not in the revision: the working tree's
            target = os.path.join(root, *dep.split("/"))
            if not os.path.exists(target):
                os.makedirs(os.path.dirname(target), exist_ok=True)
                shutil.copyfile(os.path.join(top, dep), target)


def _named_files(module: object, ast: object) -> list[str]:
    """Every string of the module (import targets and the files calls name)."""
    out: list[str] = []
    stack = [module]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import):  # type: ignore[attr-defined]
            out.append(node.target)
        elif isinstance(node, ast.String):  # type: ignore[attr-defined]
            out.append(node.value)
        elif dataclasses.is_dataclass(node):
            stack.extend(getattr(node, f.name) for f in dataclasses.fields(node))
        elif isinstance(node, tuple):
            stack.extend(node)
    return out


def _renamed(
    diags: list[Diagnostic], sources: SourceCache, rename: dict[str, str]
) -> tuple[list[Diagnostic], SourceCache]:
    """Diagnostics about unpacked files, named as `git:REV:PATH`."""
    by_abs = {os.path.normcase(k): v for k, v in rename.items()}

    def name(file: str) -> str:
        return by_abs.get(os.path.normcase(os.path.abspath(file)), file)

    def span(s: Span) -> Span:
        return dataclasses.replace(s, file=name(s.file))

    out = []
    renamed = SourceCache()
    for d in diags:
        for s in (d.span, *(n[0] for n in d.notes)):
            lines = sources._texts.get(s.file)  # noqa: SLF001 - copying the cache's texts
            if lines is not None:
                renamed._texts[name(s.file)] = lines  # noqa: SLF001
        notes = tuple((span(s), text) for s, text in d.notes)
        out.append(dataclasses.replace(d, span=span(d.span), notes=notes))
    return out, renamed


def cleanup(workdir: str) -> None:
    shutil.rmtree(workdir, ignore_errors=True)


def is_text_path(p: str) -> bool:
    return Path(p).suffix.lower() == ".hair"
