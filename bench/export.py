"""Benchmark the exporters on the synthetic 50k x 300 groom (bench/render.py) and a sphere.

    .venv/bin/python bench/export.py [--strands 50000] [--vertices 300] [--formats glb,usdc]

Prints, per format, the best of --repeat writes and the file size, as a ratio against the
baseline of computing and writing the glb's raw arrays (points, colours, widths, indices)
with ndarray.tofile to a new file moved into place, in the same process: the disk's speed.
--folder /dev/shm measures the exporters without the disk.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from hairc.runtime.colour import strand_colours, strand_widths  # noqa: E402
from hairc.runtime.export import line_indices, vertex_colours_unorm16  # noqa: E402
from hairc.runtime.export.gltf import write_gltf  # noqa: E402
from hairc.runtime.export.obj import write_obj  # noqa: E402
from hairc.runtime.export.usd import write_usd  # noqa: E402
from render import sphere_mesh, synthetic_groom, target_settings  # noqa: E402

FORMATS = ("glb", "gltf", "usdc", "usda", "obj")


def _baseline(folder: Path, groom, settings) -> None:
    widths = strand_widths(groom, settings)
    colours = strand_colours(groom, settings, np.random.default_rng(0))
    rgba = vertex_colours_unorm16(colours, False, groom.offsets)
    # written like the exporters: a new temporary file moved over the target
    with open(folder / "raw.tmp", "wb") as f:
        for arr in (groom.points, rgba, widths, line_indices(groom.offsets)):
            arr.tofile(f)
    os.replace(folder / "raw.tmp", folder / "raw.bin")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strands", type=int, default=50_000)
    ap.add_argument("--vertices", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--formats", default=",".join(FORMATS))
    ap.add_argument("--folder", default="", help="where to write (default: a temp folder)")
    args = ap.parse_args(argv)

    groom = synthetic_groom(args.strands, args.vertices)
    head = sphere_mesh()
    settings = target_settings()
    writers = {
        "glb": lambda p: write_gltf(p, groom, head, settings, seed=1),
        "gltf": lambda p: write_gltf(p, groom, head, settings, seed=1),
        "usdc": lambda p: write_usd(p, groom, head, settings, seed=1),
        "usda": lambda p: write_usd(p, groom, head, settings, seed=1),
        "obj": lambda p: write_obj(p, groom, head),
    }
    # warm-up: compile or load the numba kernels on a tiny groom
    tiny = synthetic_groom(10, 5)
    with tempfile.TemporaryDirectory() as warm:
        write_gltf(Path(warm) / "w.glb", tiny, head, settings)
        write_obj(Path(warm) / "w.obj", tiny, head)

    print(f"groom {groom.count} strands x {args.vertices} = {groom.points.shape[0] / 1e6:.1f} M "
          f"vertices, head {head.faces.shape[0]} triangles")  # fmt: skip
    with tempfile.TemporaryDirectory(dir=args.folder or None) as tmp:
        folder = Path(tmp)
        rows = []
        best = math.inf
        for _ in range(args.repeat):
            t = time.perf_counter()
            _baseline(folder, groom, settings)
            best = min(best, time.perf_counter() - t)
        base = best
        rows.append(("raw arrays", base, (folder / "raw.bin").stat().st_size))
        for fmt in args.formats.split(","):
            path = folder / f"groom.{fmt}"
            best = math.inf
            for _ in range(args.repeat):
                t = time.perf_counter()
                writers[fmt](path)
                best = min(best, time.perf_counter() - t)
                if fmt == "usda":
                    break  # minutes of text: once is enough
            rows.append((fmt, best, path.stat().st_size))
            path.unlink()
    print(f"\n{'format':<12} {'seconds':>8} {'ratio':>7} {'MiB':>9}")
    for name, seconds, size in rows:
        print(f"{name:<12} {seconds:8.3f} {seconds / base:7.2f} {size / 2**20:9.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
