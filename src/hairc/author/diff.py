"""`hairc diff OLD NEW`: what changed in the groom, in IR terms (`irdiff`), not in the text.

Either side is a script, `stdlib:NAME`, a compiled NAME.ir.json or `git:REV:PATH`
(`sources`). `--image out.png` grows both at preview settings and writes them side by side
with their difference. `--git-external` takes the seven arguments git gives a diff driver
(`diff.hair.command`), so `git diff` shows `.hair` files this way (README: "Styles under
version control").

Exit codes: 0 done (whether or not the grooms differ; `--exit-code`: 1 when they do), 1 a
side has errors or cannot be read, 2 a bad command line, 3 git cannot run or the picture
cannot be written."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

from hairc.cli import EXIT_IO, EXIT_OK, EXIT_SCRIPT, EXIT_USAGE  # the exit codes of every command

PREVIEW_HAIRS = 3000  # the preview's settings (issue 13): few hairs, a small square picture
PREVIEW_SIZE = 384
MAX_LINES = 200  # changes printed; the rest are counted (`--all` prints every one)


def add_parser(sub, add_compile_options) -> None:
    p = sub.add_parser(
        "diff",
        help="what changed between two grooms, in IR terms (either side may be git:REV:PATH)",
        description="Compare two styles field by field, region by region and setting by "
        "setting (not their text). OLD and NEW are scripts, stdlib:NAME, NAME.ir.json or "
        "git:REV:PATH (PATH as `git show REV:PATH` reads it; its imports are read at REV too).",
    )
    p.add_argument("files", nargs="+", metavar="OLD NEW", help="the two sides")
    p.add_argument("--image", metavar="OUT.png", help="render both (preview) and their difference")
    p.add_argument("--all", action="store_true", help=f"print every change (default: {MAX_LINES})")
    p.add_argument("--exit-code", action="store_true", help="exit 1 when the grooms differ")
    p.add_argument(
        "--git-external",
        action="store_true",
        help="take git's diff-driver arguments: PATH OLD-FILE OLD-HEX OLD-MODE NEW-FILE "
        "NEW-HEX NEW-MODE (git config diff.hair.command 'hairc diff --git-external')",
    )
    add_compile_options(p)


def _settings(opts: argparse.Namespace) -> list[str]:
    out = list(opts.settings)
    if opts.hairs is not None:
        out.append(f"hairs={opts.hairs}")
    if opts.seed is not None:
        out.append(f"seed={opts.seed}")
    return out


def run(opts: argparse.Namespace) -> int:
    from .sources import SourceError, cleanup

    files = opts.files
    if opts.git_external:
        if len(files) not in (7, 9):  # 9: a rename (old path, new path) follows
            return _usage("--git-external takes the 7 arguments git gives a diff driver")
        if opts.image:
            return _usage("--image does not go with --git-external")
    elif len(files) != 2:
        return _usage(f"diff takes two files, OLD and NEW (got {len(files)})")
    try:
        workdir = tempfile.mkdtemp(prefix="hairc-diff-")
    except OSError as exc:
        sys.stderr.write(f"error: cannot make a temporary folder: {exc.strerror or exc}\n")
        return EXIT_IO
    try:
        if opts.git_external:
            return _git_external(opts, files)
        return _diff(opts, files[0], files[1], workdir)
    except SourceError as exc:
        if str(exc):
            sys.stderr.write(str(exc) + "\n")
        return exc.code
    finally:
        cleanup(workdir)


def _usage(message: str) -> int:
    sys.stderr.write(f"usage: hairc diff [options] OLD NEW\nhairc: error: {message}\n")
    return EXIT_USAGE


def _diff(opts: argparse.Namespace, old_spec: str, new_spec: str, workdir: str) -> int:
    from .sources import load

    settings = _settings(opts)
    if opts.image:
        status = _check_image_path(opts.image, [old_spec, new_spec])
        if status:
            return status
    old = load(old_spec, style=opts.style, settings=settings, workdir=workdir)
    new = load(new_spec, style=opts.style, settings=settings, workdir=workdir)
    differs = _print(old, new, opts.all)
    if opts.image:
        status = _image(old.style, new.style, opts.image)
        if status:
            return status
        print(f"wrote {opts.image}")
    return EXIT_SCRIPT if differs and opts.exit_code else EXIT_OK


def _print(old, new, show_all: bool) -> bool:
    from .irdiff import Side, diff_styles, group

    lines = group(diff_styles(Side(old.style, old.root), Side(new.style, new.root)))
    print(f"--- {old.label} (style {old.style.name})")
    print(f"+++ {new.label} (style {new.style.name})")
    if not lines:
        print("no change to the groom")
    shown = lines if show_all else lines[:MAX_LINES]
    for line in shown:
        print(line)
    if len(shown) < len(lines):
        print(f"... and {len(lines) - len(shown)} more (--all prints every one)")
    return bool(lines)


def _git_external(opts: argparse.Namespace, args: list[str]) -> int:
    """git's diff driver: `path old-file old-hex old-mode new-file new-hex new-mode`. git runs
    it from the top of the working tree; each side's imports are read relative to `path` there
    (git does not say which revision the old side comes from). A module (a file with no style)
    or a side with errors is shown as a text diff; the driver exits 0, as git needs."""
    from .sources import SourceError, load

    path, old_file, _, _, new_file = args[:5]
    new_path = args[7] if len(args) == 9 else path
    texts = []
    for file in (old_file, new_file):
        try:
            with open(file, encoding="utf-8") as f:
                texts.append(f.read())
        except (OSError, UnicodeDecodeError) as exc:
            sys.stderr.write(f"hairc: error: cannot read {file}: {exc}\n")
            return EXIT_IO
    labels = (f"a/{path}", f"b/{new_path}")
    print(f"hairc diff {labels[0]} {labels[1]}")
    if not all(_has_style(t) for t in texts if t):
        _text_diff(texts, labels)
        return EXIT_OK
    sides = []
    for text, shown, label in zip(texts, (path, new_path), labels, strict=True):
        if not text and os.devnull in (old_file, new_file):
            sides.append(None)
            continue
        try:
            sides.append(load(shown, text=text, shown=label, settings=_settings(opts),
                              style=opts.style))  # fmt: skip
        except SourceError:
            print(f"{label} has errors (above); its text changed:")
            _text_diff(texts, labels)
            return EXIT_OK  # git stops at a driver that fails
    old, new = sides
    if old is None or new is None:
        print(f"{'new' if old is None else 'deleted'} style {(old or new).style.name}")
        return EXIT_OK
    _print(old, new, opts.all)
    return EXIT_OK


def _has_style(text: str) -> bool:
    """Whether a script declares a style (a file of lets and components is a module)."""
    import re

    return re.search(r"(?m)^\s*style\s+[A-Za-z_]", text) is not None


def _text_diff(texts: list[str], labels: tuple[str, str]) -> None:
    import difflib

    old, new = (t.splitlines(keepends=True) for t in texts)
    for line in difflib.unified_diff(old, new, *labels):
        sys.stdout.write(line if line.endswith("\n") else line + "\n")


# ---------------------------------------------------------------- the picture
def _check_image_path(path: str, inputs: list[str]) -> int:
    from ..errors import HaircRuntimeError
    from ..runtime.image_io import check_image_path

    for f in inputs:
        if not f.startswith(("git:", "stdlib:")) and os.path.realpath(f) == os.path.realpath(path):
            sys.stderr.write(f"hairc: error: refusing to write {path}: it is an input\n")
            return EXIT_USAGE
    try:
        check_image_path(path)
    except HaircRuntimeError as exc:
        sys.stderr.write(exc.render() + "\n")
        return EXIT_IO
    return EXIT_OK


def preview(style, hairs: int = PREVIEW_HAIRS, size: int = PREVIEW_SIZE):
    """The style at preview settings: at most `hairs` strands, a `size` square picture, one
    sample per pixel."""
    import dataclasses

    render = dataclasses.replace(
        style.render,
        width=size,
        height=size,
        supersample=1,
        shadow_resolution=max(64, min(style.render.shadow_resolution, 512)),
    )
    return dataclasses.replace(style, hairs=min(style.hairs, hairs), render=render)


def render_preview(style, hairs: int = PREVIEW_HAIRS, size: int = PREVIEW_SIZE):
    """(the grown groom, the linear RGBA picture) of `preview(style)`."""
    from ..runtime.pipeline import grow, render_groom

    groom = grow(preview(style, hairs, size))
    return groom, render_groom(groom)


def side_by_side(old, new):
    """old | new | difference (|old - new| times 4, white where they differ), labelled."""
    import numpy as np

    from ..runtime.figures.draw import draw_text

    h, w = old.shape[:2]
    gap = 8
    out = np.ones((h, 3 * w + 2 * gap, 4), dtype=np.float32)
    diff = np.clip(4.0 * np.abs(old[..., :3] - new[..., :3]).max(axis=2), 0.0, 1.0)
    out[:, :w] = old
    out[:, w + gap : 2 * w + gap] = new
    out[:, 2 * w + 2 * gap :, :3] = diff[..., None]
    out[:, 2 * w + 2 * gap :, 3] = 1.0
    for i, label in enumerate(("old", "new", "difference")):
        x = i * (w + gap) + 8
        draw_text(out[..., :3], label, x, 8, 2, (0.0, 0.0, 0.0), halo=(1.0, 1.0, 1.0))
    return out


def _image(old_style, new_style, path: str) -> int:
    from ..errors import HaircRuntimeError
    from ..runtime.image_io import write_image

    try:
        _, a = render_preview(old_style)
        _, b = render_preview(new_style)
        write_image(path, side_by_side(a, b))
    except HaircRuntimeError as exc:
        sys.stderr.write(exc.render() + "\n")
        return EXIT_IO
    except MemoryError:
        sys.stderr.write("error: out of memory rendering the previews\n")
        return EXIT_IO
    return EXIT_OK
