"""§5 a path-traced final render through Mitsuba 3 (`hairc render --engine mitsuba`).

The built-in renderer (frame.py) stays the fast default; this engine renders the same groom and
the same `ir.Render` settings physically: the hair as round cubic B-spline curves
(`bsplinecurve`) with Mitsuba's `hair` BSDF (Chiang et al. 2016), the head as a triangle mesh
with a diffuse skin, in one scene built from the IR alone:

- camera: the same eye, target, up (`camera.camera_basis`) and vertical field of view as the
  built-in renderer, so both frame the picture alike (tested);
- lights: each directional light a `directional` emitter of irradiance pi x colour x
  intensity (so a white Lambertian surface facing it shows colour x intensity, as in the
  built-in renderer), `ambient` a uniform `constant` environment of that radiance; each
  emitter is sampled in proportion to the light it gives such a surface (Mitsuba's default,
  uniform choice, leaves the key light out of a quarter of the samples: speckled skin);
- the background is not an emitter: the camera sees the hair and the head over it (alpha),
  and the picture is composited over `background` unless it is transparent;
- the head: one mesh per face colour (the scalp colour under the regions, the skin elsewhere),
  two-sided diffuse;
- the hair: the strands' vertices as B-spline control points (root and tip doubled, so every
  strand has the four points a B-spline needs and its curve starts and ends within a twelfth
  of a step of them), radius half the width (`colour.strand_widths`), written to a temporary
  curve file (one control point "x y z radius" a line, a blank line between strands); the
  BSDF's absorption from the style's melanin, or the absorption that shows its colour
  (`colour.hair_absorption`, Chiang et al. 2016's Eq. 9). `hair_colour_variation` shades
  strands alike to the built-in renderer's jitter (the same seeded stream), in COLOUR_GROUPS
  groups of strands of similar brightness, one curve shape and BSDF each.

It runs on the CPU, in Mitsuba's `scalar_rgb` variant (Embree curves, every core): the LLVM
variants need a matching system libLLVM, which a pip install does not bring. The render is
deterministic: a fixed sampler seed from the style's, fixed 32 x 32 blocks (Mitsuba's block
size otherwise depends on the thread count) and a box pixel filter (blocks write disjoint
pixels, so the order threads finish in does not change a bit). Same script, same seed, same
bytes on one machine.

The result is what the built-in renderer returns: linear RGBA float32, alpha premultiplied.
Mitsuba is an optional extra (`pip install 'hairc[mitsuba]'`); without it `load()` raises
DependencyError, which the command line reports (exit 3)."""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from hairc import ir
from hairc.errors import BudgetError, DependencyError
from hairc.ir.limits import DEFAULT_SPP, MAX_SPP
from hairc.runtime import parallel
from hairc.runtime.camera import FAR, NEAR, camera_basis
from hairc.runtime.colour import (
    absorption_colours,
    colour_absorptions,
    hair_absorption,
    srgb_to_linear,
    strand_colours,
    strand_widths,
)
from hairc.runtime.kernel_ops import HELPER, as_int, max2, min2
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.strands import Strands
from hairc.runtime.streams import substream

VARIANT = "scalar_rgb"
EXTRA = "pip install 'hairc[mitsuba]'"
MAX_DEPTH = 16  # path length: light hair scatters many times before it is dark
RR_DEPTH = 5  # Russian roulette from this depth on
BLOCK_SIZE = 32
COLOUR_GROUPS = 8  # strands of one brightness share a curve shape and a BSDF
MAX_COORDINATE = 999.0  # metres: the curve file's fixed-width numbers hold |x| < 1000
_SAMPLER_STREAM = 1  # the sampler's seed: a substream of the render stream (jitter: the stream)


# ---------------------------------------------------------------- loading Mitsuba
def load() -> Any:
    """The `mitsuba` module with the `scalar_rgb` variant set, or DependencyError (one line
    that names the extra to install) when it is not installed or does not load."""
    try:
        import mitsuba as mi
    except Exception as exc:  # ImportError, or a broken native library
        raise DependencyError(
            f"--engine mitsuba needs Mitsuba 3, which is not installed ({_reason(exc)}): {EXTRA}"
        ) from None
    try:
        if mi.variant() != VARIANT:
            mi.set_variant(VARIANT)
    except Exception as exc:
        raise DependencyError(
            f"--engine mitsuba needs Mitsuba 3's {VARIANT} variant, which does not load here "
            f"({_reason(exc)}): {EXTRA}"
        ) from None
    mi.set_log_level(mi.LogLevel.Error)
    return mi


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def check_spp(spp: int) -> int:
    if not 1 <= spp <= MAX_SPP:
        raise BudgetError(
            f"{spp} samples per pixel is outside 1..{MAX_SPP}",
            hint=f"the default is {DEFAULT_SPP}; noise falls as 1 / sqrt(spp)",
        )
    return spp


