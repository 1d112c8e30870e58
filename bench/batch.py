"""Benchmark `hairc batch`: items per second of 10,000-strand styles, strands only (no
renders), on a LocalCluster of 1 and of 2 worker processes (one thread each), and the time a
40,000-item dataset (DiffLocks' size) would take on 2 and on 64 cores.

    .venv/bin/python bench/batch.py [--items 16] [--hairs 10000] [--style stdlib:default]

Each cluster first builds a warm-up batch (one item a worker: the workers' imports and the
kernels loaded from the disk cache), then the timed batch into a fresh folder: items / wall
seconds from the first submission to the last row. The rows' stage timings say where an
item's time goes. Prints a Markdown table (issue 14's targets: at least 1 item/s a core, and
2 workers at least 1.8x one).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

SPEC = """\
// bench/batch.py: {hairs}-strand styles, strands only
style = {style}
count = {count}
seed = {seed}
hairs ~ choice({hairs})
pliability ~ uniform(0.4, 0.9)
strands = usc
"""


def _spec(folder: Path, style: str, hairs: int, count: int, seed: int):
    from hairc.batch.spec import read_spec

    path = folder / f"bench-{seed}.batch"
    path.write_text(SPEC.format(style=style, hairs=hairs, count=count, seed=seed))
    spec, diags, _ = read_spec(str(path))
    assert spec is not None, diags
    return spec


def measure(workers: int, style: str, hairs: int, items: int, folder: Path) -> dict:
    import distributed

    from hairc.batch.runner import local_cluster, run_batch

    with local_cluster(workers) as cluster, distributed.Client(cluster) as client:
        client.wait_for_workers(workers)
        warm = _spec(folder, style, hairs, workers, seed=1)
        run_batch(warm, folder / f"warm-{workers}", client=client)
        spec = _spec(folder, style, hairs, items, seed=2)
        rows: list[dict] = []
        load = os.getloadavg()[0]
        start, client_cpu = time.perf_counter(), time.process_time()
        run_batch(spec, folder / f"timed-{workers}", client=client, on_row=rows.append)
        wall = time.perf_counter() - start
        client_cpu = time.process_time() - client_cpu  # this process: the client and scheduler
    stages: dict[str, float] = {}
    for row in rows:
        for name, seconds in row["timings"].items():
            stages[name] = stages.get(name, 0.0) + seconds / len(rows)
    failed = sum(r["status"] != "done" for r in rows)
    return {"workers": workers, "items": items, "wall": wall, "rate": items / wall,
            "failed": failed, "stages": stages, "load": load,
            "client_cpu_per_item": client_cpu / items}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--items", type=int, default=16)
    p.add_argument("--hairs", type=int, default=10_000)
    p.add_argument("--style", default="stdlib:default")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", help="also write the figures here")
    opts = p.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for w in opts.workers:
            results.append(measure(w, opts.style, opts.hairs, opts.items, Path(tmp)))
            r = results[-1]
            print(f"# {w} worker(s): {r['items']} items in {r['wall']:.1f} s, "
                  f"{r['rate']:.2f} items/s", file=sys.stderr)  # fmt: skip
    one = next((r for r in results if r["workers"] == 1), results[0])
    print(f"{opts.style} at {opts.hairs} hairs, strands only (USC .data), {opts.items} items\n")
    print("| workers | items/s | items/s per worker | speed-up | 40,000 items | item wall | "
          "item CPU | client CPU / item | load average |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for r in results:
        speed = r["rate"] / one["rate"]
        hours = 40_000 / r["rate"] / 3600
        st = r["stages"]
        print(f"| {r['workers']} | {r['rate']:.2f} | {r['rate'] / r['workers']:.2f} | "
              f"{speed:.2f}x | {hours:.1f} h | {st.get('total', 0):.2f} s | "
              f"{st.get('cpu', 0):.2f} s | {r['client_cpu_per_item']:.3f} s | "
              f"{r['load']:.1f} |")  # fmt: skip
    best = max(results, key=lambda r: r["workers"])
    efficiency = best["rate"] / (best["workers"] * one["rate"])
    per_core = one["rate"]
    print(f"\nprojected, 40,000 items on 64 cores: {40_000 / (64 * per_core) / 60:.1f} min at "
          f"the one-worker rate per core, {40_000 / (64 * per_core * efficiency) / 60:.1f} min "
          f"at the measured {best['workers']}-worker efficiency ({efficiency:.0%})")  # fmt: skip
    print("\nseconds per item (mean of the rows' timings):\n")
    names = [n for n in one["stages"] if one["stages"][n] >= 0.0005]
    print("| workers | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for r in results:
        print(f"| {r['workers']} | " + " | ".join(f"{r['stages'].get(n, 0):.3f}" for n in names)
              + " |")  # fmt: skip
    if opts.json:
        Path(opts.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
