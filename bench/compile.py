"""Compile-time figures (issue: the language): `hairc check` of every stdlib style, measured
after import, and the CLI's start-up (`hairc --version`) in a fresh process.

    .venv/bin/python bench/compile.py

Prints a table; the targets are < 50 ms per style and < 300 ms start-up. Per style: the first
compile in the process, then the median and the worst of 15 recompiles of the unchanged
files (their parses kept: `parse.PARSED_KEPT`, as `hairc watch` recompiles a script whose
imports did not change), the median of 15 with every file parsed anew (as after an edit
of each file the style reads), and the median of 15 with nothing kept in the process but the
standard library's parses read from the disk (`parse._stored`, as a new process reads
them)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time


def main() -> int:
    t0 = time.perf_counter()
    from hairc.compiler import parse
    from hairc.compiler.pipeline import compile_target
    from hairc.compiler.resolve import stdlib_names

    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    parse._parser()  # the LALR tables (lark caches them on disk)
    t_parser = time.perf_counter() - t0

    print(
        f"import hairc.compiler: {t_import * 1000:.1f} ms; parser tables: {t_parser * 1000:.1f} ms"
    )
    print(f"{'style':<18} {'first ms':>9} {'median ms':>10} {'max ms':>8} {'parsed anew ms':>15}"
          f" {'from disk ms':>13}")  # fmt: skip
    stored = parse._stored
    worst = 0.0
    for name in stdlib_names():
        t0 = time.perf_counter()
        result = compile_target(f"stdlib:{name}", all_styles=True)
        first = time.perf_counter() - t0
        assert result.ok, result.diagnostics
        runs = []
        for _ in range(15):
            t0 = time.perf_counter()
            compile_target(f"stdlib:{name}", all_styles=True)
            runs.append(time.perf_counter() - t0)
        anew, disk = [], []
        for _ in range(15):
            parse._PARSED.clear()
            parse._stored = lambda file, text: None
            t0 = time.perf_counter()
            compile_target(f"stdlib:{name}", all_styles=True)
            anew.append(time.perf_counter() - t0)
            parse._stored = stored
            parse._PARSED.clear()
            t0 = time.perf_counter()
            compile_target(f"stdlib:{name}", all_styles=True)
            disk.append(time.perf_counter() - t0)
        worst = max(worst, first, max(runs))
        print(f"{name:<18} {first * 1000:9.1f} {statistics.median(runs) * 1000:10.1f} "
              f"{max(runs) * 1000:8.1f} {statistics.median(anew) * 1000:15.1f} "
              f"{statistics.median(disk) * 1000:13.1f}")  # fmt: skip

    starts = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hairc.cli", "--version"], check=True,
                       capture_output=True)  # fmt: skip
        starts.append(time.perf_counter() - t0)
    print(f"hairc --version: median {statistics.median(starts) * 1000:.0f} ms "
          f"(max {max(starts) * 1000:.0f} ms)")  # fmt: skip
    print(f"worst compile: {worst * 1000:.1f} ms (target < 50 ms); "
          f"start-up target < 300 ms")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