# ---------------------------------------------------------------- the picture
def render(
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render,
    seed: int | np.random.SeedSequence = 0,
    *,
    spp: int = DEFAULT_SPP,
    face_colours: np.ndarray | None = None,
    stats: dict[str, float] | None = None,
) -> np.ndarray:
    """Path-trace the groom and the head: linear RGBA float32 (height, width, 4), alpha
    premultiplied, composited over the background unless it is transparent.

    `seed` drives the per-strand colour jitter (the built-in renderer's stream) and the
    sampler; `face_colours` (F, 3), linear, colours the head per triangle (default:
    settings.head_colour). When `stats` is a dict it receives the seconds of each stage."""
    mi = load()
    check_spp(spp)
    seeds = np.random.SeedSequence(seed) if isinstance(seed, int) else seed
    clock = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hairc-mitsuba-") as folder:
        scene = scene_description(
            mi, Path(folder), strands, head, settings, seeds, spp=spp, face_colours=face_colours
        )
        files = time.perf_counter()
        loaded = mi.load_dict(scene)
        built = time.perf_counter()
        sampler_seed = int(substream(seeds, _SAMPLER_STREAM).generate_state(1)[0])
        image = np.array(mi.render(loaded, seed=sampler_seed, spp=spp), dtype=np.float32)
        done = time.perf_counter()
    if stats is not None:
        stats.update(
            {"files": files - clock, "load + BVH": built - files, "path tracing": done - built}
        )
    image = np.nan_to_num(image.reshape(settings.height, settings.width, 4), nan=0.0)
    image[..., 3] = np.clip(image[..., 3], 0.0, 1.0)
    if not settings.transparent:
        keep = 1.0 - image[..., 3:4]
        image[..., :3] += keep * srgb_to_linear(settings.background).astype(np.float32)
        image[..., 3] = 1.0
    return np.ascontiguousarray(image, dtype=np.float32)


def scene_description(
    mi: Any,
    folder: Path,
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render,
    seeds: np.random.SeedSequence,
    *,
    spp: int,
    face_colours: np.ndarray | None = None,
) -> dict[str, Any]:
    """The Mitsuba scene (a `load_dict` dictionary) of the groom, the head and the settings;
    the meshes and curve files it names are written to `folder`."""
    scene: dict[str, Any] = {
        "type": "scene",
        "integrator": {
            "type": "path",
            "max_depth": MAX_DEPTH,
            "rr_depth": RR_DEPTH,
            "hide_emitters": True,
            "block_size": BLOCK_SIZE,
        },
        "sensor": _sensor(mi, settings, spp),
    }
    for i, light in enumerate(settings.lights):
        d = np.asarray(light.direction, dtype=np.float64)
        if np.linalg.norm(d) <= 0.0:
            continue
        radiance = srgb_to_linear(light.colour) * light.intensity * math.pi
        scene[f"light_{i}"] = {
            "type": "directional",
            "direction": [float(x) for x in -d / np.linalg.norm(d)],  # the way light travels
            "irradiance": _rgb(radiance),
            "sampling_weight": max(_luminance(radiance) / math.pi, 1e-6),
        }
    if settings.ambient > 0.0:
        scene["ambient"] = {
            "type": "constant",
            "radiance": _rgb([settings.ambient] * 3),
            "sampling_weight": float(settings.ambient),
        }
    if head is not None and head.faces.shape[0]:
        scene.update(_head_shapes(folder, head, settings, face_colours))
    if strands is not None and strands.count:
        scene.update(_hair_shapes(folder, strands, settings, seeds))
    return scene


def _luminance(rgb: Any) -> float:
    r, g, b = (float(x) for x in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def _rgb(value: Any) -> dict[str, Any]:
    return {"type": "rgb", "value": [float(x) for x in value]}


def _sensor(mi: Any, settings: ir.Render, spp: int) -> dict[str, Any]:
    eye, _right, up, forward = camera_basis(settings.camera)
    return {
        "type": "perspective",
        "fov": math.degrees(settings.camera.fov),
        "fov_axis": "y",  # the built-in camera's fov is vertical
        "near_clip": NEAR,
        "far_clip": FAR,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=[float(x) for x in eye],
            target=[float(x) for x in eye + forward],
            up=[float(x) for x in up],
        ),
        "film": {
            "type": "hdrfilm",
            "width": int(settings.width),
            "height": int(settings.height),
            "pixel_format": "rgba",
            "component_format": "float32",
            "rfilter": {"type": "box"},
        },
        "sampler": {"type": "independent", "sample_count": int(spp)},
    }


