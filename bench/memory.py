"""Benchmark what touching memory costs on this machine: anonymous pages and the page cache.

    .venv/bin/python bench/memory.py [--mib 1024] [--file-mib 631] [--pause 4]

This project's machines are virtual machines whose memory balloon reports free pages to the
host (virtio-balloon free page reporting): memory a process frees goes back to the host about
2 s later, and a page the host took back costs a fault in the host to touch again. Each row
is one fresh child process (so that nothing of this one's memory is reused), started after
`--pause` seconds:

- anonymous memory, MIB MiB written once as numpy allocates it (transparent huge pages where
  numpy asks for them, `madvise`), then on 4 KiB pages (NUMPY_MADVISE_HUGEPAGE=0), then freed
  and written again at once (the pages the process just gave back), then written again in
  place (mapped already: the memory's own speed);
- the page cache: a new FILE-MIB MiB file written next to this checkout with its blocks
  reserved (hairc's `files.reserve`), in one write(2) and in pieces of 2 MiB down to 64 KiB
  (Linux 6.x fills a write's new pages with folios as large as the write, up to 2 MiB).

Prints a Markdown table of seconds per row (the faster of --rounds runs).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_ANON = """
import sys, time
import numpy as np
n = int(sys.argv[1]) << 20
t = time.perf_counter(); a = np.empty(n // 8); a.fill(1.0); fresh = time.perf_counter() - t
t = time.perf_counter(); a.fill(2.0); mapped = time.perf_counter() - t
del a
t = time.perf_counter(); b = np.empty(n // 8); b.fill(1.0); reused = time.perf_counter() - t
print(fresh, reused, mapped)
"""

_FILE = """
import os, sys, time
import numpy as np
from hairc.files import reserve
n, piece, path = int(sys.argv[1]) << 20, int(sys.argv[2]), sys.argv[3]
view = memoryview(np.ones(n // 4, np.float32)).cast("B")
t = time.perf_counter()
fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
reserve(fd, n)
for start in range(0, n, piece):
    os.write(fd, view[start : start + piece])
os.close(fd)
print(time.perf_counter() - t)
os.remove(path)
"""


def _child(code: str, args: list[str], env: dict[str, str] | None = None) -> list[float]:
    done = subprocess.run(
        [sys.executable, "-c", code, *args],
        env={**os.environ, "PYTHONPATH": str(ROOT / "src"), **(env or {})},
        capture_output=True,
        text=True,
        check=True,
    )
    return [float(x) for x in done.stdout.split()]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mib", type=int, default=1024)
    parser.add_argument("--file-mib", type=int, default=631)
    parser.add_argument("--pause", type=float, default=4.0)
    parser.add_argument("--rounds", type=int, default=2)
    opts = parser.parse_args(argv)
    rows: dict[str, list[float]] = {}

    def keep(name: str, seconds: float) -> None:
        rows.setdefault(name, []).append(seconds)

    path = ROOT / ".bench-memory.tmp"
    for _ in range(opts.rounds):
        for huge in ("1", "0"):
            time.sleep(opts.pause)
            fresh, reused, mapped = _child(_ANON, [str(opts.mib)], {"NUMPY_MADVISE_HUGEPAGE": huge})
            pages = "transparent huge pages" if huge == "1" else "4 KiB pages"
            keep(f"{opts.mib} MiB anonymous, fresh, {pages}", fresh)
            keep(f"{opts.mib} MiB anonymous, just freed by the process, {pages}", reused)
            keep(f"{opts.mib} MiB anonymous, mapped already, {pages}", mapped)
        for piece in (opts.file_mib << 20, 2 << 20, 1 << 20, 512 << 10, 256 << 10, 128 << 10,
                      64 << 10):  # fmt: skip
            time.sleep(opts.pause)
            (seconds,) = _child(_FILE, [str(opts.file_mib), str(piece), str(path)])
            size = "one write" if piece >= opts.file_mib << 20 else f"{piece >> 10} KiB pieces"
            keep(f"a new {opts.file_mib} MiB file, {size}", seconds)
    print(f"# touching memory, fresh child processes, {opts.pause:g} s apart, faster of "
          f"{opts.rounds}")  # fmt: skip
    print("| what | seconds | runs |")
    print("|---|---|---|")
    for name, runs in rows.items():
        print(f"| {name} | {min(runs):.3f} | {' / '.join(f'{r:.3f}' for r in runs)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
