"""Benchmark what a user feels: every stdlib style at 50,000 hairs, end to end, as a process.

    .venv/bin/python bench/styles.py [--hairs 50000] [--pause 3] [STYLE ...]

For each style (default: the whole standard library, `hairc styles`) it runs

    hairc build stdlib:STYLE --hairs 50000 -o OUT.hair

as a subprocess (kernels from the warm cache; one warm-up build first), and reports its wall
time and peak RSS, then compiles, grows and writes the style once more in a second child
process for the time of each stage (compile, head, scalp, depth map, lengths, sweeps, trace,
offsets, cluster, the collision pass after them, the write of the cyHair file), and the
output's points. This process stays small: a child's peak RSS counts the pages of the process
it was forked from.
The last columns set the cost per output point against Blender 4.5's hair node groups on
this machine (Generate, Curl, Clump and Noise: about 19 s for 50,000 strands of 300 points,
1.27 us a point, issue 12) and the target (at most 2 s a style, 3 s for the 273-current
Fig. 6(d)). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BLENDER_US_PER_POINT = 19.0 / (50_000 * 300) * 1e6  # issue 12's measurement
# the table's stage columns: the pipeline's timings (and the offset stage's parts) by name
COLUMNS = {
    "compile": "compile",
    "head": "head",
    "scalp": "scalp",
    "collision": "depth map",
    "shearing": "lengths",
    "sweeps": "sweeps",
    "trace": "trace",
    "offsets": "offsets",
    "cluster": "cluster",
    "collision pass": "collision pass",
    "write": "write",
}
TARGET_S = {"rollers": 3.0}  # the others: 2 s
HAIRC = Path(sys.executable).with_name("hairc")
PAUSE_HELP = (
    "seconds to wait before each build process (default 0: one right after another). This "
    "project's machines are virtual machines that hand memory freed back to their host about "
    "2 s later, and a page the host took back costs 3-10x as much to touch again: with a "
    "pause of 3 s each build starts as on a machine left idle, touching fresh pages"
)


def _process(
    style: str,
    hairs: int,
    out: Path,
    src: Path | None = None,
    pause: float = 0.0,
    file: Path | None = None,
    verb: str = "build",
) -> tuple[float, float]:
    """(wall seconds, peak RSS MiB) of one `hairc build` process (os.wait4: its own rusage):
    the installed `hairc`, or with `src` the hairc in that folder (first on PYTHONPATH, its
    own bytecode read; bench/compare.py); started `pause` seconds after the call (PAUSE_HELP).
    With `file` (a script or compiled IR, bench/floor.py) it builds that, as it is, instead
    of stdlib:STYLE at `hairs` hairs. `verb` "render" runs `hairc render` instead (`out` a
    picture)."""
    time.sleep(pause)
    if file is None:
        command = [verb, f"stdlib:{style}", "--hairs", str(hairs), "-o", str(out)]
    else:
        command = [verb, str(file), "-o", str(out)]
    env = None
    if src is None:
        argv = [str(HAIRC), *command]
    else:
        argv = [sys.executable, "-m", "hairc.cli", *command]
        env = {**os.environ, "PYTHONPATH": str(src)}
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    start = time.perf_counter()
    child = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    child.returncode = os.waitstatus_to_exitcode(status)
    err = child.stderr.read().decode() if child.stderr else ""
    if child.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} ({src or 'installed'}) failed:\n{err}")
    return wall, usage.ru_maxrss / 1024.0


def _stages(style: str, hairs: int) -> tuple[dict[str, float], int]:
    """Seconds per stage of compiling and growing the style, and its points: in a child
    process, so that this one stays small (a child forked from a large process would count
    the parent's pages in its peak RSS)."""
    import json

    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import styles; "
        "print(json.dumps(styles._stages_here(sys.argv[2], int(sys.argv[3]))))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent), style, str(hairs)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    stages, points = json.loads(done.stdout.strip().splitlines()[-1])
    return stages, points


def _stages_here(style: str, hairs: int) -> tuple[dict[str, float], int]:
    from hairc.compiler.pipeline import compile_target
    from hairc.runtime.export import output_format, write_groom
    from hairc.runtime.pipeline import grow

    start = time.perf_counter()
    compiled = compile_target(f"stdlib:{style}", settings=[f"hairs={hairs}"]).style
    compile_s = time.perf_counter() - start
    assert compiled is not None, style
    groom = grow(compiled)
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "x.hair")
        start = time.perf_counter()
        write_groom(groom, out, output_format(out, None))
        write_s = time.perf_counter() - start
    stages = {"compile": compile_s, **groom.timings, **groom.parts, "write": write_s}
    return stages, int(groom.strands.points.shape[0])


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("styles", nargs="*")
    parser.add_argument("--hairs", type=int, default=50_000)
    parser.add_argument("--pause", type=float, default=0.0, help=PAUSE_HELP)
    opts = parser.parse_args(argv)
    from hairc.compiler.resolve import stdlib_names

    styles = opts.styles or stdlib_names()
    print(f"# hairc build stdlib:STYLE --hairs {opts.hairs} -o x.hair, whole process "
          f"({os.cpu_count()} cores, {opts.pause:g} s pause before each); the stages' "
          "seconds from one more build in a process of its own")  # fmt: skip
    print("| style | points | process | peak RSS | " + " | ".join(COLUMNS.values())
          + " | us/point | Blender / hairc | target |")  # fmt: skip
    print("|---" * (len(COLUMNS) + 7) + "|")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "x.hair"
        _process(styles[0], 1000, out)  # warm the kernel cache and the file system
        for style in styles:
            wall, rss = _process(style, opts.hairs, out, pause=opts.pause)
            stages, points = _stages(style, opts.hairs)
            us = wall / points * 1e6
            target = TARGET_S.get(style, 2.0)
            cells = " | ".join(f"{stages.get(c, 0.0):.2f}" for c in COLUMNS)
            print(f"| {style} | {points / 1e6:.2f} M | {wall:.2f} s | {rss:.0f} MiB | {cells} "
                  f"| {us:.3f} | {BLENDER_US_PER_POINT / us:.1f}x | "
                  f"{'met' if wall <= target else f'{target:g} s'} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
