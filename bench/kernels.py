"""What the first run on a fresh machine spends compiling, kernel by kernel.

    .venv/bin/python bench/kernels.py [--style stdlib:default] [--build]

Runs `hairc render STYLE --hairs 200` (a 256x256 frame; with --build, `hairc build STYLE
--hairs 200 -o x.hair`) in a child process with an empty kernel cache (HAIRC_CACHE_DIR in a
temporary folder), timing it as a user would wait for the first picture, and lists each
kernel's compile seconds in that process (numba's "numba:compile" events, inclusive of the
kernels it calls, the worst first; the second process that compiles the later stages'
kernels beside it, jit.CompileAhead, is not listed); then the same command again, the cache
now full, for the seconds a warm run takes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, sys, time
from numba.core import event

seconds = {}


class Timer(event.Listener):
    def on_start(self, ev):
        self.t = getattr(self, "t", {})
        self.t[id(ev.data["dispatcher"])] = time.perf_counter()

    def on_end(self, ev):
        d = ev.data["dispatcher"]
        f = d.py_func
        name = f"{f.__module__}.{f.__qualname__}"
        seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - self.t.pop(id(d))


event.register("numba:compile", Timer())
from hairc.cli import main

code = main(sys.argv[1:])
json.dump(seconds, open(sys.argv[0] + ".json", "w"))
sys.exit(code)
"""


def run(cache: str, style: str, out: str, build: bool) -> tuple[float, dict[str, float]]:
    env = dict(os.environ, HAIRC_CACHE_DIR=cache)
    script = os.path.join(cache, "child.py")
    with open(script, "w") as f:
        f.write(CHILD)
    if build:
        cmd = [sys.executable, script, "build", style, "--hairs", "200", "-o", out]
    else:
        cmd = [sys.executable, script, "render", style, "--hairs", "200", "-o", out,
               "--set", "render.size=(256, 256)"]  # fmt: skip
    t = time.perf_counter()
    subprocess.run(cmd, env=env, check=True)
    wall = time.perf_counter() - t
    with open(script + ".json") as f:
        return wall, json.load(f)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--style", default="stdlib:default")
    ap.add_argument("--top", type=int, default=12)
    ap.add_argument("--build", action="store_true", help="time hairc build instead of render")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as cache:
        out = os.path.join(cache, "first.hair" if args.build else "first.png")
        cold, seconds = run(cache, args.style, out, args.build)
        warm, again = run(cache, args.style, out, args.build)
    total = sum(seconds.values())
    command = "build" if args.build else "render"
    print(f"hairc {command} {args.style} --hairs 200, empty kernel cache: {cold:.1f} s "
          f"({len(seconds)} kernels compiled, {total:.1f} s of compiling)")  # fmt: skip
    print(f"the same, cache full: {warm:.2f} s ({len(again)} compiled)")
    print()
    print("| kernel | compile s |")
    print("| --- | --- |")
    for name, s in sorted(seconds.items(), key=lambda kv: -kv[1])[: args.top]:
        print(f"| `{name.removeprefix('hairc.runtime.')}` | {s:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
