"""Compile hairc's kernels before the first run: `make` runs this once after installing.

    python -m hairc.warmup

A fresh machine has an empty kernel cache, and numba compiles each kernel the first time a
command calls it: a first `hairc render` on 2 cores spends most of 15-16 s there
(bench/kernels.py lists the kernels and their seconds). This compiles them ahead, saying so,
in two processes at once (numba compiles on one thread): one grows small grooms of three
styles that reach every stage of growing (the fixed-step and midpoint tracers with collision,
imported sweeps, curls, clustering) and writes them as cyHair; the other takes a straight
synthetic groom on a sphere (the later stages' kernels take the same argument types whatever
the groom) through the renderer ("render") and the glTF and OBJ writers ("export"), then the
curls' noise ("noise"), the curls ("curl"), clustering ("cluster") and the push out of the
head after them ("collide"): by then the growing half has compiled most of those, and a
kernel already in the cache is loaded, not compiled again. Both fill the same cache that
every later command reads (`jit.cache_root()`). The built-in head's model is not among them:
its mesh ships built (`runtime/head_model.py`), and its kernels compile only where that
module changed; nor do the built-in head's depth map and ray grid need theirs (they ship
built too, `memo.SHIPPED`), so the growing half compiles those kernels on a sphere after
the styles, for heads of the users' own ("head"). `--part` takes parts joined by commas, run
in order; with `--progress FILE` (a command's second process, `jit.CompileAhead`: the
`cli.AHEAD_*` lists) it takes each part before beginning it (`jit.claim`) and skips one the
command has taken, and adds each part's name to FILE when it is done."""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import tempfile
import time

PARTS = ("grow,head", "render,export,noise,curl,cluster,collide")  # the two processes' parts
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


@functools.cache
def _straight_groom():
    """stdlib:default (200 hairs, a 96x96 picture) on a sphere, with straight synthetic strands
    of the tracer's types in place of its own (the later stages' kernels take the same types
    whatever the groom). One groom a process: the parts only read it."""
    import numpy as np

    from hairc.compiler.pipeline import compile_target
    from hairc.runtime.pipeline import Groom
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
    return Groom(style, _sphere(), np.zeros(3), strands)


def _noise(folder: str) -> None:
    """The curls' noise kernels (stdlib:default's noise scales and locks), on the straight
    groom's roots."""
    from hairc.runtime.noise import curl_parameters
    from hairc.runtime.pipeline import stage

    groom = _straight_groom()
    style = groom.style
    curl_parameters(style.curl, groom.strands.root_map, stage(style.seed, "curl"))


def _curl(folder: str) -> None:
    """The curls' kernels (stdlib:default's waves; the noise's load from the cache when its
    part ran first), on the straight groom."""
    import numpy as np

    from hairc.runtime.offset import offset_strands
    from hairc.runtime.pipeline import stage

    groom = _straight_groom()
    style = groom.style
    offset_strands(groom.strands, style.curl, np.zeros(3), stage(style.seed, "curl"))


def _collide(folder: str) -> None:
    """The push out of the head after the curls and clustering, on the straight groom."""
    import numpy as np

    from hairc.runtime.collision import SphericalDepthMap
    from hairc.runtime.pipeline import collide_after_offsets

    groom = _straight_groom()
    depth = SphericalDepthMap(np.zeros(3), np.full((32, 64), 0.09, dtype=np.float32))
    collide_after_offsets(groom.strands, depth, groom.style.collision.margin)


def _cluster(folder: str) -> None:
    """The clustering's kernels (stdlib:default's growing clusters), on the straight groom."""
    from hairc.runtime.cluster import cluster_strands
    from hairc.runtime.pipeline import stage

    groom = _straight_groom()
    style = groom.style
    cluster_strands(groom.strands, style.cluster, stage(style.seed, "cluster"))


def _head(folder: str) -> None:
    """The depth map's and ray grid's kernels, for a head of the user's own (a style on the
    built-in head reads its depth map and ray grid from `memo.SHIPPED` and compiles none of
    them), on the sphere."""
    import numpy as np

    from hairc.runtime.collision import build_depth_map, build_ray_grid

    mesh = _sphere()
    build_depth_map(mesh, np.zeros(3), 32)
    build_ray_grid(mesh, np.zeros(3), 32)


def _render(folder: str) -> None:
    from hairc.runtime.pipeline import render_groom

    render_groom(_straight_groom())


def _export(folder: str) -> None:
    from hairc.runtime.export import write_groom

    groom = _straight_groom()
    for ext in (".glb", ".obj"):
        write_groom(groom, os.path.join(folder, "warmup" + ext), None)


_PART = {
    "grow": _grow, "head": _head, "noise": _noise, "curl": _curl, "cluster": _cluster,
    "collide": _collide, "render": _render, "export": _export,
}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--part"]:
        from pathlib import Path

        from hairc.runtime.jit import claim

        progress = argv[3] if argv[2:3] == ["--progress"] else None
        with tempfile.TemporaryDirectory() as folder:
            for part in argv[1].split(","):
                if progress is not None and not claim(Path(progress), part):
                    continue  # the command took it (`jit.CompileAhead.wait_for`)
                _PART[part](folder)
                if progress is not None:  # `jit.CompileAhead.wait_for` reads it
                    with open(progress, "a", encoding="utf-8") as f:
                        f.write(part + "\n")
        return 0
    from hairc.runtime.jit import cache_root

    where = cache_root() / "numba"
    print(
        f"hairc: compiling its kernels for this machine, once (about 20 s on 2 cores; "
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
