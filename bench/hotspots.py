"""Where the kernels spend their time: Linux `perf` samples attributed to hairc's kernels, the
functions inside them and their source lines.

    .venv/bin/python bench/hotspots.py [--style braid] [--hairs 50000] [--repeat 2]
    .venv/bin/python bench/hotspots.py --render [--strands 50000]   # bench/render.py's frame

Needs `perf` (Debian: `apt-get install linux-perf`). A child process grows the style (or renders
bench/render.py's synthetic groom at its target settings) once to compile its kernels, with
numba's debug info (NUMBA_DEBUGINFO=1) and an empty kernel cache of its own (a temporary
HAIRC_CACHE_DIR: a kernel loaded from the cache keeps no object code to map), writes each
kernel's object code and the address every function in it was loaded at, then runs the work
`--repeat` times more; `perf record` samples it at 1999 Hz. Each sample in JIT code is mapped to
the kernel, the function (an inlined helper has none of its own: its lines show under its
caller's) and, by `addr2line` on the kernel's object, the source line. Prints a Markdown table
of the shares by library (libm: the transcendental functions the kernels call; libpython: the
interpreter between kernels), by kernel function, and the hottest source lines.

The compile under debug info takes as long as a first run (about a minute); the figures are
shares of the samples, not seconds (debug info may change the code a little: time with
bench/styles.py or bench/render.py). A sample's line is where the instruction came from after
LLVM's optimisation: a line of an expensive instruction's neighbour often carries its cost.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "hairc" / "runtime"

CHILD = r"""
import json, subprocess, sys, time
work, folder, repeat = sys.argv[1], sys.argv[2], int(sys.argv[3])
modules = ["trace", "collision", "offset", "cluster", "noise", "scalp", "colour", "bounds",
           "shearing", "render.frame", "render.shadows", "render.raster", "render.shading",
           "render.composite"]
if work == "render":
    sys.path.insert(0, sys.argv[5])
    from render import sphere_mesh, synthetic_groom, target_settings
    from hairc.runtime.render import render
    groom, head = synthetic_groom(int(sys.argv[4]), 300), sphere_mesh()
    def once():
        render(groom, head, target_settings(), seed=7)
else:
    from hairc.compiler.pipeline import compile_target
    from hairc.runtime import pipeline
    style = compile_target("stdlib:" + work, settings=["hairs=" + sys.argv[4]]).style
    def once():
        pipeline.grow(style)
once()  # compiles: every kernel's object code is in memory
import importlib
from numba.core.registry import CPUDispatcher
functions, objects = [], 0
for name in modules:
    module = importlib.import_module("hairc.runtime." + name)
    for attr in dir(module):
        kernel = getattr(module, attr)
        if not isinstance(kernel, CPUDispatcher) or kernel.__module__ != module.__name__:
            continue
        for cres in kernel.overloads.values():
            library = cres.library
            try:
                obj = library.serialize_using_object_code()[2][0]
            except RuntimeError:  # loaded from a cache: no object code
                continue
            path = f"{folder}/{name}.{attr}.{objects}.o"
            objects += 1
            with open(path, "wb") as f:
                f.write(obj)
            table = subprocess.run(["objdump", "-t", path], capture_output=True, text=True)
            for line in table.stdout.splitlines():
                parts = line.split()
                if len(parts) >= 6 and parts[2] == "F":
                    symbol = parts[-1]
                    try:
                        address = library.get_pointer_to_function(symbol)
                    except Exception:
                        address = 0
                    if address:
                        functions.append([address, int(parts[4], 16), int(parts[0], 16), path,
                                          symbol, module.__name__ + "." + attr])
with open(folder + "/functions.json", "w") as f:
    json.dump(functions, f)
start = time.clock_gettime(time.CLOCK_MONOTONIC)
for _ in range(repeat):
    once()
end = time.clock_gettime(time.CLOCK_MONOTONIC)
with open(folder + "/window.json", "w") as f:
    json.dump([start, end], f)
