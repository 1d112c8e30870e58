"""Benchmark §4: noise parameters, offsets and clustering on a synthetic groom.

Usage: .venv/bin/python bench/curl.py [--strands 50000] [--vertices 300] [--repeat 3]

Strands hang from roots on the upper half of a 10 cm sphere, turning from the normal to -Y
within about 2 cm (and, for one row, slowly over their whole length: the worst case for
the frames). Times are the best of `--repeat` warm runs (numba compiled first), wall clock
and CPU (all threads); the baselines run in the same process: a plain copy of the points
array (memory bandwidth) and Strands.arc_length (numpy).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numba
import numpy as np

from hairc import ir
from hairc.runtime.cluster import cluster_strands
from hairc.runtime.noise import curl_parameters
from hairc.runtime.offset import apply_offsets, helix
from hairc.runtime.strands import Strands


def synthetic_groom(n: int, k: int, seed: int = 0, bend: float = 15.0) -> Strands:
    """n strands of k vertices 1 mm apart from roots uniform on the upper half of a 10 cm
    sphere: they leave along the normal and turn down (-Y) with weight 1 - exp(-j / bend)
    at vertex j (bend <= 0: linearly over the whole strand, so a quarter of the vertices
    have tangents within 15 degrees of UP, the frames' slow path)."""
    rng = np.random.default_rng(seed)
    azimuth = rng.uniform(-math.pi, math.pi, n)
    polar = np.arccos(rng.uniform(0.0, 1.0, n))  # uniform on the upper hemisphere
    normal = np.stack(
        [np.sin(polar) * np.sin(azimuth), np.cos(polar), np.sin(polar) * np.cos(azimuth)], 1
    ).astype(np.float32)
    j = np.arange(k, dtype=np.float32)
    w = (j / (k - 1) if bend <= 0 else 1.0 - np.exp(-j / np.float32(bend)))[None, :, None]
    down = np.array([0.0, -1.0, 0.0], dtype=np.float32)
    step = normal[:, None, :] * (1.0 - w) + down * w
    step /= np.linalg.norm(step, axis=2, keepdims=True)
    step *= np.float32(0.001)
    step[:, 0, :] = normal * np.float32(0.1)  # the root on the sphere
    dense = np.cumsum(step, axis=1, dtype=np.float32)
    del step
    root_map = np.stack([azimuth, polar], 1)
    return Strands.from_dense(dense, np.full(n, k), np.zeros(n), normal, root_map)


def best_of(repeat: int, fn: Callable[[], object]) -> tuple[float, float]:
    """The best wall-clock and the best CPU (all threads) seconds of `repeat` runs."""
    wall, cpu = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--strands", type=int, default=50_000)
    parser.add_argument("--vertices", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    strands = synthetic_groom(args.strands, args.vertices)
    slow_bend = synthetic_groom(args.strands, args.vertices, bend=0.0)
    centroid = np.zeros(3)
    x, y = helix(0.005, 0.03)
    curl = ir.Curl(
        x=x,
        y=y,
        noise=(
            ir.NoiseScale(
                4,
                8,
                (
                    ir.Variation("x", "phi0", 0.0, 1.0),
                    ir.Variation("y", "phi0", 0.0, 1.0),
                    ir.Variation("x", "A", 0.0, 0.001),
                ),
            ),  # fmt: skip
            ir.NoiseScale(
                32,
                64,
                (
                    ir.Variation("x", "phi0", 0.0, 0.5),
                    ir.Variation("y", "phi0", 0.0, 0.5),
                    ir.Variation("x", "R", 0.0, 20.0),
                ),
            ),  # fmt: skip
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

    def run_offsets_slow_bend() -> None:
        xp, yp = state["params"]  # type: ignore[misc]
        apply_offsets(slow_bend, xp, yp, centroid)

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
        ("offsets: same, slow-bend groom", best_of(args.repeat, run_offsets_slow_bend)),
        ("cluster: cluster_strands (grow)", best_of(args.repeat, run_cluster)),
        ("total: noise + offsets + cluster", best_of(args.repeat, run_all)),
    ]
    verts = strands.points.shape[0]
    base = rows[0][1][0]
    print(
        f"{args.strands} strands x {args.vertices} vertices = {verts / 1e6:.1f} M vertices, "
        f"{numba.get_num_threads()} numba threads"
    )
    print(f"{'stage':40s} {'wall s':>8s} {'cpu s':>8s} {'ns/vert cpu':>12s} {'x copy':>8s}")
    for name, (wall, cpu) in rows:
        print(f"{name:40s} {wall:8.4f} {cpu:8.4f} {cpu / verts * 1e9:12.1f} {wall / base:8.2f}")


if __name__ == "__main__":
    main()
