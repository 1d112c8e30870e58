"""The `hairc` command line.

Exit codes: 0 ok; 1 the script has errors; 2 bad command line; 3 input/output or resource failure.
`get_options(argv)` parses; `main(argv) -> int` runs; nothing here prints a traceback for a
user's mistake."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from . import __version__

EXIT_OK, EXIT_SCRIPT, EXIT_USAGE, EXIT_IO = 0, 1, 2, 3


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
    parser = _Parser(prog="hairc", description="Compile .hair hairstyle scripts (Yu 2001).")
    parser.add_argument("--version", action="version", version=f"hairc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("check", help="check scripts for errors (exit 0 or 1)")
    p.add_argument("files", nargs="+", metavar="FILE")
    _add_compile_options(p)

    p = sub.add_parser("ir", help="print the canonical JSON IR of a style")
    p.add_argument("file", metavar="FILE")
    _add_compile_options(p)
    p.add_argument("-o", "--output", help="write to this file instead of stdout")

    p = sub.add_parser("fmt", help="format scripts canonically")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--check", action="store_true", help="only report files that would change")

    sub.add_parser("styles", help="list the standard library's styles")

    p = sub.add_parser("build", help="grow the strands and write them (.hair .glb .gltf .usda ...)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--format", help="output format (default: by extension)")
    _add_compile_options(p)

    p = sub.add_parser("render", help="render a style to an image (.png .exr .tif)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", required=True)
    _add_compile_options(p)

    p = sub.add_parser("viz", help="the paper's figures: the vector field or the lengths")
    p.add_argument("what", choices=["field", "lengths", "regions"])
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", required=True)
    _add_compile_options(p)

    p = sub.add_parser("demo", help="render the default style and export it (make demo)")
    p.add_argument("-o", "--output-dir", default="out")
    return parser.parse_args(list(argv))


def _settings(opts: argparse.Namespace) -> list[str]:
    settings = list(opts.settings)
    if getattr(opts, "hairs", None) is not None:
        settings.append(f"hairs={opts.hairs}")
    if getattr(opts, "seed", None) is not None:
        settings.append(f"seed={opts.seed}")
    return settings


def _report(result) -> None:
    from .compiler.diagnostics import render_all

    if result.diagnostics:
        sys.stderr.write(render_all(result.diagnostics, result.sources))


def _compile(opts: argparse.Namespace, target: str, all_styles: bool = False):
    from .compiler.pipeline import compile_target

    result = compile_target(
        target, style=opts.style, settings=_settings(opts), all_styles=all_styles
    )
    _report(result)
    return result


def cmd_check(opts: argparse.Namespace) -> int:
    status = EXIT_OK
    for f in opts.files:
        result = _compile(opts, f, all_styles=opts.style is None)
        if not result.ok:
            status = EXIT_SCRIPT
    return status


def cmd_ir(opts: argparse.Namespace) -> int:
    from .compiler.ir import to_json

    result = _compile(opts, opts.file)
    if result.style is None:
        return EXIT_SCRIPT
    text = to_json(result.style)
    if opts.output:
        from .runtime.atomic import write_atomic
        from .runtime.errors import HaircRuntimeError

        try:
            write_atomic(opts.output, text)
        except HaircRuntimeError as exc:
            sys.stderr.write(exc.render() + "\n")
            return EXIT_IO
        return EXIT_OK
    sys.stdout.write(text)
    return EXIT_OK


def cmd_fmt(opts: argparse.Namespace) -> int:
    from .compiler.fmt import format_file

    status = EXIT_OK
    for f in opts.files:
        code = format_file(f, check=opts.check)
        status = max(status, code)
    return status


def cmd_styles(opts: argparse.Namespace) -> int:
    from .compiler.resolve import stdlib_names, stdlib_text

    for name in stdlib_names():
        text = stdlib_text(name) or ""
        first = next((ln[2:].strip() for ln in text.splitlines() if ln.startswith("//")), "")
        print(f"stdlib:{name:<16} {first}")
    return EXIT_OK


def _runtime(opts: argparse.Namespace, fn) -> int:
    from .runtime.errors import HaircRuntimeError

    result = _compile(opts, opts.file)
    if result.style is None:
        return EXIT_SCRIPT
    try:
        return fn(result.style)
    except HaircRuntimeError as exc:
        sys.stderr.write(exc.render() + "\n")
        return EXIT_IO
    except MemoryError:
        sys.stderr.write("error: out of memory  [E9002]\n  hint: use fewer hairs or steps\n")
        return EXIT_IO


def cmd_build(opts: argparse.Namespace) -> int:
    from .runtime.pipeline import build

    return _runtime(opts, lambda style: build(style, opts.output, opts.format))


def cmd_render(opts: argparse.Namespace) -> int:
    from .runtime.pipeline import render_to_file

    return _runtime(opts, lambda style: render_to_file(style, opts.output))


def cmd_viz(opts: argparse.Namespace) -> int:
    from .runtime.pipeline import visualize

    return _runtime(opts, lambda style: visualize(style, opts.what, opts.output))


def cmd_demo(opts: argparse.Namespace) -> int:
    from .compiler.pipeline import compile_target
    from .runtime.errors import HaircRuntimeError
    from .runtime.pipeline import demo

    result = compile_target("stdlib:default")
    _report(result)
    if result.style is None:
        return EXIT_SCRIPT
    try:
        return demo(result.style, opts.output_dir)
    except HaircRuntimeError as exc:
        sys.stderr.write(exc.render() + "\n")
        return EXIT_IO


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
