"""Exporters (§5's "good interface to rendering and animation"): glTF 2.0 (.glb / .gltf),
USD (.usda / .usdc) and Wavefront OBJ (.obj), each written atomically.

Every exporter takes the strands, the head mesh and the render settings (for widths and
colours the strands do not carry: the same taper and seeded colour jitter as `render`), in
metres with Y up. `write_groom` dispatches on the format name the CLI gives.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from hairc import ir
from hairc.errors import OutputError
from hairc.files import check_folder
from hairc.ir import formats, presets
from hairc.runtime import parallel
from hairc.runtime.colour import srgb_to_linear, strand_colours, strand_widths
from hairc.runtime.kernel_ops import max2, min2
from hairc.runtime.strands import Strands
from hairc.runtime.streams import stage


def vertex_widths(strands: Strands, settings: ir.Render | None) -> np.ndarray:
    """float32 (V,): the strands' widths, else the render settings' root-to-tip taper, else
    the default root width all along."""
    if strands.width is not None or settings is not None:
        return strand_widths(strands, settings)  # type: ignore[arg-type]
    return np.full(strands.points.shape[0], presets.ROOT_WIDTH, dtype=np.float32)


def strand_base_colours(
    strands: Strands, settings: ir.Render | None, seed: Any = 0
) -> tuple[np.ndarray, bool]:
    """(colours float32, per_vertex): the strands' own linear colours per vertex (V, 3), or
    the render settings' hair colour with its seeded jitter per strand (N, 3)."""
    if strands.colour is not None:
        return np.ascontiguousarray(strands.colour, dtype=np.float32), True
    if settings is None:
        plain = srgb_to_linear(presets.HAIR_COLOUR).astype(np.float32)
        return np.ascontiguousarray(np.broadcast_to(plain, (strands.count, 3))), False
    return strand_colours(strands, settings, np.random.default_rng(seed)), False


@njit(**parallel.KERNEL)
def _colours_unorm16(lo, hi, colours, per_vertex, offsets, out):
    for s in range(lo, hi):
        for i in range(offsets[s], offsets[s + 1]):
            row = colours[i] if per_vertex else colours[s]
            for k in range(3):
                v = min2(max2(row[k], 0.0), 1.0)
                out[i, k] = np.uint16(v * 65535.0 + 0.5)
            out[i, 3] = 65535


def vertex_colours_unorm16(
    colours: np.ndarray, per_vertex: bool, offsets: np.ndarray
) -> np.ndarray:
    """uint16 (V, 4): linear RGB in 0..65535 and opaque alpha, per vertex."""
    out = np.empty((int(offsets[-1]), 4), dtype=np.uint16)
    offs = np.ascontiguousarray(offsets, dtype=np.int64)
    parallel.over(len(offs) - 1, _colours_unorm16, colours, per_vertex, offs, out, grain=64)
    return out


@njit(**parallel.KERNEL)
def _vertex_colours(lo, hi, colours, offsets, out):
    for s in range(lo, hi):
        for i in range(offsets[s], offsets[s + 1]):
            out[i, 0] = colours[s, 0]
            out[i, 1] = colours[s, 1]
            out[i, 2] = colours[s, 2]


def vertex_colours(colours: np.ndarray, per_vertex: bool, offsets: np.ndarray) -> np.ndarray:
    """float32 (V, 3): linear colour per vertex."""
    if per_vertex:
        return colours
    out = np.empty((int(offsets[-1]), 3), dtype=np.float32)
    _vertex_colours_into(colours, offsets, out)
    return out


def _vertex_colours_into(colours: np.ndarray, offsets: np.ndarray, out: np.ndarray) -> None:
    """out (V, 3) = each strand's colour (N, 3) at each of its vertices."""
    offs = np.ascontiguousarray(offsets, dtype=np.int64)
    parallel.over(len(offs) - 1, _vertex_colours, colours, offs, out, grain=64)


