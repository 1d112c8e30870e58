"""Benchmark: vector tracing (§3.2) with pliability (§3.4) and collision.

Run: .venv/bin/python bench/trace.py [--quick]

Baseline: 50,000 strands x 300 fixed steps of 1 mm, 12 primitives of mixed kinds with compact
Eq. (2) supports, pliability 0.7, straight sweeps, collision against a sphere of radius 0.1 m
(a depth map that is 0.1 everywhere). Then 273 mutually exclusive linear currents (Fig. 6(d)),
once by domain (one region per roller) and once by support (2 cm), as ratios to the baseline, and
a scaling table over strands, steps and primitives. Times are the best of 3 after a warm-up call;
the first call's time (numba compile, or loading its cache) is reported separately.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import resource
import time
from dataclasses import dataclass

import numpy as np

from hairc import ir
from hairc.runtime.trace import trace_strands

KINDS = [
    ("point_charge", {}),
    ("line_charge", {"length": 0.04}),
    ("ellipsoid_charge", {"a": 1.0, "b": 0.4, "c": 1.5}),
    ("linear_current", {"length": 0.06, "twist": 0.2}),
    ("arc_current", {"radius": 0.03, "sweep": 3.0, "twist": 0.1}),
    ("comb", {"length": 0.05}),
]


@dataclass
class SphereDepth:
    centre: np.ndarray
    depth: np.ndarray


FIXED_1MM = ir.FixedStep(0.001)


def style(
    primitives: list[ir.Primitive], regions: tuple[str, ...], steps: int, step: ir.Step = FIXED_1MM
) -> ir.Style:
    camera = ir.Camera(eye=(0, 0, 1), target=(0, 0, 0), up=(0, 1, 0), fov=0.6, preset="front")
    render = ir.Render(
        width=16, height=16, supersample=1, camera=camera, lights=(), ambient=0.2,
        background=(0, 0, 0), transparent=False, hair_colour=(0.3, 0.2, 0.1),
        hair_colour_variation=0.0, root_width=1e-4, tip_width=2e-5, specular=0.2,
        shininess=20.0, head_colour=(0.8, 0.7, 0.6), scalp_colour=(0.8, 0.7, 0.6),
        shadows=False, shadow_resolution=64,
        coverage_hairs=0, tinted_specular=0.0, tinted_shift=0.0,
    )  # fmt: skip
    return ir.Style(
        name="bench", source="bench", seed=0, hairs=1, head=ir.BuiltinHead(),
        regions=tuple(ir.Region(name=n, contour=(), share=None, length=None) for n in regions),
        length=ir.FixedLength(0.3), step=step, max_steps=steps,
        primitives=tuple(primitives), pliability=0.7, sweep=ir.StraightSweep(),
        collision=ir.Collision(enabled=True, resolution=256, margin=0.0005),
        curl=None, cluster=None, render=render,
    )  # fmt: skip


def transform_at(p: np.ndarray, rng: np.random.Generator) -> ir.Mat4:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = p
    return tuple(float(v) for v in m.reshape(16))


def mixed_primitives(count: int, rng: np.random.Generator) -> list[ir.Primitive]:
    """`count` primitives with compact supports spread around the head, plus nothing global."""
    out = []
    for i in range(count):
        kind, params = KINDS[i % len(KINDS)]
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        centre = v * rng.uniform(0.11, 0.2)
        sd = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.02, r1=float(rng.uniform(0.06, 0.1)))
        out.append(
            ir.PRIMITIVES[kind](
                name=f"p{i}",
                strength=float(rng.uniform(0.5, 2.0)),
                falloff=sd,
                transform=transform_at(centre, rng),
                domain=("all",),
                **params,
            )  # fmt: skip
        )
    return out


def rollers(by_domain: bool, rng: np.random.Generator, roots: np.ndarray):
    """273 linear currents evenly spread (Fibonacci) over the upper scalp, mutually exclusive
    (Fig. 6(d)): by domain (one region per roller, unbounded falloff), or by support (each
    support sphere, 8 mm, smaller than half the 17 mm spacing)."""
    m = 273
    k = np.arange(m) + 0.5
    y = 1.0 - k / m  # upper hemisphere, equal areas
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    rho = np.sqrt(1.0 - y * y)
    v = np.stack([rho * np.cos(phi), y, rho * np.sin(phi)], axis=1)
    centres = v * 0.115
    names = tuple(f"r{i}" for i in range(m)) if by_domain else ("all",)
    prims = []
    for i in range(m):
        if by_domain:
            falloff: ir.Falloff = ir.ExponentialFalloff(s0=1.0, scale=0.05)
            length = 0.03
        else:
            falloff = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.002, r1=0.006)
            length = 0.004
        prims.append(
            ir.LinearCurrent(
                name=f"c{i}",
                strength=2.0,
                falloff=falloff,
                transform=transform_at(centres[i], rng),
                domain=(names[i],) if by_domain else ("all",),
                length=length,
                twist=0.3,
            )  # fmt: skip
        )
    if by_domain:  # each root belongs to the region of its nearest roller
        region = np.empty(len(roots), dtype=np.int64)
        for a in range(0, len(roots), 5000):
            d2 = ((roots[a : a + 5000, None, :] / 0.1 - v[None, :, :]) ** 2).sum(-1)
            region[a : a + 5000] = np.argmin(d2, axis=1)
    else:
        region = np.zeros(len(roots), dtype=np.int64)
    return prims, names, region


def scalp_roots(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    v = rng.normal(size=(n, 3))
    v[:, 1] = np.abs(v[:, 1])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * 0.1, v


def timed(fn, repeats: int) -> tuple[float, float, object]:
    """(best wall seconds, CPU seconds of all threads in that run, result)."""
    best = (math.inf, math.inf)
    out = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best[0], best[1], out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller scaling table")
    args = ap.parse_args()
    repeats = 1 if args.quick else 3
    rng = np.random.default_rng(2001)
    depth = SphereDepth(np.zeros(3), np.full((256, 512), 0.1, dtype=np.float32))
    n, steps = 50_000, 300
    roots, normals = scalp_roots(n, rng)
    lengths = np.full(n, 0.3)
    prims12 = mixed_primitives(12, rng)

    def run(prims, names, region, count=n, n_steps=steps, step=FIXED_1MM, length=None,
            integrator="euler"):  # fmt: skip
        st = dataclasses.replace(style(prims, names, n_steps, step), integrator=integrator)
        lens = lengths[:count] * (n_steps / steps if length is None else length / 0.3)
        return trace_strands(
            roots[:count], normals[:count], lens, region[:count], st, np.zeros(3),
            depth_map=depth,
        )  # fmt: skip

    zeros = np.zeros(n, dtype=np.int64)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    run(prims12, ("all",), zeros, count=100, n_steps=10)
    first = time.perf_counter() - t0
    base, base_cpu, res = timed(lambda: run(prims12, ("all",), zeros), repeats)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    s = res.strands  # type: ignore[attr-defined]
    out_mb = (s.points.nbytes + s.offsets.nbytes) / 2**20
    print("# hairc trace benchmark (2 shared cores; numba threads = default)")
    print(f"first call (compile or cache load): {first:.2f} s")
    print("| case | strands | steps | primitives | wall (s) | CPU (s) | CPU ratio |")
    print("|---|---|---|---|---|---|---|")
    print(
        f"| baseline, 12 mixed compact | {n} | {steps} | 12 | {base:.3f} | {base_cpu:.3f} | 1.00 |"
    )
    print(f"peak RSS {rss1:.0f} MiB (before tracing {rss0:.0f} MiB); output {out_mb:.0f} MiB")

    for by_domain in (True, False):
        prims, names, region = rollers(by_domain, np.random.default_rng(7), roots)
        t, c, _ = timed(lambda p=prims, nm=names, rg=region: run(p, nm, rg), repeats)
        label = "273 rollers, one domain each" if by_domain else "273 rollers, 8 mm supports"
        print(f"| {label} | {n} | {steps} | 273 | {t:.3f} | {c:.3f} | {c / base_cpu:.2f} |")

    adaptive = ir.AdaptiveStep(tolerance=0.05, min_size=0.0005, max_size=0.005)
    t, c, res = timed(
        lambda: run(prims12, ("all",), zeros, n_steps=10_000, step=adaptive, length=0.3), repeats
    )
    mean_steps = float(np.mean(res.strands.counts - 1))  # type: ignore[attr-defined]
    print(
        f"| adaptive 0.05 rad, 0.5-5 mm (two passes) | {n} | {mean_steps:.0f} (mean) | 12 "
        f"| {t:.3f} | {c:.3f} | {c / base_cpu:.2f} |"
    )

    t, c, _ = timed(lambda: run(prims12, ("all",), zeros, integrator="midpoint"), repeats)
    print(
        f"| midpoint integrator (two evaluations a step) | {n} | {steps} | 12 | {t:.3f} "
        f"| {c:.3f} | {c / base_cpu:.2f} |"
    )

    sizes = [(12_500, 300, 12), (25_000, 300, 12), (50_000, 100, 12), (50_000, 200, 12)]
    sizes += [(50_000, 300, 3), (50_000, 300, 48)]
    if args.quick:
        sizes = sizes[:1]
    for count, n_steps, m in sizes:
        prims = prims12 if m == 12 else mixed_primitives(m, np.random.default_rng(m))
        t, c, _ = timed(lambda p=prims, c=count, k=n_steps: run(p, ("all",), zeros, c, k), repeats)
        print(f"| scaling | {count} | {n_steps} | {m} | {t:.3f} | {c:.3f} | {c / base_cpu:.2f} |")
    rss2 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS at the end {rss2:.0f} MiB")


if __name__ == "__main__":
    main()