# ---------------------------------------------------------------- the head
def _head_shapes(
    folder: Path, head: TriangleMesh, settings: ir.Render, face_colours: np.ndarray | None
) -> dict[str, Any]:
    """One PLY mesh per distinct face colour, each with a two-sided diffuse BSDF."""
    faces = np.asarray(head.faces, dtype=np.int32)
    if face_colours is None:
        colours = np.tile(srgb_to_linear(settings.head_colour), (faces.shape[0], 1))
    else:
        colours = np.asarray(face_colours, dtype=np.float64).reshape(faces.shape[0], 3)
    palette, which = np.unique(colours, axis=0, return_inverse=True)
    which = which.reshape(-1)
    vertices = np.asarray(head.vertices, dtype=np.float32)
    normals = np.asarray(head.vertex_normals(), dtype=np.float32)
    shapes: dict[str, Any] = {}
    for k, colour in enumerate(palette):
        path = folder / f"head_{k}.ply"
        write_ply(path, vertices, normals, faces[which == k])
        shapes[f"head_{k}"] = {
            "type": "ply",
            "filename": str(path),
            "bsdf": {
                "type": "twosided",
                "bsdf": {"type": "diffuse", "reflectance": _rgb(np.clip(colour, 0.0, 1.0))},
            },
        }
    return shapes