print(f"{repeat} runs: {end - start:.2f} s", flush=True)
"""


def _demangle(symbol: str) -> str:
    """numba's mangled name (_ZN<len><name>...<ABI tags, argument types>), shortened to
    module.function past hairc.runtime."""
    names, k = [], symbol.find("_ZN") + 3
    while k > 2 and k < len(symbol) and symbol[k].isdigit():
        j = k
        while symbol[j].isdigit():
            j += 1
        names.append(symbol[j : j + int(symbol[k:j])])
        k = j + int(symbol[k:j])
    if not names:
        return symbol[:60]
    if names[0] == "cpython":
        names = names[1:]
    name = ".".join(names)
    return name[len("hairc.runtime.") :] if name.startswith("hairc.runtime.") else name


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--style", default="braid", help="the stdlib style to grow (default braid)")
    ap.add_argument("--hairs", type=int, default=50_000)
    ap.add_argument("--render", action="store_true", help="bench/render.py's frame instead")
    ap.add_argument("--strands", type=int, default=50_000, help="with --render")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--lines", type=int, default=25, help="source lines to list")
    args = ap.parse_args(argv)
    if shutil.which("perf") is None:
        print("bench/hotspots.py needs Linux perf (apt-get install linux-perf)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as folder:
        env = dict(os.environ, NUMBA_DEBUGINFO="1", HAIRC_CACHE_DIR=f"{folder}/cache")
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
        work = "render" if args.render else args.style
        count = args.strands if args.render else args.hairs
        data = f"{folder}/perf.data"
        child = [sys.executable, "-c", CHILD, work, folder, str(args.repeat), str(count),
                 str(ROOT / "bench")]  # fmt: skip
        record = ["perf", "record", "-q", "-k", "CLOCK_MONOTONIC", "-F", "1999", "-o", data]
        run = subprocess.run([*record, *child], env=env)
        if run.returncode != 0:
            print(f"bench/hotspots.py: the child failed ({run.returncode})", file=sys.stderr)
            return 1
        script = subprocess.run(["perf", "script", "-i", data, "-F", "time,ip,dso"],
                                capture_output=True, text=True, check=True)  # fmt: skip
        functions = sorted(json.loads(Path(folder, "functions.json").read_text()))
        window = json.loads(Path(folder, "window.json").read_text())
        _report(script.stdout, functions, window, args.lines)
    return 0


def _report(samples: str, functions: list, window: list[float], lines: int) -> None:
    """The tables, of the samples taken while the child ran the work after compiling it
    (`window`: CLOCK_MONOTONIC seconds)."""
    starts = [f[0] for f in functions]
    by_dso: collections.Counter[str] = collections.Counter()
    by_function: collections.Counter[tuple[str, str]] = collections.Counter()
    hits: dict[str, collections.Counter[int]] = collections.defaultdict(collections.Counter)
    total = 0
    for row in samples.splitlines():
        parts = row.split()
        if len(parts) < 3 or not window[0] <= float(parts[0].rstrip(":")) <= window[1]:
            continue
        total += 1
        parts = parts[1:]
        dso = parts[1].strip("()")
        if "perf-" in dso and dso.endswith(".map"):  # JIT code
            ip = int(parts[0], 16)
            k = bisect.bisect_right(starts, ip) - 1
            if k >= 0 and ip < functions[k][0] + functions[k][1]:
                address, _, offset, path, symbol, kernel = functions[k]
                by_dso["hairc's kernels"] += 1
                by_function[(kernel.replace("hairc.runtime.", ""), symbol)] += 1
                hits[path][offset + ip - address] += 1
            else:
                by_dso["other JIT code (numba's own)"] += 1
        else:
            by_dso[Path(dso).name.split(".so")[0] if dso.startswith("/") else dso] += 1
    print(f"{total} samples in {window[1] - window[0]:.2f} s\n\n| where | share |\n|---|---|")
    for name, n in by_dso.most_common(8):
        print(f"| {name} | {100 * n / total:.1f} % |")
    print("\n| kernel | function | share |\n|---|---|---|")
    for (kernel, symbol), n in by_function.most_common(15):
        print(f"| {kernel} | {_demangle(symbol)} | {100 * n / total:.1f} % |")
    by_line: collections.Counter[str] = collections.Counter()
    for path, counter in hits.items():
        offsets = sorted(counter)
        found = subprocess.run(["addr2line", "-e", path, "-j", ".ltext", *map(hex, offsets)],
                               capture_output=True, text=True).stdout.splitlines()  # fmt: skip
        for offset, where in zip(offsets, found, strict=False):
            by_line[where.replace(str(SRC) + "/", "")] += counter[offset]
    print("\n| source line | share | code |\n|---|---|---|")
    sources: dict[str, list[str]] = {}
    for where, n in by_line.most_common(lines):
        file, _, number = where.rpartition(":")
        code = ""
        if number.isdigit() and (SRC / file).exists():
            if file not in sources:
                sources[file] = (SRC / file).read_text().splitlines()
            code = sources[file][int(number) - 1].strip()
        print(f"| {where} | {100 * n / total:.1f} % | `{code[:70]}` |")


if __name__ == "__main__":
    raise SystemExit(main())
