"""`hairc view FILE [--port N] [--no-browser]`: the groom in 3D in the browser, grown again
when the script, an import or a file it names changes.

A page on http://127.0.0.1:PORT/ (three.js, shipped in static/three with its licence) draws the
strands as lines over the shaded head: the hair colour with the renderer's per-strand jitter,
the widths the renderer gives them (root to tip, scaled by `coverage_hairs` as the renderer
scales them; drawn at least a pixel wide), the style's camera, lights and background; drag to
orbit, scroll to zoom, and a slider for how many strands the browser draws (the server sends
that many, spread evenly). The page reloads the groom when the server's event stream says it
changed, and shows a script's errors over the last good groom (server.py: what is served, and
nothing else).

Exit status: 0 when stopped (Ctrl-C); 2 for a wrong command line, as a port in use; 3 when the
server cannot start."""

from __future__ import annotations

import argparse
import errno
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from ... import cli
from .. import watch

DEFAULT_PORT = 8765


def add_parser(sub: Any, add_compile_options: Callable[[argparse.ArgumentParser], None]) -> None:
    p = sub.add_parser(
        "view",
        help="show the groom in 3D in the browser, reloading as the script changes",
        description="Grow FILE and serve a page on 127.0.0.1 that draws it in 3D (three.js): "
        "drag to orbit, scroll to zoom, a slider for the strands drawn. The groom is grown "
        "again whenever the script, an import or a file it names is saved, and the page "
        "reloads it; errors show on the page and in the terminal. Ctrl-C stops.",
    )
    p.add_argument("file", metavar="FILE", help="a .hair script or a saved NAME.ir.json")
    p.add_argument(
        "--port",
        type=cli._count(0, 65535, "--port"),
        default=DEFAULT_PORT,
        help="the port on 127.0.0.1 (default: %(default)s; 0: any free port)",
    )
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument(
        "--preview", action="store_true", help="grow 3,000 hairs (before any --hairs or --set)"
    )
    watch.add_hidden_options(p)
    add_compile_options(p)


class Session:
    """The viewed script: each `build()` compiles and grows it through one stage cache and
    publishes the groom (or the errors) to the server's state."""

    def __init__(self, opts: argparse.Namespace, state: Any):
        from ...runtime.stage_cache import StageCache

        self.opts = opts
        self.state = state
        self.settings = watch.settings_of(opts)
        self.cache = StageCache()
        self.last = watch.Build(cli.EXIT_OK, inputs={os.path.abspath(opts.file)})
        self.last_hash: str | None = None

    def build(self) -> watch.Build:
        from ...errors import HaircRuntimeError, InputError
        from ...ir import content_hash
        from ...runtime.pipeline import grow, render_settings
        from .server import Groom, describe

        t0 = time.perf_counter()
        build = watch.compile_script(self.opts, self.settings, self.last.inputs)
        self.last = build
        if build.stale():  # saved again while it was read: the caller reads it again
            return build
        sys.stderr.write(build.report)
        if build.style is None:
            self.state.publish(None, {}, build.report)
            watch._say(f"{self.opts.file}: errors (shown on the page); watching")
            return build
        digest = content_hash(build.style)
        if digest == self.last_hash:
            self.state.publish(None, {}, "")
            watch._say(f"{self.opts.file}: the style did not change")
            return build
        try:
            groom = grow(build.style, cache=self.cache)
            shown = Groom(groom)
        except (InputError, HaircRuntimeError) as exc:
            if isinstance(exc, InputError):
                build.report = watch.input_error_text(build, exc)
            else:
                build.report = exc.render() + "\n"
            sys.stderr.write(build.report)
            build.status = cli.EXIT_SCRIPT if isinstance(exc, InputError) else cli.EXIT_IO
            self.state.publish(None, {}, build.report)
            return build
        meta = describe(build.style, render_settings(groom))
        meta["hash"] = digest[:12]
        self.state.publish(shown, meta, "")
        self.last_hash = digest
        ran = ", ".join(s for s in self.cache.runs if s != "render") or "nothing"
        watch._say(
            f"{self.opts.file}: {shown.count} strands in {time.perf_counter() - t0:.2f} s "
            f"(hash {digest[:12]}; stages run so far: {ran})"
        )
        return build


def run(opts: argparse.Namespace) -> int:
    from .server import State, ViewServer

    try:
        watch.check_ir_options(opts)
    except cli._Exit as stop:
        return stop.code
    state = State()
    try:
        server = ViewServer(opts.port, state)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            sys.stderr.write(
                f"hairc: error: port {opts.port} on 127.0.0.1 is in use; choose another with "
                "--port N (--port 0: any free port)\n"
            )
            return cli.EXIT_USAGE
        sys.stderr.write(f"hairc: error: cannot serve on port {opts.port}: {exc.strerror}\n")
        return cli.EXIT_IO
    url = f"http://127.0.0.1:{server.server_address[1]}/"
    thread = threading.Thread(target=server.serve_forever, name="hairc-view", daemon=True)
    thread.start()
    session = Session(opts, state)
    bounds = watch.Bounds(opts)
    try:
        watch._say(f"serving {url} (Ctrl-C stops)")
        session.build()
        if not opts.no_browser:
            import webbrowser

            threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()
        watch.follow(session, bounds)
    except KeyboardInterrupt:
        pass
    except FileNotFoundError:
        sys.stderr.write(f"hairc: error: cannot watch {opts.file}: its folder does not exist\n")
        return cli.EXIT_SCRIPT
    finally:
        state.close()
        server.shutdown()
        server.server_close()
    watch._say("stopped serving")
    return cli.EXIT_OK