@njit(**parallel.KERNEL)
def _line_indices(lo, hi, offsets, out):
    for s in range(lo, hi):
        base = offsets[s] - s  # segments before strand s
        for i in range(offsets[s], offsets[s + 1] - 1):
            k = base + (i - offsets[s])
            out[k, 0] = i
            out[k, 1] = i + 1


def line_indices(offsets: np.ndarray) -> np.ndarray:
    """uint32 (S, 2): the vertex pairs of every strand segment (S = V - N)."""
    offs = np.ascontiguousarray(offsets, dtype=np.int64)
    segments = int(offs[-1]) - (offs.shape[0] - 1)
    if offs[-1] >= 2**32:
        raise OutputError("more than 2^32 vertices cannot be indexed with uint32")
    out = np.empty((segments, 2), dtype=np.uint32)
    parallel.over(len(offs) - 1, _line_indices, offs, out, grain=64)
    return out


def head_colour(settings: ir.Render | None) -> np.ndarray:
    """The head's linear colour (the IR holds sRGB)."""
    return srgb_to_linear(settings.head_colour if settings else presets.HEAD_COLOUR)


def _gltf(groom: Any, path: str, seed: Any, binary: bool) -> None:
    from hairc.runtime.export.gltf import write_gltf

    style = groom.style
    write_gltf(path, groom.strands, groom.head, style.render, seed=seed, binary=binary)


def _usd(groom: Any, path: str, seed: Any) -> None:
    from hairc.runtime.export.usd import write_usd

    write_usd(path, groom.strands, groom.head, groom.style.render, seed=seed)


def _obj(groom: Any, path: str, seed: Any) -> None:
    from hairc.runtime.export.obj import write_obj

    write_obj(path, groom.strands, groom.head)


def _cyhair(groom: Any, path: str, seed: Any) -> None:
    """cyHair with every vertex's width and colour, made block by block as the file is written
    (`vertex_widths` and `vertex_colours` over each block's strands: the same values, without
    holding 16 bytes a point more than the groom)."""
    from hairc.runtime.formats.cyhair import write_cyhair

    strands, settings = groom.strands, groom.style.render
    colours, per_vertex = strand_base_colours(strands, settings, seed)
    offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)

    def block(s0: int, s1: int) -> Strands:
        a, b = int(offsets[s0]), int(offsets[s1])
        return Strands(
            points=strands.points[a:b],
            offsets=offsets[s0 : s1 + 1] - a,
            region=strands.region[s0:s1],
            root_normal=strands.root_normal[s0:s1],
            root_map=strands.root_map[s0:s1],
            width=None if strands.width is None else strands.width[a:b],
        )

    def widths(s0: int, s1: int, out: np.ndarray) -> None:
        out[:] = vertex_widths(block(s0, s1), settings)

    def colour(s0: int, s1: int, out: np.ndarray) -> None:
        a, b = int(offsets[s0]), int(offsets[s1])
        if per_vertex:
            out[:] = colours[a:b]
        else:
            _vertex_colours_into(colours[s0:s1], offsets[s0 : s1 + 1] - a, out)

    write_cyhair(path, strands.points, strands.offsets, thickness=widths, colour=colour)


def _usc(groom: Any, path: str, seed: Any) -> None:
    """USC-HairSalon .data, as hair datasets use it: the strands' points, metres, Y up."""
    from hairc.runtime.formats.usc import write_usc

    write_usc(path, groom.strands.points, groom.strands.offsets)


def _npz(groom: Any, path: str, seed: Any) -> None:
    """NumPy .npz: the strands' arrays (points, offsets, roots, lengths, regions), as the
    Python API's groom holds them (export/npz.py)."""
    from hairc.runtime.export.npz import write_npz

    write_npz(path, groom.strands, tuple(r.name for r in groom.style.regions))


TFX_VERTICES = 32  # vertices per strand in a TressFX file (a power of two its simulation takes)


