"""Benchmark: the head, the scalp frame, the depth map, root sampling and shearing (§2, §3.2).

Run: .venv/bin/python bench/roots.py [--repeat N]

Each stage is run once to compile its numba kernels, then timed as the best of N runs. The
baselines, run in the same process, are the plain numpy work the stage cannot avoid:
- depth map: the spherical coordinates (arccos, arctan2) of every vertex of the head;
- roots: area-weighted uniform points on the scalp faces (no region test, no visibility);
- lengths: the distance of every root from the centroid.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hairc import ir
from hairc.runtime.collision import build_depth_map
from hairc.runtime.head import builtin_head
from hairc.runtime.head_model import build_builtin_head
from hairc.runtime.scalp import flatten, sample_roots, scalp_frame
from hairc.runtime.shearing import strand_lengths


def best(fn, repeat: int) -> float:
    fn()  # warm-up: compiles and caches
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def crown(sampling: str, length: ir.LengthModel | None = None) -> ir.Region:
    points = tuple(ir.ContourPoint(math.radians(a), math.radians(100)) for a in range(0, 360, 45))
    return ir.Region(name="crown", contour=points, share=None, length=length, sampling=sampling)


def naive_points(mesh, n: int, rng: np.random.Generator) -> np.ndarray:
    faces = np.flatnonzero(mesh.scalp)
    cdf = np.cumsum(mesh.face_areas()[faces])
    pick = faces[np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1]), faces.size - 1)]
    u = rng.random((n, 2))
    s = np.sqrt(u[:, 0])
    bary = np.stack([1 - s, s * (1 - u[:, 1]), s * u[:, 1]], axis=1)
    return np.einsum("ij,ijk->ik", bary, mesh.vertices[mesh.faces[pick]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rows: list[tuple[str, float, str]] = []

    rows.append(("build_builtin_head() (the model, not the shipped mesh)",
                 best(build_builtin_head, args.repeat), ""))  # fmt: skip
    rows.append(
        ("builtin_head() (the shipped mesh, read)", best(builtin_head.__wrapped__, args.repeat), "")
    )
    mesh = builtin_head()
    rows.append(("scalp_frame", best(lambda: scalp_frame(mesh), args.repeat), ""))
    frame = scalp_frame(mesh)

    coords = best(lambda: flatten(mesh.vertices, frame.centroid), args.repeat)
    depth = best(lambda: build_depth_map(mesh, frame.centroid, 256), args.repeat)
    rows.append(("build_depth_map res 256", depth, f"{depth / coords:.0f}x vertex coords"))

    for hairs in (50_000, 200_000):
        base = best(lambda n=hairs: naive_points(mesh, n, np.random.default_rng(0)), args.repeat)
        for sampling in ("uniform", "poisson"):
            region = (crown(sampling),)
            t = best(
                lambda n=hairs, r=region: sample_roots(mesh, frame, r, n, np.random.default_rng(0)),
                args.repeat,
            )
            rows.append((f"sample_roots {hairs:,} {sampling}", t, f"{t / base:.1f}x naive"))

    roots = sample_roots(mesh, frame, (crown("uniform"),), 50_000, np.random.default_rng(0))
    base = best(lambda: np.linalg.norm(roots.positions - frame.centroid, axis=1), args.repeat)
    cut = ir.BspCut(ir.Plane(normal=(0.0, 1.0, 0.0), offset=-0.2))
    top = ir.BspCut(ir.Plane(normal=(0.0, 1.0, 0.0), offset=0.25))
    side = ir.Plane(normal=(1.0, 0.0, 0.0), offset=0.0)
    models = {
        "fixed": ir.FixedLength(0.2),
        "bsp (3 nodes)": ir.BspLength(ir.BspSplit(side, cut, top)),
        "diamond": ir.DiamondLength(0.3, -0.1, 0.05, 0.4, 0.2, 0.2),
    }
    for name, model in models.items():
        regions = (crown("uniform"),)
        t = best(lambda m=model, r=regions: strand_lengths(roots, r, m, frame), args.repeat)
        rows.append((f"strand_lengths 50,000 {name}", t, f"{t / base:.1f}x |p - c|"))

    print(f"{'stage':40s} {'best (ms)':>10s}  ratio to baseline")
    for name, seconds, ratio in rows:
        print(f"{name:40s} {seconds * 1e3:10.1f}  {ratio}")


if __name__ == "__main__":
    main()
