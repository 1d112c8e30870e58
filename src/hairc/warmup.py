"""Compile hairc's kernels before the first run: `make` runs this once after installing.

    python -m hairc.warmup

A fresh machine has an empty kernel cache, and numba compiles each kernel the first time a
command calls it: about a minute of a first `hairc render` on 2 cores (bench/kernels.py lists
the kernels and their seconds). This compiles them ahead, saying so, in two processes at once
(numba compiles on one thread): one grows small grooms of three styles that reach every
stage of growing (the fixed-step and midpoint tracers with collision, imported sweeps,
curls, clustering) and writes them as cyHair; the other renders a straight
synthetic groom on a sphere (the renderer's kernels take the same argument types whatever
the groom), exports it as glTF and OBJ, then matches an imported sweep's curves to roots
(part "sweeps": its kernels, about 9 s, would otherwise make the growing half the longer by
that much; the growing half reaches its sweep style last and loads them). Both fill the same
cache that every later command reads (`jit.cache_root()`). The built-in head's model is not
among them: its mesh ships built (`runtime/head_model.py`), and its kernels compile only
where that module changed. `--part` takes parts joined by commas (`jit.CompileAhead` runs
"render" alone beside a command)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time

PARTS = ("grow", "render,sweeps")  # the two processes' parts
GROW_STYLES = ("stdlib:default", "stdlib:rollers", "stdlib:curly_tips")  # the sweeps' last


def _grow(folder: str) -> None:
    from hairc.compiler.pipeline import compile_target
    from hairc.runtime.pipeline import build

    for name in GROW_STYLES:
        style = compile_target(name, settings=["hairs=200"]).style
        assert style is not None, name
        build(style, os.path.join(folder, name.split(":")[1] + ".hair"), None)


def _sphere(radius: float = 0.09, rings: int = 16, sectors: int = 32):
    import numpy as np

    from hairc.runtime.mesh import TriangleMesh

    theta = np.linspace(0.0, math.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * math.pi, sectors, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], axis=-1)
    verts = np.concatenate([[[0.0, 1.0, 0.0]], ring.reshape(-1, 3), [[0.0, -1.0, 0.0]]])
    faces = []
    last = verts.shape[0] - 1
    for s in range(sectors):
        faces.append((0, 1 + s, 1 + (s + 1) % sectors))
        base = 1 + (rings - 2) * sectors
        faces.append((last, base + (s + 1) % sectors, base + s))
        for r in range(rings - 2):
            a, b = 1 + r * sectors + s, 1 + r * sectors + (s + 1) % sectors
            faces.append((a, a + sectors, b))
            faces.append((b, a + sectors, b + sectors))
    return TriangleMesh(radius * verts, np.array(faces, dtype=np.int32))


def _render(folder: str) -> None:
    import numpy as np

    from hairc.compiler.pipeline import compile_target
    from hairc.runtime.export import write_groom
    from hairc.runtime.pipeline import Groom, render_groom
    from hairc.runtime.strands import Strands

    style = compile_target("stdlib:default", settings=["hairs=200", "render.size=(96, 96)"]).style
    assert style is not None
    n, k = 200, 30
    rng = np.random.default_rng(1)
    d = rng.normal(size=(n, 3))
    d[:, 1] = np.abs(d[:, 1]) + 0.5
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    along = np.linspace(0.0, 0.1, k)
    dense = (0.09 * d[:, None, :] + along[None, :, None] * d[:, None, :]).astype(np.float32)
    azimuth = np.arctan2(d[:, 0], d[:, 2])
    polar = np.arccos(d[:, 1])
    strands = Strands.from_dense(
        dense, np.full(n, k), np.zeros(n, np.int16), d.astype(np.float32),
        np.stack([azimuth, polar], axis=1).astype(np.float32),
    )  # fmt: skip
    groom = Groom(style, _sphere(), np.zeros(3), strands)
    render_groom(groom)
    for ext in (".glb", ".obj"):
        write_groom(groom, os.path.join(folder, "warmup" + ext), None)


def _sweeps(folder: str) -> None:
    """The imported sweeps' kernels (§3.4): stdlib:curly_tips' curves matched to roots as its
    sweeps stage matches them (float64 (N, 3)), without growing it."""
    import numpy as np

    from hairc.compiler.pipeline import compile_target
    from hairc.runtime.sweeps import build_sweep

    style = compile_target("stdlib:curly_tips", settings=["hairs=200"]).style
    assert style is not None
    d = np.random.default_rng(2).normal(size=(200, 3))
    d[:, 1] = np.abs(d[:, 1]) + 0.5
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert build_sweep(style.sweep, 0.09 * d) is not None


_PART = {"grow": _grow, "render": _render, "sweeps": _sweeps}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--part"]:
        with tempfile.TemporaryDirectory() as folder:
            for part in argv[1].split(","):
                _PART[part](folder)
        return 0
    from hairc.runtime.jit import cache_root

    where = cache_root() / "numba"
    print(
        f"hairc: compiling its kernels for this machine, once (about a minute on 2 cores; "
        f"cached in {where})",
        flush=True,
    )
    start = time.perf_counter()
    children = [
        subprocess.Popen([sys.executable, "-m", "hairc.warmup", "--part", part]) for part in PARTS
    ]
    codes = [child.wait() for child in children]
    if any(codes):
        print("hairc: compiling the kernels failed (they compile on first use instead)")
        return 1
    print(f"hairc: kernels ready in {time.perf_counter() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
