"""`hairc watch FILE [-o preview.png]`: compile and render again whenever the script, a script
it imports, or a mesh, sweep or painted map it names changes.

The files are watched by `watchfiles` (the operating system's change notifications: inotify,
FSEvents, ReadDirectoryChangesW), on the folders that hold them, so an editor that saves by
writing a new file and renaming it over the old one is seen too. Each build goes through one
`StageCache` (runtime/stage_cache.py): a render setting re-renders without growing, a curl
re-runs the offsets and the render, a field re-traces; the picture is the one `hairc render`
writes, byte for byte. It is written atomically (a viewer never reads half a PNG). A script
with errors prints the diagnostics `hairc check` prints, keeps the last good picture, and the
watch goes on.

Exit status: that of the last build (0, 1 for a script with errors, 3 for a runtime failure)
when the watch ends (Ctrl-C); 2 for a wrong command line, 3 when the output's folder is
missing at the start."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from .. import cli

PREVIEW = ["hairs=3000", "render.size=(512, 512)"]  # --preview: issue 13's preview settings
STEP_MS = 30  # a burst of writes quieter than this is one change


def add_parser(sub: Any, add_compile_options: Callable[[argparse.ArgumentParser], None]) -> None:
    p = sub.add_parser(
        "watch",
        help="render a script again every time it, an import or a file it names changes",
        description="Compile and render FILE, then again whenever it, a script it imports, or "
        "a mesh, sweep or painted map it names is saved. Only the stages whose inputs changed "
        "run again (a render setting does not re-grow the hair). Errors are printed as "
        "`hairc check` prints them and the watch goes on; Ctrl-C stops it.",
    )
    p.add_argument("file", metavar="FILE", help="a .hair script or a saved NAME.ir.json")
    p.add_argument(
        "-o", "--output", default="preview.png", help="the picture (default: %(default)s)"
    )
    p.add_argument(
        "--preview",
        action="store_true",
        help="preview settings: 3,000 hairs at 512x512 (before any --hairs or --set)",
    )
    add_hidden_options(p)
    add_compile_options(p)


def add_hidden_options(p: argparse.ArgumentParser) -> None:
    """For tests and benchmarks: bounds on a loop that otherwise runs until Ctrl-C."""
    p.add_argument("--max-events", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--exit-after", type=float, default=None, help=argparse.SUPPRESS)


def settings_of(opts: argparse.Namespace) -> list[str]:
    return (PREVIEW if getattr(opts, "preview", False) else []) + cli._settings(opts)


# ---------------------------------------------------------------- watching files
def _stamp(path: str) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def changes(
    inputs: Callable[[], set[str]], stop: Callable[[], bool], tick_ms: int = 200
) -> Iterator[set[str] | None]:
    """Yield the set of inputs (absolute, real paths) that changed, each time some do; an empty
    set every `tick_ms` without changes (so the caller can stop: `stop()` ends it), and None
    once the watcher is in place, each time it is set up (a change made before then is the
    caller's to look for). `inputs()` is asked again after every change, so an import added
    to the script is watched from then on. The folders holding the inputs are watched, not the
    files, so a file replaced by a rename is seen."""
    import watchfiles

    while not stop():
        watched = {os.path.realpath(p) for p in inputs()}
        folders = sorted({os.path.dirname(p) for p in watched if os.path.isdir(os.path.dirname(p))})
        if not folders:
            raise FileNotFoundError("no folder to watch")

        def wanted(_change: Any, path: str, watched: set[str] = watched) -> bool:
            return os.path.realpath(path) in watched

        armed = False
        for batch in watchfiles.watch(
            *folders,
            watch_filter=wanted,
            step=STEP_MS,
            rust_timeout=tick_ms,
            yield_on_timeout=True,
            recursive=False,
            raise_interrupt=True,
        ):
            if stop():
                return
            if not armed:  # the first answer comes from a watcher in place
                armed = True
                yield None
            if not batch:
                yield set()
                continue
            yield {os.path.realpath(path) for _, path in batch}
            if {os.path.realpath(p) for p in inputs()} != watched:
                break  # watch the new set of files


# ---------------------------------------------------------------- one build
@dataclass
class Build:
    """What one build of the script gave: its exit status, the style (None when the script
    has errors), and the files it read."""

    status: int
    style: Any = None
    inputs: set[str] = field(default_factory=set)
    stamps: dict[str, tuple[int, int] | None] = field(default_factory=dict)
    seconds: float = 0.0
    report: str = ""  # the diagnostics, as printed
    files: list[Any] = field(default_factory=list)  # compiler.pipeline.FileRef: where named
    sources: Any = None  # the SourceCache the diagnostics point into

    def stale(self) -> bool:
        """Did an input change after the build began reading it?"""
        return any(_stamp(p) != s for p, s in self.stamps.items())


def compile_script(opts: argparse.Namespace, settings: list[str], known: set[str]) -> Build:
    """Compile FILE; its diagnostics, as `hairc check` prints them, in `report` (printed by the
    caller once it knows the file did not change meanwhile). `known`: the files of the last
    build, kept watched while the script does not compile (an import may be what broke)."""
    from ..compiler.pipeline import compile_target
    from ..diagnostics import render_all

    script = os.path.abspath(opts.file)
    stamps = {p: _stamp(p) for p in {script, *known}}
    if cli.is_ir_file(opts.file):
        return read_ir(opts.file, stamps)
    result = compile_target(opts.file, style=opts.style, settings=settings)
    report = render_all(result.diagnostics, result.sources) if result.diagnostics else ""
    inputs = {os.path.abspath(p) for p in result.inputs} | {script}
    for p in inputs - stamps.keys():
        stamps[p] = _stamp(p)
    if result.style is None:
        return Build(cli._failure(result), None, inputs | known, stamps, report=report)
    return Build(cli.EXIT_OK, result.style, inputs, stamps, 0.0, report, result.files,
                 result.sources)  # fmt: skip


def read_ir(path: str, stamps: dict[str, tuple[int, int] | None]) -> Build:
    """A saved IR (NAME.ir.json) read as `hairc render` reads it; its mesh and sweep watched."""
    from ..compiler.resolve import read_source
    from ..diagnostics import Diagnostics, SourceCache, render_all
    from ..ir import IRError, from_json

    diags, sources = Diagnostics(), SourceCache()
    found = read_source(path, diags)
    style, report = None, ""
    if found is None:
        report = render_all(diags.sorted(), sources)
    else:
        try:
            style = from_json(found[1], found[0])
        except IRError as exc:
            sources.add(found[0], exc.text)
            report = render_all([exc.diagnostic], sources)
    inputs = {os.path.abspath(path), *([] if style is None else cli._ir_files(style))}
    for p in inputs - stamps.keys():
        stamps[p] = _stamp(p)
    status = cli.EXIT_OK if style is not None else cli.EXIT_SCRIPT
    return Build(status, style, inputs, stamps, report=report, sources=sources)


def input_error_text(build: Build, exc: Any) -> str:
    """A mesh, sweep or map that cannot be read, at the string that names it (as `check`)."""
    from ..diagnostics import Diagnostic, render_all

    spans = {f.path: f.span for f in build.files}
    span = spans.get(exc.path or "")
    if span is None:
        return exc.render() + "\n"
    return render_all([Diagnostic(exc.code, exc.message, span, exc.hint)], build.sources)


class Session:
    """The watched script: each `build()` compiles it and renders the picture through the
    session's stage cache."""

    def __init__(self, opts: argparse.Namespace):
        from ..runtime.stage_cache import StageCache

        self.opts = opts
        self.settings = settings_of(opts)
        self.cache = StageCache()
        self.last: Build = Build(cli.EXIT_OK, inputs={os.path.abspath(opts.file)})
        self.last_hash: str | None = None

    def build(self) -> Build:
        from ..errors import HaircRuntimeError, InputError
        from ..ir import content_hash
        from ..runtime.image_io import write_image
        from ..runtime.pipeline import grow, image_metadata, render_groom
        from ..runtime.render import check_render_settings

        t0 = time.perf_counter()
        build = compile_script(self.opts, self.settings, self.last.inputs)
        self.last = build
        if build.stale():  # saved again while it was read (half-written?): the caller reads again
            return build
        sys.stderr.write(build.report)
        if build.style is None:
            _say(f"{self.opts.file}: errors; the picture is left as it was; watching")
            return build
        style = build.style
        out = self.opts.output
        if any(os.path.realpath(p) == os.path.realpath(out) for p in build.inputs):
            sys.stderr.write(f"hairc: error: refusing to write {out}: it is an input\n")
            build.status = cli.EXIT_USAGE
            return build
        digest = content_hash(style)
        if digest == self.last_hash and os.path.exists(out):
            _say(f"{out}: the style did not change")
            return build
        runs = dict(self.cache.runs)
        try:
            t1 = time.perf_counter()
            check_render_settings(style.render)
            groom = grow(style, cache=self.cache)
            t2 = time.perf_counter()
            image = render_groom(groom, self.cache)
            t3 = time.perf_counter()
            write_image(out, image, image_metadata(style))
        except InputError as exc:
            build.report = input_error_text(build, exc)
            sys.stderr.write(build.report)
            build.status = cli.EXIT_SCRIPT
            return build
        except HaircRuntimeError as exc:
            build.report = exc.render() + "\n"
            sys.stderr.write(build.report)
            build.status = cli.EXIT_IO
            return build
        t4 = time.perf_counter()
        self.last_hash = digest
        build.seconds = t4 - t0
        ran = [s for s in self.cache.runs if self.cache.runs[s] > runs.get(s, 0)]
        grown = ", ".join(f"{s} {groom.timings[s]:.2f}" for s in ran if s in groom.timings)
        _say(
            f"{out}: {style.hairs} hairs in {t4 - t0:.2f} s (compile {t1 - t0:.2f}"
            + (f", {grown}" if grown else "")
            + (f", render {t3 - t2:.2f}" if "render" in ran else "")
            + f", write {t4 - t3:.2f}); ran: {', '.join(ran) or 'nothing'}"
        )
        return build


def _say(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


# ---------------------------------------------------------------- the loop
class Bounds:
    """--max-events and --exit-after: the loop's ends in tests (none: until Ctrl-C)."""

    def __init__(self, opts: argparse.Namespace):
        self.events = 0
        self.max_events = opts.max_events
        self.deadline = None if opts.exit_after is None else time.monotonic() + opts.exit_after

    def done(self) -> bool:
        over_time = self.deadline is not None and time.monotonic() >= self.deadline
        return over_time or (self.max_events is not None and self.events >= self.max_events)


def check_ir_options(opts: argparse.Namespace) -> None:
    """A saved IR takes no compile options (as in `hairc render`): exit 2."""
    if cli.is_ir_file(opts.file) and (opts.style or settings_of(opts)):
        sys.stderr.write(
            f"hairc: error: {opts.file} is compiled IR: --style, --set, --hairs, --seed and "
            "--preview apply to scripts (compile the script with them instead)\n"
        )
        raise cli._Exit(cli.EXIT_USAGE)


def follow(session: Any, bounds: Bounds) -> None:
    """Build `session` again (`session.build()`) each time one of its last build's inputs
    (`session.last`) changes, until `bounds` says stop (or Ctrl-C)."""
    said = False
    for changed in changes(lambda: session.last.inputs, bounds.done):
        if changed is None:  # watching now: was anything saved before?
            if not said:
                _say(f"watching {len(session.last.inputs)} file(s) for changes; Ctrl-C stops")
                said = True
            if not session.last.stale():
                continue
        elif not changed:
            continue
        build = session.build()
        while build.stale():  # saved again while it built
            build = session.build()
        bounds.events += 1


def run(opts: argparse.Namespace) -> int:
    from ..runtime.image_io import check_image_path

    try:
        cli._binary_output(opts)
        check_ir_options(opts)
        cli._runtime(check_image_path, opts.output)
    except cli._Exit as stop:
        return stop.code
    session = Session(opts)
    bounds = Bounds(opts)
    try:
        build = session.build()
        while build.stale():  # saved again while it built
            build = session.build()
        if build.status == cli.EXIT_USAGE:
            return build.status
        follow(session, bounds)
        return session.last.status
    except KeyboardInterrupt:
        _say("stopped watching")
        return session.last.status
    except FileNotFoundError:
        sys.stderr.write(f"hairc: error: cannot watch {opts.file}: its folder does not exist\n")
        return cli.EXIT_SCRIPT
    except OSError as exc:
        sys.stderr.write(f"hairc: error: cannot watch {opts.file}: {exc.strerror or exc}\n")
        return cli.EXIT_IO
