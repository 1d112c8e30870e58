"""Benchmark §4: noise parameters, offsets and clustering on a synthetic groom.

Usage: .venv/bin/python bench/curl.py [--strands 50000] [--vertices 300] [--repeat 3]

Strands hang from roots on the upper half of a 10 cm sphere, bending from the normal towards
-Y. Times are the best of `--repeat` warm runs (numba compiled first); the baseline is a plain
copy of the points array in the same process (memory bandwidth), and Strands.arc_length (numpy).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np

from hairc.compiler import ir
from hairc.runtime.cluster import cluster_strands
from hairc.runtime.noise import curl_parameters
from hairc.runtime.offset import apply_offsets, helix
from hairc.runtime.strands import Strands


def synthetic_groom(n: int, k: int, seed: int = 0) -> Strands:
    rng = np.random.default_rng(seed)
    azimuth = rng.uniform(-math.pi, math.pi, n)
    polar = np.arccos(rng.uniform(0.0, 1.0, n))  # uniform on the upper hemisphere
    normal = np.stack(
        [np.sin(polar) * np.sin(azimuth), np.cos(polar), np.sin(polar) * np.cos(azimuth)], 1
    ).astype(np.float32)
    w = np.linspace(0.0, 1.0, k, dtype=np.float32)[None, :, None]
    down = np.array([0.0, -1.0, 0.0], dtype=np.float32)
    step = normal[:, None, :] * (1.0 - w) + down * w
    step /= np.linalg.norm(step, axis=2, keepdims=True)
    step *= np.float32(0.001)
    step[:, 0, :] = normal * np.float32(0.1)  # the root on the sphere
    dense = np.cumsum(step, axis=1, dtype=np.float32)
    del step
    root_map = np.stack([azimuth, polar], 1)
    return Strands.from_dense(dense, np.full(n, k), np.zeros(n), normal, root_map)


def best_of(repeat: int, fn: Callable[[], object]) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--strands", type=int, default=50_000)
    parser.add_argument("--vertices", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    strands = synthetic_groom(args.strands, args.vertices)
    centroid = np.zeros(3)
    x, y = helix(0.005, 0.03)
    curl = ir.Curl(
        x=x,
        y=y,
        noise=(
            ir.NoiseScale(4, 8, (ir.Variation("x", "phi0", 0.0, 1.0),
                                 ir.Variation("y", "phi0", 0.0, 1.0),
                                 ir.Variation("x", "A", 0.0, 0.001))),  # fmt: skip
            ir.NoiseScale(32, 64, (ir.Variation("x", "phi0", 0.0, 0.5),
                                   ir.Variation("y", "phi0", 0.0, 0.5),
                                   ir.Variation("x", "R", 0.0, 20.0))),  # fmt: skip
        ),
        preset="helix",
    )
    clump = ir.Cluster(mode="fraction", amount=0.4, rings=32, sectors=64, grow=True)
    seed = np.random.SeedSequence(1)

    # warm up (numba compile / cache load)
    small = synthetic_groom(10, 5)
    xp, yp = curl_parameters(curl, small.root_map, seed)
    cluster_strands(apply_offsets(small, xp, yp, centroid), clump, seed)

    state: dict[str, object] = {}

    def run_noise() -> None:
        state["params"] = curl_parameters(curl, strands.root_map, seed)

    def run_offsets() -> None:
        xp, yp = state["params"]  # type: ignore[misc]
        state["curled"] = apply_offsets(strands, xp, yp, centroid)

    def run_cluster() -> None:
        state["clustered"] = cluster_strands(state["curled"], clump, seed)  # type: ignore[arg-type]

    def run_all() -> None:
        xp, yp = curl_parameters(curl, strands.root_map, seed)
        cluster_strands(apply_offsets(strands, xp, yp, centroid), clump, seed)

    rows = [
        ("baseline: points.copy()", best_of(args.repeat, strands.points.copy)),
        ("baseline: Strands.arc_length (numpy)", best_of(args.repeat, strands.arc_length)),
        ("noise: curl_parameters (6 variations)", best_of(args.repeat, run_noise)),
        ("offsets: apply_offsets (helix)", best_of(args.repeat, run_offsets)),
        ("cluster: cluster_strands (grow)", best_of(args.repeat, run_cluster)),
        ("total: noise + offsets + cluster", best_of(args.repeat, run_all)),
    ]
    verts = strands.points.shape[0]
    base = rows[0][1]
    print(f"{args.strands} strands x {args.vertices} vertices = {verts / 1e6:.1f} M vertices")
    print(f"{'stage':40s} {'seconds':>9s} {'Mvert/s':>9s} {'x copy':>8s}")
    for name, sec in rows:
        print(f"{name:40s} {sec:9.4f} {verts / sec / 1e6:9.1f} {sec / base:8.2f}")


if __name__ == "__main__":
    main()
