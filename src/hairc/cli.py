"""The `hairc` command line.

Exit codes: 0 ok; 1 the script (or IR file) has errors, or cannot be read; 2 bad command line;
3 input/output or resource failure of the runtime. `get_options(argv)` parses; `main(argv) ->
int` runs. The compiler and the runtime return data and raise typed errors; this module alone
prints and maps them to exit codes, so a user's mistake never shows a traceback."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

from . import __version__

EXIT_OK, EXIT_SCRIPT, EXIT_USAGE, EXIT_IO = 0, 1, 2, 3


class _Exit(Exception):
    """Stop the command with this exit code (the reason is already printed)."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # exit 2 with argparse's message, as documented
        self.print_usage(sys.stderr)
        sys.stderr.write(f"hairc: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def _add_compile_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--style", help="the style to use when the file declares several")
    p.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override a setting, e.g. --set render.camera=front (repeatable)",
    )
    p.add_argument("--hairs", type=int, help="short for --set hairs=N")
    p.add_argument("--seed", type=int, help="short for --set seed=S")


def get_options(argv: Sequence[str]) -> argparse.Namespace:
    from .ir.formats import OUTPUT_FORMATS

    parser = _Parser(prog="hairc", description="Compile .hair hairstyle scripts (Yu 2001).")
    parser.add_argument("--version", action="version", version=f"hairc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    script = "a .hair script, stdlib:NAME, or a compiled NAME.ir.json (build, render, viz)"

    p = sub.add_parser("check", help="check scripts for errors (exit 0 or 1)")
    p.add_argument("files", nargs="+", metavar="FILE")
    _add_compile_options(p)

    p = sub.add_parser("ir", help="print the canonical JSON IR of a style")
    p.add_argument("file", metavar="FILE", help=script)
    _add_compile_options(p)
    p.add_argument("-o", "--output", help="write to this file instead of stdout")

    p = sub.add_parser("fmt", help="format scripts canonically")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--check", action="store_true", help="only report files that would change")

    sub.add_parser("styles", help="list the standard library's styles")

    p = sub.add_parser("build", help="grow the strands and write them (.hair .glb .gltf .usda ...)")
    p.add_argument("file", metavar="FILE", help=script)
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--format", choices=OUTPUT_FORMATS, help="output format (default: by extension)")
    _add_compile_options(p)

    p = sub.add_parser("render", help="render a style to an image (.png .exr .tif)")
    p.add_argument("file", metavar="FILE", help=script)
    p.add_argument("-o", "--output", required=True)
    _add_compile_options(p)

    p = sub.add_parser("viz", help="the paper's figures: the vector field or the lengths")
    p.add_argument("what", choices=["field", "lengths", "regions"])
    p.add_argument("file", metavar="FILE", help=script)
    p.add_argument("-o", "--output", required=True)
    _add_compile_options(p)

    p = sub.add_parser("demo", help="render the default style and export it (make demo)")
    p.add_argument("-o", "--output-dir", default="out")
    return parser.parse_args(list(argv))


# ---------------------------------------------------------------- scripts and IR files
def _settings(opts: argparse.Namespace) -> list[str]:
    settings = list(opts.settings)
    if getattr(opts, "hairs", None) is not None:
        settings.append(f"hairs={opts.hairs}")
    if getattr(opts, "seed", None) is not None:
        settings.append(f"seed={opts.seed}")
    return settings


def _report(diagnostics: Sequence[Any], sources: Any) -> None:
    from .diagnostics import render_all

    if diagnostics:
        sys.stderr.write(render_all(diagnostics, sources))


def _compile(opts: argparse.Namespace, target: str, all_styles: bool = False):
    from .compiler.pipeline import compile_target

    result = compile_target(
        target, style=opts.style, settings=_settings(opts), all_styles=all_styles
    )
    _report(result.diagnostics, result.sources)
    return result


def is_ir_file(target: str) -> bool:
    """A FILE argument that names compiled IR (NAME.ir.json, or any .json) instead of a script."""
    return target.lower().endswith(".json")


def _read_ir(opts: argparse.Namespace, target: str):
    from .compiler.resolve import read_source
    from .diagnostics import Diagnostics, SourceCache
    from .ir import IRError, from_json

    if opts.style or _settings(opts):
        sys.stderr.write(
            f"hairc: error: {target} is compiled IR: --style, --set, --hairs and --seed apply "
            "to scripts (compile the script with them instead)\n"
        )
        raise _Exit(EXIT_USAGE)
    diags = Diagnostics()
    sources = SourceCache()
    found = read_source(target, diags)
    if found is None:
        _report(diags.sorted(), sources)
        raise _Exit(EXIT_SCRIPT)
    shown, text = found
    try:
        return from_json(text, shown)
    except IRError as exc:
        sources.add(shown, exc.text)
        _report([exc.diagnostic], sources)
        raise _Exit(EXIT_SCRIPT) from None


def _style(opts: argparse.Namespace):
    """The style a runtime command works on: FILE compiled, or read as IR."""
    if is_ir_file(opts.file):
        return _read_ir(opts, opts.file)
    result = _compile(opts, opts.file)
    if result.style is None:
        raise _Exit(EXIT_SCRIPT)
    return result.style


def _runtime(fn, *args: Any) -> Any:
    """Run a runtime function; its typed errors become a message and exit 3."""
    from .errors import HaircRuntimeError

    try:
        return fn(*args)
    except HaircRuntimeError as exc:
        sys.stderr.write(exc.render() + "\n")
        raise _Exit(EXIT_IO) from None
    except MemoryError:
        from .codes import RESOURCE_LIMIT

        sys.stderr.write(f"error: out of memory  [{RESOURCE_LIMIT}]\n")
        sys.stderr.write("  hint: use fewer hairs or steps\n")
        raise _Exit(EXIT_IO) from None


# ---------------------------------------------------------------- commands
def cmd_check(opts: argparse.Namespace) -> int:
    status = EXIT_OK
    for f in opts.files:
        if is_ir_file(f):
            try:
                _read_ir(opts, f)
            except _Exit as stop:
                status = max(status, stop.code)
            continue
        result = _compile(opts, f, all_styles=opts.style is None)
        if not result.ok:
            status = EXIT_SCRIPT
    return status


def cmd_ir(opts: argparse.Namespace) -> int:
    from .files import write_atomic
    from .ir import to_json

    text = to_json(_style(opts))
    if opts.output:
        _runtime(write_atomic, opts.output, text)
        return EXIT_OK
    sys.stdout.write(text)
    return EXIT_OK


def cmd_fmt(opts: argparse.Namespace) -> int:
    from .compiler.fmt import format_source
    from .compiler.resolve import read_source
    from .diagnostics import Diagnostics, SourceCache
    from .files import write_atomic

    status = EXIT_OK
    for f in opts.files:
        diags = Diagnostics()
        sources = SourceCache()
        found = read_source(f, diags)
        if found is None:
            _report(diags.sorted(), sources)
            status = max(status, EXIT_SCRIPT)
            continue
        shown, text = found
        out, diags = format_source(text, shown)
        if out is None:
            sources.add(shown, text)
            _report(diags.sorted(), sources)
            status = max(status, EXIT_SCRIPT)
        elif out != text:
            if opts.check:
                sys.stderr.write(f"{shown}: would reformat\n")
                status = max(status, EXIT_SCRIPT)
            elif f.startswith("stdlib:"):
                sys.stderr.write(
                    f"hairc: error: {f} is part of hairc and is not rewritten; use --check\n"
                )
                status = max(status, EXIT_USAGE)
            else:
                _runtime(write_atomic, f, out)
    return status


def cmd_styles(opts: argparse.Namespace) -> int:
    from .compiler.resolve import stdlib_names, stdlib_text

    for name in stdlib_names():
        text = stdlib_text(name) or ""
        first = next((ln[2:].strip() for ln in text.splitlines() if ln.startswith("//")), "")
        print(f"stdlib:{name:<16} {first}")
    return EXIT_OK


def cmd_build(opts: argparse.Namespace) -> int:
    from .runtime.export import output_format
    from .runtime.pipeline import build

    _runtime(output_format, opts.output, opts.format)  # a wrong output fails before any work
    _runtime(build, _style(opts), opts.output, opts.format)
    return EXIT_OK


def cmd_render(opts: argparse.Namespace) -> int:
    from .runtime.image_io import check_image_path
    from .runtime.pipeline import render_to_file

    _runtime(check_image_path, opts.output)
    _runtime(render_to_file, _style(opts), opts.output)
    return EXIT_OK


def cmd_viz(opts: argparse.Namespace) -> int:
    from .runtime.image_io import check_image_path
    from .runtime.pipeline import visualize

    _runtime(check_image_path, opts.output)
    _runtime(visualize, _style(opts), opts.what, opts.output)
    return EXIT_OK


def cmd_demo(opts: argparse.Namespace) -> int:
    from .compiler.pipeline import compile_target
    from .runtime.pipeline import demo

    result = compile_target("stdlib:default")
    _report(result.diagnostics, result.sources)
    if result.style is None:
        return EXIT_SCRIPT
    done = _runtime(demo, result.style, opts.output_dir)
    t = done.timings
    print(
        f"{done.strands} strands, {done.vertices} vertices: grow {t['grow']:.2f} s, "
        f"render {t['render']:.2f} s, write {t['write']:.2f} s"
    )
    print(f"wrote {' and '.join(done.outputs)}")
    return EXIT_OK


COMMANDS = {
    "check": cmd_check,
    "ir": cmd_ir,
    "fmt": cmd_fmt,
    "styles": cmd_styles,
    "build": cmd_build,
    "render": cmd_render,
    "viz": cmd_viz,
    "demo": cmd_demo,
}


def main(argv: Sequence[str] | None = None) -> int:
    try:
        opts = get_options(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return COMMANDS[opts.command](opts)
    except _Exit as stop:
        return stop.code
    except KeyboardInterrupt:
        sys.stderr.write("hairc: interrupted\n")
        return 130
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK


def entry() -> None:
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