def _tfx(groom: Any, path: str, seed: Any) -> None:
    """TressFX 4.0, what game engines load: every strand resampled by arc length to
    TFX_VERTICES vertices (TressFX needs one count for all), metres, in TressFX's own frame
    (DirectX, left-handed: z negated, as AMD's samples; read it back with flip: [z])."""
    from hairc.runtime.formats.tfx import write_tfx

    points, offsets = resample_strands(groom.strands.points, groom.strands.offsets, TFX_VERTICES)
    points[:, 2] = -points[:, 2]
    write_tfx(path, points, offsets, version=4)


def resample_strands(
    points: np.ndarray, offsets: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """Every strand as `count` vertices evenly spaced along its arc length, roots and tips
    kept: (points float32 (N * count, 3), offsets int64 (N + 1,))."""
    pts = np.asarray(points, dtype=np.float64)
    offs = np.asarray(offsets, dtype=np.int64)
    n = len(offs) - 1
    strand = np.repeat(np.arange(n), np.diff(offs))
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    seg[offs[1:-1] - 1] = 0.0  # no segment joins one strand's tip to the next one's root
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    arc -= np.repeat(arc[offs[:-1]], np.diff(offs))  # from each strand's root
    total = arc[offs[1:] - 1]
    u = arc / np.where(total > 0.0, total, 1.0)[strand]
    key = 2.0 * strand + u  # strand-major, each strand's u in [0, 1]
    target = 2.0 * np.repeat(np.arange(n), count) + np.tile(np.linspace(0.0, 1.0, count), n)
    lo = np.searchsorted(key, target, side="right") - 1
    first = np.repeat(offs[:-1], count)
    last = np.repeat(offs[1:] - 2, count)  # the last segment's start
    lo = np.clip(lo, first, np.maximum(last, first))
    hi = np.minimum(lo + 1, np.repeat(offs[1:] - 1, count))
    du = key[hi] - key[lo]
    w = np.where(du > 0.0, (target - key[lo]) / np.where(du > 0.0, du, 1.0), 0.0)
    out = pts[lo] + np.clip(w, 0.0, 1.0)[:, None] * (pts[hi] - pts[lo])
    return out.astype(np.float32), np.arange(n + 1, dtype=np.int64) * count


# output format (ir.formats, those with `output`) -> its writer (groom, path, colour seed)
WRITERS: dict[str, Callable[[Any, str, Any], None]] = {
    "glb": lambda groom, path, seed: _gltf(groom, path, seed, binary=True),
    "gltf": lambda groom, path, seed: _gltf(groom, path, seed, binary=False),
    "usd": _usd,
    "obj": _obj,
    "cyhair": _cyhair,
    "usc": _usc,
    "tfx": _tfx,
    "npz": _npz,
}


def output_format(output: str | os.PathLike[str], fmt: str | None = None) -> str:
    """The format a groom is written to `output` in: `fmt`, or else by the extension; checked
    with the output's folder before any work (OutputError)."""
    path = str(output)
    if fmt is None:
        found = formats.by_extension(path, "output")
        if found is None:
            raise OutputError(
                f"cannot tell the output format of '{path}'",
                hint=f"use {' '.join(formats.extensions('output'))}, or --format",
            )
        fmt = found.name
    if fmt not in WRITERS:
        raise OutputError(
            f"unknown export format {fmt!r}",
            hint=f"use one of {', '.join(formats.OUTPUT_FORMATS)}",
            path=path,
        )
    check_folder(path)
    return fmt


def write_groom(groom: Any, output: str | os.PathLike[str], fmt: str | None = None) -> None:
    """Write a grown groom (`.strands`, `.head`, `.style`) in `fmt` (see `output_format`).
    Colours use the render's seed stream."""
    path = str(output)
    fmt = output_format(path, fmt)
    WRITERS[fmt](groom, path, stage(groom.style.seed, "render"))
