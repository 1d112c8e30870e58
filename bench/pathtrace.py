"""Benchmark the path tracer against the built-in renderer: `hairc render` as a whole process.

    .venv/bin/python bench/pathtrace.py [--style stdlib:default] [--hairs 50000] [--spp 32]
                                        [--size 1024] [--repeat 1] [--out out/bench]

Runs, --repeat times each, `hairc render STYLE --hairs N -o OUT/builtin.png` (the built-in
renderer, the baseline) and the same with `--engine mitsuba --spp S -o OUT/mitsuba.png`, each
in a fresh process (the cost a user sees: import, compile, grow, render, write), and prints
the wall time, the CPU time and the peak RSS of each, and the path tracer's ratio to the
baseline. Then, in this process, one path-traced frame split into its stages (writing the
curve and mesh files, Mitsuba's load and BVH build, path tracing) with the groom's size.
The pictures are left in OUT to look at. --size changes render.size (default: the style's).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(args: list[str]) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds, peak RSS bytes) of one `hairc` process (its own rusage)."""
    with tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        child = subprocess.Popen([sys.executable, "-m", "hairc.cli", *args],
                                 stdout=subprocess.DEVNULL, stderr=err)  # fmt: skip
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - start
        child.returncode = os.waitstatus_to_exitcode(status)
        if child.returncode != 0:
            err.seek(0)
            message = err.read().decode(errors="replace")
            raise SystemExit(f"hairc {' '.join(args)} failed ({child.returncode}):\n{message}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024  # ru_maxrss: KiB


def _stages(style_name: str, hairs: int, spp: int, size: int | None) -> None:
    from hairc.compiler.pipeline import compile_target
    from hairc.runtime.pipeline import grow, scalp_face_colours
    from hairc.runtime.render import mitsuba
    from hairc.runtime.streams import stage

    settings = [f"hairs={hairs}"] + ([f"render.size=({size}, {size})"] if size else [])
    style = compile_target(style_name, settings=settings).style
    assert style is not None
    t0 = time.perf_counter()
    groom = grow(style)
    grown = time.perf_counter() - t0
    stats: dict[str, float] = {}
    t0 = time.perf_counter()
    mitsuba.render(groom.strands, groom.head, style.render, stage(style.seed, "render"),
                   spp=spp, face_colours=scalp_face_colours(style, groom.head, groom.centroid),
                   stats=stats)  # fmt: skip
    total = time.perf_counter() - t0
    s = groom.strands
    print(f"\nin one process: {s.count} strands, {s.points.shape[0]} vertices, "
          f"{style.render.width}x{style.render.height}, {spp} spp")  # fmt: skip
    print(f"  grow                       {grown:8.2f} s")
    for name, seconds in stats.items():
        print(f"  {name:<26} {seconds:8.2f} s")
    print(f"  path tracer, all           {total:8.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--style", default="stdlib:default")
    parser.add_argument("--hairs", type=int, default=50_000)
    parser.add_argument("--spp", type=int, default=None, help="default: the engine's")
    parser.add_argument("--size", type=int, default=None, help="render.size (square)")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--out", default="out/bench")
    parser.add_argument("--no-stages", action="store_true", help="skip the in-process split")
    opts = parser.parse_args()
    from hairc.ir.limits import DEFAULT_SPP

    spp = opts.spp or DEFAULT_SPP
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    common = [opts.style, "--hairs", str(opts.hairs)]
    if opts.size:
        common += ["--set", f"render.size=({opts.size}, {opts.size})"]
    runs = {
        "builtin": ["render", *common, "-o", str(out / "builtin.png")],
        "mitsuba": ["render", *common, "--engine", "mitsuba", "--spp", str(spp),
                    "-o", str(out / "mitsuba.png")],
    }  # fmt: skip
    print(f"{opts.style}, {opts.hairs} hairs, {os.cpu_count()} cores; mitsuba at {spp} spp")
    print(f"{'engine':<10} {'wall s':>8} {'CPU s':>8} {'peak RSS':>10} {'x builtin':>10}")
    best: dict[str, float] = {}
    for name, args in runs.items():
        for _ in range(opts.repeat):
            wall, cpu, rss = _run(args)
            best[name] = min(best.get(name, wall), wall)
            ratio = wall / best["builtin"]
            print(f"{name:<10} {wall:8.2f} {cpu:8.2f} {rss / 2**20:7.0f} MiB {ratio:9.1f}x")
    print(f"pictures in {out}/")
    if not opts.no_stages:
        _stages(opts.style, opts.hairs, spp, opts.size)


if __name__ == "__main__":
    main()