def write_ply(path: Path, vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> None:
    """A binary little-endian PLY of positions, vertex normals and triangles."""
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {vertices.shape[0]}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {faces.shape[0]}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    vertex_rows = np.concatenate([vertices, normals], axis=1).astype("<f4")
    face_rows = np.empty(faces.shape[0], dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face_rows["n"] = 3
    face_rows["i"] = faces
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(vertex_rows.tobytes())
        f.write(face_rows.tobytes())


# ---------------------------------------------------------------- the hair
def _hair_shapes(
    folder: Path, strands: Strands, settings: ir.Render, seeds: np.random.SeedSequence
) -> dict[str, Any]:
    """The strands as B-spline curve shapes, grouped by colour, each with a hair BSDF."""
    points = np.ascontiguousarray(strands.points, dtype=np.float32)
    if points.size and float(np.max(np.abs(points))) > MAX_COORDINATE:
        raise BudgetError(
            f"a strand lies more than {MAX_COORDINATE:g} m from the origin, beyond what the "
            "path tracer's curve files hold",
            hint="scale the head and its hair to metres",
        )
    radii = np.ascontiguousarray(0.5 * strand_widths(strands, settings), dtype=np.float32)
    group, absorptions = colour_groups(strands, settings, seeds)
    shapes: dict[str, Any] = {}
    offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)
    for k, sigma_a in enumerate(absorptions):
        members = np.flatnonzero(group == k).astype(np.int64)
        if members.size == 0:
            continue
        path = folder / f"hair_{k}.txt"
        path.write_bytes(curve_text(points, radii, offsets, members))
        shapes[f"hair_{k}"] = {
            "type": "bsplinecurve",
            "filename": str(path),
            "bsdf": _hair_bsdf(settings, sigma_a, len(absorptions)),
        }
    return shapes


def _hair_bsdf(settings: ir.Render, sigma_a: np.ndarray, groups: int) -> dict[str, Any]:
    melanin = settings.hair_melanin
    if melanin is not None and groups == 1:
        return {
            "type": "hair",
            "eumelanin": float(melanin.eumelanin),
            "pheomelanin": float(melanin.pheomelanin),
        }
    scale = float(np.max(sigma_a))  # an `rgb` value is kept within 0..1, `scale` carries it
    value = sigma_a / scale if scale > 0.0 else np.zeros(3)
    return {"type": "hair", "sigma_a": _rgb(value), "scale": scale if scale > 0.0 else 1.0}


def colour_groups(
    strands: Strands, settings: ir.Render, seeds: np.random.SeedSequence
) -> tuple[np.ndarray, np.ndarray]:
    """(group int64 (N,), absorptions float64 (G, 3)): strands binned by brightness into at
    most COLOUR_GROUPS groups of equal brightness range, and each group's absorption (that of
    its mean colour). The colours are the built-in renderer's: the strands' own, or the hair
    colour with its seeded jitter (`colour.strand_colours`, the same stream); with no jitter,
    one group of exactly `colour.hair_absorption`."""
    base = hair_absorption(settings)
    n = strands.count
    if strands.colour is None and settings.hair_colour_variation <= 0.0:
        return np.zeros(n, dtype=np.int64), base[None, :]
    if strands.colour is not None:
        per_vertex = np.asarray(strands.colour, dtype=np.float64)
        sums = np.add.reduceat(per_vertex, strands.offsets[:-1], axis=0)
        colours = sums / strands.counts[:, None]
    else:
        jittered = strand_colours(strands, settings, np.random.default_rng(seeds))
        plain = srgb_to_linear(settings.hair_colour)
        factor = jittered.astype(np.float64).mean(axis=1) / max(float(plain.mean()), 1e-12)
        colours = absorption_colours(base)[None, :] * factor[:, None]  # exact for melanin
    brightness = colours.mean(axis=1)
    lo, hi = float(brightness.min()), float(brightness.max())
    if hi - lo <= 1e-9:
        return np.zeros(n, dtype=np.int64), colour_absorptions(colours[:1])
    group = np.minimum(((brightness - lo) / (hi - lo) * COLOUR_GROUPS).astype(np.int64),
                       COLOUR_GROUPS - 1)  # fmt: skip
    used = np.unique(group)
    group = np.searchsorted(used, group)
    means = np.stack([colours[group == k].mean(axis=0) for k in range(used.size)])
    return group, colour_absorptions(means)


# ---------------------------------------------------------------- the curve file
# One control point a line, fixed width: sign, 3 integer digits, '.', 8 decimals (10 nm) for
# x y z; 3 integer digits and 9 decimals for the radius; a blank line after each strand.
_POSITION_DECIMALS = 8
_RADIUS_DECIMALS = 9
_FIELD = 13  # characters of one number
_LINE = 4 * _FIELD + 3 + 1  # four numbers, three spaces, a newline


@njit(**HELPER)
def _put_number(buf, at, value, decimals, signed):
    """Write `value` fixed-point at buf[at:at + _FIELD]: [sign] integer digits '.' decimals,
    right-aligned with leading zeros, so every line of the file has the same length."""
    scale = 10**decimals
    negative = value < 0.0
    q = as_int(math.floor(abs(value) * scale + 0.5))
    whole = q // scale
    frac = q - whole * scale
    end = at + _FIELD
    for i in range(decimals):
        buf[end - 1 - i] = 48 + frac % 10
        frac //= 10
    point = end - 1 - decimals
    buf[point] = 46  # '.'
    first = at + 1 if signed else at
    for i in range(point - first):
        buf[point - 1 - i] = 48 + whole % 10
        whole //= 10
    if signed:
        buf[at] = 45 if negative and q > 0 else 48  # '-' or a leading zero


@njit(**parallel.KERNEL)
def _format_curves(lo, hi, points, radii, offsets, members, starts, buf):
    for m in range(lo, hi):
        s = members[m]
        a = offsets[s]
        b = offsets[s + 1]
        at = starts[m]
        for k in range(b - a + 2):  # the root and the tip twice
            i = a + min2(max2(k - 1, 0), b - a - 1)
            for c in range(3):
                _put_number(buf, at + c * (_FIELD + 1), points[i, c], _POSITION_DECIMALS, True)
                buf[at + c * (_FIELD + 1) + _FIELD] = 32
            _put_number(buf, at + 3 * (_FIELD + 1), radii[i], _RADIUS_DECIMALS, False)
            buf[at + _LINE - 1] = 10
            at += _LINE
        buf[at] = 10  # the blank line that ends the strand


def curve_text(
    points: np.ndarray, radii: np.ndarray, offsets: np.ndarray, members: np.ndarray
) -> bytes:
    """Mitsuba's curve file (one control point "x y z radius" a line, strands separated by a
    blank line) of the strands `members`, root and tip doubled."""
    lines = np.diff(offsets)[members] + 2
    sizes = lines * _LINE + 1
    starts = np.zeros(members.shape[0], dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    buf = np.empty(int(sizes.sum()), dtype=np.uint8)
    radii = np.clip(radii, 0.0, MAX_COORDINATE)
    parallel.over(
        len(members), _format_curves, points, radii, offsets, members, starts, buf, grain=64
    )
    return buf.tobytes()
