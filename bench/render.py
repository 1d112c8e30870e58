"""Benchmark §5 rendering: a synthetic 50k x 300 groom on a sphere head.

    .venv/bin/python bench/render.py [--strands 50000] [--vertices 300] [--png out/bench.png]
                                     [--kernels]

Prints a table of stage timings for the target frame (1024x1024, supersample 3, Kajiya-Kay,
deep-opacity shadows) and the same frame without shadows, and the numba compile time (a
subprocess with an empty cache, and one that loads the cache), as ratios against the warm
render of the same process.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hairc import ir
from hairc.runtime.camera import preset_camera
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.render import render
from hairc.runtime.strands import Strands

HEAD_RADIUS = 0.09


def sphere_mesh(radius: float = HEAD_RADIUS, rings: int = 64, sectors: int = 128) -> TriangleMesh:
    """A UV sphere centred at the origin, faces counter-clockwise seen from outside."""
    theta = np.linspace(0.0, math.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * math.pi, sectors, endpoint=False)
    t, p = np.meshgrid(theta[1:-1], phi, indexing="ij")
    ring_pts = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], axis=-1)
    verts = np.concatenate([[[0.0, 1.0, 0.0]], ring_pts.reshape(-1, 3), [[0.0, -1.0, 0.0]]])
    verts *= radius
    faces = []
    nr = rings - 1
    top, bottom = 0, verts.shape[0] - 1

    def idx(r: int, s: int) -> int:
        return 1 + r * sectors + (s % sectors)

    for s in range(sectors):
        faces.append((top, idx(0, s), idx(0, s + 1)))
        faces.append((bottom, idx(nr - 1, s + 1), idx(nr - 1, s)))
    for r in range(nr - 1):
        for s in range(sectors):
            a, b = idx(r, s), idx(r, s + 1)
            c, d = idx(r + 1, s), idx(r + 1, s + 1)
            faces.append((a, c, b))
            faces.append((b, c, d))
    return TriangleMesh(vertices=verts, faces=np.array(faces, dtype=np.int32))


def synthetic_groom(
    n_strands: int = 50_000, n_vertices: int = 300, length: float = 0.28, seed: int = 1
) -> Strands:
    """Strands rooted on the upper head (the face left bare), rising along the scalp normal,
    then falling under 'gravity' around the sphere, with a per-strand wave."""
    rng = np.random.default_rng(seed)
    roots = []
    need = n_strands
    while need > 0:
        d = rng.normal(size=(2 * need + 64, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        polar = np.arccos(np.clip(d[:, 1], -1, 1))
        azimuth = np.arctan2(d[:, 0], d[:, 2])
        keep = (polar < math.radians(105)) & ~(
            (np.abs(azimuth) < math.radians(60)) & (polar > math.radians(50))
        )
        roots.append(d[keep][:need])
        need -= roots[-1].shape[0]
    normal = np.concatenate(roots)[:n_strands]
    root = normal * HEAD_RADIUS
    step = length / (n_vertices - 1)
    pts = np.empty((n_strands, n_vertices, 3))
    pts[:, 0] = root
    down = np.array([0.0, -1.0, 0.0])
    # fringe and crown hair is combed back so that the face stays clear
    fall = down[None, :] + np.array([0.0, 0.0, -1.2])[None, :] * np.clip(
        normal[:, 2:3] + 0.3, 0.0, None
    )
    fall /= np.linalg.norm(fall, axis=1, keepdims=True)
    side = np.cross(down, normal)
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-9)
    phase = rng.uniform(0, 2 * math.pi, n_strands)
    amp = rng.uniform(0.002, 0.006, n_strands)
    wavelength = rng.uniform(0.03, 0.05, n_strands)
    lift = rng.uniform(0.001, 0.012, n_strands)  # layer height above the scalp
    pos = root.copy()
    for k in range(1, n_vertices):
        s = k * step
        blend = 1.0 - math.exp(-s / 0.02)
        d = normal * (1.0 - blend) + fall * blend
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        pos = pos + step * d
        r = np.linalg.norm(pos, axis=1, keepdims=True)
        shell = HEAD_RADIUS + lift[:, None] * min(1.0, s / 0.03)
        pos = np.where(r < shell, pos / r * shell, pos)
        pts[:, k] = pos
    s = np.arange(n_vertices) * step
    wave = amp[:, None] * np.sin(2 * math.pi * s[None, :] / wavelength[:, None] + phase[:, None])
    wave *= np.minimum(1.0, s / 0.05)[None, :]
    pts += wave[:, :, None] * side[:, None, :]
    counts = np.full(n_strands, n_vertices)
    azimuth = np.arctan2(normal[:, 0], normal[:, 2])
    polar = np.arccos(np.clip(normal[:, 1], -1, 1))
    return Strands.from_dense(
        pts.astype(np.float32),
        counts,
        np.zeros(n_strands, np.int16),
        normal.astype(np.float32),
        np.stack([azimuth, polar], axis=1).astype(np.float32),
    )


def target_settings(
    width: int = 1024, height: int = 1024, supersample: int = 3, shadows: bool = True
) -> ir.Render:
    return ir.Render(
        width=width,
        height=height,
        supersample=supersample,
        camera=preset_camera("three_quarter"),
        lights=(
            ir.Light(direction=(0.5, 0.8, 0.6), colour=(1.0, 0.97, 0.9), intensity=1.0),
            ir.Light(direction=(-0.7, 0.2, -0.4), colour=(0.6, 0.7, 1.0), intensity=0.35),
        ),
        ambient=0.12,
        background=(0.18, 0.19, 0.21),
        transparent=False,
        hair_colour=(0.42, 0.27, 0.15),
        hair_colour_variation=0.15,
        root_width=80e-6,
        tip_width=30e-6,
        specular=0.25,
        shininess=40.0,
        head_colour=(0.85, 0.66, 0.55),
        scalp_colour=(0.85, 0.66, 0.55),
        shadows=shadows,
        shadow_resolution=1024,
        coverage_hairs=50_000,
        tinted_specular=0.3,
        tinted_shift=math.radians(8.0),
    )


_COMPILE_PROBE = """
import time, numpy as np
t0 = time.perf_counter()
from hairc.runtime.render import render
import sys; sys.path.insert(0, {bench!r})
from render import sphere_mesh, synthetic_groom, target_settings
g = synthetic_groom(200, 20)
t1 = time.perf_counter()
render(g, sphere_mesh(), target_settings(64, 64, 2))
print(time.perf_counter() - t1)
"""


def _first_render_seconds(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    code = _COMPILE_PROBE.format(bench=str(Path(__file__).resolve().parent))
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strands", type=int, default=50_000)
    ap.add_argument("--vertices", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--png", type=str, default="")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile-time probe")
    ap.add_argument(
        "--kernels", action="store_true", help="then one more shadowed frame, timed per kernel"
    )
    args = ap.parse_args(argv)

    import numba

    print(f"numba threads: {numba.get_num_threads()}, cpus: {os.cpu_count()}")
    if not args.no_compile:
        with tempfile.TemporaryDirectory() as cache:
            cold = _first_render_seconds(cache)
            warm = _first_render_seconds(cache)
        print(f"first tiny render, empty numba cache (compile): {cold:7.2f} s")
        print(f"first tiny render, cache loaded:                {warm:7.2f} s")

    t0 = time.perf_counter()
    groom = synthetic_groom(args.strands, args.vertices)
    head = sphere_mesh()
    print(
        f"synthetic groom {groom.count} x {args.vertices} "
        f"({groom.points.shape[0] / 1e6:.1f} M vertices) built in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    render(groom, head, target_settings(64, 64, 1))  # warm-up (compile or load the cache)

    rows = []
    for shadows in (True, False):
        settings = target_settings(shadows=shadows)
        best, best_stats = math.inf, {}
        for _ in range(args.repeat):
            stats: dict[str, float] = {}
            t = time.perf_counter()
            image = render(groom, head, settings, seed=7, stats=stats)
            dt = time.perf_counter() - t
            if dt < best:
                best, best_stats = dt, stats
        if shadows and args.png:
            from hairc.runtime.image_io import write_image

            write_image(args.png, image, {"hairc:bench": "render"})
        rows.append(("shadows" if shadows else "no shadows", best, best_stats))

    base = rows[0][1]
    stages = list(rows[0][2])
    print()
    print(f"{'frame':<12} {'total s':>8} {'ratio':>6}  " + " ".join(f"{s:>12}" for s in stages))
    for name, total, st in rows:
        cells = " ".join(f"{st.get(s, 0.0):12.3f}" for s in stages)
        print(f"{name:<12} {total:8.3f} {total / base:6.2f}  {cells}")
    if args.kernels:
        print()
        for name, seconds in _per_kernel(groom, head, target_settings()):
            print(f"{name:<32} {seconds:7.3f} s")
    return 0


def _per_kernel(groom: Strands, head: TriangleMesh, settings: ir.Render) -> list[tuple[str, float]]:
    """(kernel, seconds) of one frame, slowest first: every `parallel.over` call timed (the
    kernels run through it; what runs outside one, numpy's work, is not listed)."""
    from hairc.runtime import parallel

    spent: dict[str, float] = {}
    over = parallel.over

    def timed(n, kernel, *args, **kwargs):
        t = time.perf_counter()
        try:
            return over(n, kernel, *args, **kwargs)
        finally:
            name = getattr(kernel, "__name__", str(kernel))
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t

    parallel.over = timed
    try:
        render(groom, head, settings, seed=7)
    finally:
        parallel.over = over
    return sorted(spent.items(), key=lambda item: -item[1])


if __name__ == "__main__":
    raise SystemExit(main())
