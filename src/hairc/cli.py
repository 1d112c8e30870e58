"""The `hairc` command line.

Exit codes, the same in every command:
- 0: done.
- 1: the script (or IR file) has errors, or a script, import, mesh or strand file it needs is
  missing or cannot be read as what it should be.
- 2: the command line is wrong: an unknown option or value, a `--set` that is malformed or does
  not fit the style, `-o` naming one of the command's own inputs or a script, `-o -` where the
  output is binary.
- 3: the runtime failed on an input's contents, a resource limit, or writing an output.
`get_options(argv)` parses; `main(argv) -> int` runs. The compiler and the runtime return data
and raise typed errors; this module alone prints and maps them to exit codes, so a user's
mistake never shows a traceback."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import textwrap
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


def _count(lo: int, hi: int, what: str):
    """An argparse type: a whole number in lo..hi (else exit 2 with the range)."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{what} must be a whole number, not {text!r}"
            ) from None
        if not lo <= n <= hi:
            raise argparse.ArgumentTypeError(f"{what} must lie in {lo}..{hi}, not {n}")
        return n

    return parse


MAX_PLANES = 6  # slices in one field figure


def _plane(text: str):
    """An argparse type: a --plane value (`figures.field_slice.parse_plane`)."""
    from .runtime.figures.field_slice import parse_plane

    try:
        return parse_plane(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _extent(text: str) -> float:
    """An argparse type: a length from 1 cm to 10 m (metres)."""
    from .runtime.figures.field_slice import parse_length

    try:
        value = parse_length(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not 0.01 <= value <= 10.0:
        raise argparse.ArgumentTypeError(f"--extent must lie in 1cm..10m, not {text!r}")
    return value


def _add_compile_options(p: argparse.ArgumentParser) -> None:
    from .ir.limits import MAX_HAIRS

    p.add_argument("--style", help="the style to use when the file declares several")
    p.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override a setting, e.g. --set render.camera=front (repeatable)",
    )
    p.add_argument("--hairs", type=_count(1, MAX_HAIRS, "--hairs"), help="short for --set hairs=N")
    p.add_argument("--seed", type=_count(0, 2**63 - 1, "--seed"), help="short for --set seed=S")


def _add_feedback_options(p: argparse.ArgumentParser) -> None:
    """--quiet and --verbose: a progress bar over the stages is drawn on a terminal only."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    g.add_argument("-v", "--verbose", action="store_true", help="print the seconds of each stage")


ENGINES = ("builtin", "mitsuba")  # runtime.pipeline.ENGINES, without importing the runtime


def get_options(argv: Sequence[str]) -> argparse.Namespace:
    from .ir.formats import OUTPUT_FORMATS
    from .ir.limits import DEFAULT_SPP, MAX_PANEL_SIZE, MAX_SPP, MIN_PANEL_SIZE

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
    p.add_argument("-o", "--output", help="write to this file (- or none: standard output)")

    p = sub.add_parser("fmt", help="format scripts canonically")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--check", action="store_true", help="only report files that would change")

    sub.add_parser("styles", help="list the standard library's styles")
    p = sub.add_parser("components", help="list the standard library's components")
    p.add_argument("name", nargs="?", help="show this component's parameters and source")
    p = sub.add_parser("explain", help="explain an error code, as E0211")
    p.add_argument("code", metavar="CODE")

    p = sub.add_parser("build", help="grow the strands and write them (.hair .glb .gltf .usda ...)")
    p.add_argument("file", metavar="FILE", help=script)
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--format", choices=OUTPUT_FORMATS, help="output format (default: by extension)")
    _add_compile_options(p)
    _add_feedback_options(p)

    p = sub.add_parser("render", help="render a style to an image (.png .exr .tif)")
    p.add_argument("file", metavar="FILE", help=script)
    p.add_argument("-o", "--output", required=True)
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default="builtin",
        help="builtin: the fast rasteriser (default); mitsuba: a path-traced final render "
        "through Mitsuba 3 (pip install 'hairc[mitsuba]')",
    )
    p.add_argument(
        "--spp",
        type=_count(1, MAX_SPP, "--spp"),
        help=f"samples per pixel of --engine mitsuba (default {DEFAULT_SPP})",
    )
    _add_compile_options(p)
    _add_feedback_options(p)

    p = sub.add_parser(
        "viz",
        help="the paper's Fig. 4: the scalp regions, the lengths, slices of the field",
        description="Draw one of the paper's Fig. 4 figures as a picture with legends: "
        "regions (Fig. 4(a): the head and its scalp regions, and the flattened scalp map), "
        "lengths (Fig. 4(b): hair length on the head and the map, a colour bar in cm), "
        "field (Fig. 4(c): slices of the vector field, hue = orientation in the plane, "
        "brightness = strength, the head's outline); "
        "scalpmap (the flattened scalp map with its grid, the regions and the head's "
        "landmarks: a template to paint lengths, density or masks over, read back by "
        'map("file.png")).',
    )
    p.add_argument("what", choices=["field", "lengths", "regions", "scalpmap"])
    p.add_argument("file", metavar="FILE", help=script)
    p.add_argument("-o", "--output", required=True)
    p.add_argument(
        "--size",
        type=_count(MIN_PANEL_SIZE, MAX_PANEL_SIZE, "--size"),
        metavar="PX",
        help="the height of each panel in pixels (default: the style's render height)",
    )
    field = p.add_argument_group("field only")
    field.add_argument(
        "--plane",
        dest="planes",
        action="append",
        type=_plane,
        metavar="AXIS[=OFFSET]",
        help="a slice: x (sagittal), y (transverse) or z (coronal), through the scalp "
        "centroid, or at a world coordinate such as y=-5cm; repeat for panels side by side "
        f"(at most {MAX_PLANES}; default: x)",
    )
    field.add_argument(
        "--lines", action="store_true", help="draw evenly spaced field lines over the slices"
    )
    field.add_argument(
        "--extent",
        type=_extent,
        metavar="LENGTH",
        help="the side of each slice, e.g. 40cm (default: 1.5 times the head)",
    )
    field.add_argument(
        "--region",
        metavar="NAME",
        help="show the field felt by the strands of this region (default: every primitive)",
    )
    _add_compile_options(p)

    p = sub.add_parser("demo", help="render the default style and export it (make demo)")
    p.add_argument("-o", "--output-dir", default="out")
    for name in COMMAND_MODULES:
        _command_module(name).add_parser(sub, _add_compile_options)
    return parser.parse_args(list(argv))


# Commands that live in modules of their own (the author's loop, the batch runner): each module
# has `add_parser(sub, add_compile_options)`, adding one sub-parser named as its key here, and
# `run(opts) -> int`. Their heavy imports happen inside `run`, so `hairc --version` stays fast.
COMMAND_MODULES: dict[str, str] = {
    "batch": "hairc.batch.command",
    "lsp": "hairc.author.lsp",
    "diff": "hairc.author.diff",
    "snapshot": "hairc.author.snapshot",
    "watch": "hairc.author.watch",
    "view": "hairc.author.view",
}


def _command_module(name: str):
    import importlib

    return importlib.import_module(COMMAND_MODULES[name])


# ---------------------------------------------------------------- scripts and IR files
def _settings(opts: argparse.Namespace) -> list[str]:
    settings = list(opts.settings)
    if getattr(opts, "hairs", None) is not None:
        settings.append(f"hairs={opts.hairs}")
    if getattr(opts, "seed", None) is not None:
        settings.append(f"seed={opts.seed}")
    return settings


def _rendered(diagnostics: Sequence[Any], sources: Any) -> str:
    """The diagnostics as the command line prints them ("" for none)."""
    from .diagnostics import render_all

    return render_all(diagnostics, sources) if diagnostics else ""


def _report(diagnostics: Sequence[Any], sources: Any) -> None:
    sys.stderr.write(_rendered(diagnostics, sources))


def _compile(opts: argparse.Namespace, target: str, all_styles: bool = False, report: bool = True):
    """The CompileResult of `target` with the command's --style and settings; its
    diagnostics printed unless not `report`."""
    from .compiler.pipeline import compile_target

    result = compile_target(
        target, style=opts.style, settings=_settings(opts), all_styles=all_styles
    )
    if report:
        _report(result.diagnostics, result.sources)
    return result


def _failure(result) -> int:
    """The exit code of a compile that failed: 2 when a --set is wrong, else 1."""
    wrong_set = any(d.span.file.startswith("<--set") for d in result.diagnostics)
    return EXIT_USAGE if wrong_set else EXIT_SCRIPT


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


def _style(opts: argparse.Namespace, runtime: Sequence[str] = ()):
    """The style a runtime command works on (FILE compiled, or read as IR), with every file it
    reads checked against the command's output first (`_guard_output`). `runtime` names the
    modules the command goes on to import: a script is then compiled in a second process
    while this one imports them (beside.py; the same style either way)."""
    if is_ir_file(opts.file):
        style = _read_ir(opts, opts.file)
        inputs = [opts.file, *_ir_files(style)]
    else:
        found = None
        if runtime:
            from .beside import run_beside

            found = run_beside(lambda: _compiled(opts, opts.file), lambda: _preload(runtime))
        style, inputs, report, failure = found or _compiled(opts, opts.file)
        sys.stderr.write(report)
        if style is None:
            raise _Exit(failure)
    _guard_output(getattr(opts, "output", None), inputs)
    return style


def _compiled(opts: argparse.Namespace, target: str) -> tuple[Any, list[str], str, int]:
    """(the style or None, every file it reads, its diagnostics rendered, the exit code when
    it failed): a runtime command's compile, as plain data (`_style` gets it from a second
    process)."""
    result = _compile(opts, target, report=False)
    failure = EXIT_OK if result.style is not None else _failure(result)
    return result.style, result.inputs, _rendered(result.diagnostics, result.sources), failure


# What `build` and `render` import after the compile anyway (their stages' modules): imported
# while a second process compiles the script
GROW_MODULES = (
    "numpy",
    "numba",
    "hairc.ir.types",
    "hairc.runtime.pipeline",
    "hairc.runtime.export",
    "hairc.runtime.collision",
    "hairc.runtime.scalp",
    "hairc.runtime.shearing",
    "hairc.runtime.sweeps",
    "hairc.runtime.trace",
    "hairc.runtime.offset",
    "hairc.runtime.cluster",
)
RENDER_MODULES = (*GROW_MODULES, "hairc.runtime.render", "hairc.runtime.image_io")


def _preload(modules: Sequence[str]) -> None:
    import importlib

    for name in modules:
        with contextlib.suppress(ImportError):  # the command's own import reports it
            importlib.import_module(name)


def _ir_files(style) -> list[str]:
    return [x.path for x in (style.head, style.sweep) if hasattr(x, "path")]


def _guard_output(output: str | None, inputs: Sequence[str]) -> None:
    """Refuse (exit 2, before any work) an output that would write over one of the command's
    own inputs, or over a script: `.hair` is both a script's extension and cyHair's."""
    if not output or output == "-":
        return
    target = os.path.realpath(output)
    for path in inputs:
        if os.path.realpath(path) == target:
            sys.stderr.write(
                f"hairc: error: refusing to write {output}: it is an input of this command "
                "(the script, an import, a mesh or a strand file)\n"
            )
            raise _Exit(EXIT_USAGE)
    if os.path.isfile(output) and output.lower().endswith(".hair") and not _is_cyhair(output):
        sys.stderr.write(
            f"hairc: error: refusing to write {output}: it holds a script, not cyHair strands "
            "(cyHair files start with the bytes HAIR); choose another name\n"
        )
        raise _Exit(EXIT_USAGE)


def _is_cyhair(path: str) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(4) == b"HAIR"
    except OSError:
        return False


def _binary_output(opts: argparse.Namespace) -> None:
    """`-o -` (standard output) is for text; a strand file or a picture needs a file name."""
    if opts.output == "-":
        sys.stderr.write(
            f"hairc: error: -o -: `hairc {opts.command}` writes a binary file; name one\n"
        )
        raise _Exit(EXIT_USAGE)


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
    """Every style of every file compiled, and the files they name read as `build` would."""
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
            status = max(status, _failure(result))
        elif not _inputs_readable(result):
            status = max(status, EXIT_SCRIPT)
    return status


def _inputs_readable(result) -> bool:
    """Read the meshes and strand files the styles name (headers, counts, scalp); report a bad
    one at the string that names it. True when all are fine."""
    if not result.files:
        return True
    from .diagnostics import Diagnostic
    from .errors import InputError
    from .runtime.pipeline import check_inputs

    spans = {f.path: f.span for f in result.files}
    bad = []
    for style in result.styles:
        try:
            check_inputs(style)
        except InputError as exc:
            span = spans.get(exc.path or "", result.files[0].span)
            bad.append(Diagnostic(exc.code, exc.message, span, exc.hint))
    _report(sorted(set(bad), key=lambda d: (d.span.line, d.span.col)), result.sources)
    return not bad


def cmd_ir(opts: argparse.Namespace) -> int:
    from .files import check_folder, write_atomic
    from .ir import to_json

    if opts.output and opts.output != "-":
        _runtime(check_folder, opts.output)
    text = to_json(_style(opts))
    if opts.output and opts.output != "-":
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


def cmd_components(opts: argparse.Namespace) -> int:
    from .compiler.components import stdlib_components
    from .diagnostics import did_you_mean

    found = stdlib_components()
    if opts.name is None:
        for c in found:
            print(f"{c.name:<12} {c.summary}")
        print("\nuse one in a style: `use NAME(param: value, ...) as ALIAS`; "
              "`hairc components NAME` shows its parameters")  # fmt: skip
        return EXIT_OK
    chosen = [c for c in found if c.name == opts.name]
    if not chosen:
        hint = did_you_mean(opts.name, [c.name for c in found])
        sys.stderr.write(f"hairc components: no component '{opts.name}' in the standard library"
                         + (f" ({hint})" if hint else "") + "\n")  # fmt: skip
        return EXIT_USAGE
    print(chosen[0].source)
    return EXIT_OK


def cmd_explain(opts: argparse.Namespace) -> int:
    from .codes import CODES
    from .diagnostics import did_you_mean

    code = opts.code.strip().upper()
    if code.isdigit():
        code = f"E{int(code):04d}"
    entry = CODES.get(code)
    if entry is None:
        hint = did_you_mean(code, CODES)
        more = f" ({hint})" if hint else "; `hairc explain` takes a code such as E0211"
        sys.stderr.write(f"hairc explain: no error code '{opts.code}'{more}\n")
        return EXIT_USAGE
    print(f"{entry} {entry.name}: {entry.title}\n")
    print(textwrap.fill(entry.explanation, width=88))
    return EXIT_OK


def _stages(opts: argparse.Namespace, title: str, last: str, modules: Sequence[str]):
    """The progress bar over a runtime command's stages (progress.py), and the seconds the
    compile and the runtime's imports took together (they run side by side: `_style`, with
    `modules` as its `runtime`)."""
    import time

    from .progress import GROW_STAGES, Stages, wanted

    start = time.perf_counter()
    style = _style(opts, modules)  # compiled, and not written over (exit 2)
    stages = Stages(title, (*GROW_STAGES, last), wanted(opts.quiet))
    stages.timings["compile+imports"] = time.perf_counter() - start
    return style, stages


def _timings(opts: argparse.Namespace, stages) -> None:
    if opts.verbose:
        sys.stderr.write(f"hairc {opts.command}: seconds per stage\n" + stages.report())


def cmd_build(opts: argparse.Namespace) -> int:
    from . import api

    _binary_output(opts)
    style, stages = _stages(opts, "build", "write", GROW_MODULES)
    fmt = _runtime(api.check_export, opts.output, opts.format)  # before any work
    with _compile_ahead(AHEAD_BUILD), stages:
        groom = _runtime(lambda: api.grow(style, on_stage=stages.done))
        with stages.timed("write"):
            _runtime(api.export, groom, opts.output, fmt)
    _timings(opts, stages)
    return EXIT_OK


def cmd_render(opts: argparse.Namespace) -> int:
    from . import api

    _binary_output(opts)
    if opts.spp is not None and opts.engine != "mitsuba":
        sys.stderr.write(
            "hairc: error: --spp is for --engine mitsuba; the built-in renderer's samples "
            "are render.supersample (--set render.supersample=N)\n"
        )
        return EXIT_USAGE
    style, stages = _stages(opts, "render", "render", RENDER_MODULES)
    # the picture's path, the image budget, Mitsuba and its samples: before any work
    spp = _runtime(api.check_render, style, opts.output, opts.engine, opts.spp)
    ahead = _compile_ahead(_render_parts(style)) if opts.engine == "builtin" else None
    with ahead or contextlib.nullcontext(), stages:
        groom = _runtime(lambda: api.grow(style, on_stage=stages.done))
        parts: dict[str, float] = {}  # the built-in renderer's own stages, for --verbose
        with stages.timed("render"):
            _runtime(lambda: api.render(groom, opts.output, engine=opts.engine, spp=spp,
                                        stats=parts))  # fmt: skip
        if parts:
            stages.parts["render"] = parts
    _timings(opts, stages)
    return EXIT_OK


# The second process's parts (`_compile_ahead`), in its order. A render's takes the small
# parts first, then the renderer (about 10-12 s of compiling on 2 cores), and leaves the
# curls for last: this process compiles the tracer meanwhile (5-6 s) and takes the curls on
# when it gets there (3 s), and what is left goes to whichever process is free first. On the
# built-in head this process compiles no depth map or ray grid (`memo.SHIPPED`: 2-2.5 s
# less), so it takes the clustering too.
AHEAD_BUILD = "noise,curl,cluster,collide"
AHEAD_RENDER = "noise,cluster,render,collide,curl"
AHEAD_RENDER_BUILTIN_HEAD = "noise,render,cluster,collide,curl"


def _render_parts(style) -> str:
    from . import ir

    return AHEAD_RENDER_BUILTIN_HEAD if isinstance(style.head, ir.BuiltinHead) else AHEAD_RENDER


def _compile_ahead(parts: str):
    """On a cache without the kernels, the later stages' (the curls' and clustering's, the
    renderer's) compile in a second process while this one compiles the earlier ones (the
    scalp's, the tracer's), and a stage waits for its part there, or takes it when the second
    process has not begun it (`jit.CompileAhead`); `parts` is one of the `AHEAD_*` lists."""
    from .runtime.jit import compile_ahead

    return compile_ahead(parts)


def cmd_viz(opts: argparse.Namespace) -> int:
    from .runtime.figures import FigureOptions
    from .runtime.image_io import check_image_path
    from .runtime.pipeline import visualize

    _binary_output(opts)
    field_only = [name for name, given in (("--plane", opts.planes), ("--lines", opts.lines),
                  ("--extent", opts.extent), ("--region", opts.region)) if given]  # fmt: skip
    if field_only and opts.what != "field":
        sys.stderr.write(
            f"hairc: error: {', '.join(field_only)}: only `hairc viz field` takes "
            f"{'this option' if len(field_only) == 1 else 'these options'}\n"
        )
        return EXIT_USAGE
    if opts.planes and len(opts.planes) > MAX_PLANES:
        sys.stderr.write(
            f"hairc: error: --plane: at most {MAX_PLANES} slices, not {len(opts.planes)}\n"
        )
        return EXIT_USAGE
    style = _style(opts)
    names = [r.name for r in style.regions]
    if opts.region is not None and opts.region not in names:
        from .diagnostics import did_you_mean

        hint = did_you_mean(opts.region, names)
        sys.stderr.write(
            f"hairc: error: --region {opts.region}: the style has no such region "
            f"(its regions: {', '.join(names) or 'none'})\n" + (f"  hint: {hint}\n" if hint else "")
        )
        return EXIT_USAGE
    options = FigureOptions(
        size=opts.size,
        planes=tuple(opts.planes or FigureOptions().planes),
        lines=opts.lines,
        extent=opts.extent,
        region=opts.region,
    )
    _runtime(check_image_path, opts.output)
    _runtime(visualize, style, opts.what, opts.output, options)
    return EXIT_OK


def cmd_demo(opts: argparse.Namespace) -> int:
    from .compiler.pipeline import compile_target
    from .runtime.pipeline import demo

    result = compile_target("stdlib:default")
    _report(result.diagnostics, result.sources)
    if result.style is None:
        return _failure(result)
    with _compile_ahead(_render_parts(result.style)):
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
    "components": cmd_components,
    "explain": cmd_explain,
    "build": cmd_build,
    "render": cmd_render,
    "viz": cmd_viz,
    "demo": cmd_demo,
}


def main(argv: Sequence[str] | None = None) -> int:
    return _main(sys.argv[1:] if argv is None else argv)[0]


def _main(argv: Sequence[str]) -> tuple[int, str | None]:
    """(the exit code, the command that ran: None where the command line was not one)."""
    try:
        opts = get_options(argv)
    except SystemExit as exc:
        return (int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE), None
    return _run(opts), opts.command


def _run(opts: argparse.Namespace) -> int:
    try:
        if opts.command in COMMAND_MODULES:
            return _command_module(opts.command).run(opts)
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
    code, command = _main(sys.argv[1:])
    if command in COMMANDS:
        _exit_now(code)
    raise SystemExit(code)


def _exit_now(code: int) -> None:
    """End the process without tearing the interpreter down, as mypy does: a runtime command
    has loaded numba, its kernels and a groom, and freeing them object by object takes a
    process 0.15-0.3 s after its work is done. Every file is written and closed by then (each
    output is renamed into place whole, the compile-ahead process has been ended), so only
    the standard streams are left to flush. The commands of their own modules (servers, the
    batch runner) end as usual: their threads and clients shut down on the way out."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except OSError:  # a closed pipe: nothing more reaches it
        pass
    os._exit(code)


if __name__ == "__main__":
    entry()
