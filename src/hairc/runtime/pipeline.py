"""The runtime, in order: a pure function of the IR.

    head      (head.py)       the head mesh, built in or loaded; the reference head fitted
              (landmarks.py)  onto it, and the style grown on the head mapped back onto
                              the reference (the strands mapped forth at the end)
    scalp     (scalp.py)      §2  scalp centroid, best-fit sphere, roots inside the regions
    collision (collision.py)  §3.2 the spherical depth map of scalp and face
    shearing  (shearing.py)   §2  a length per root (BSP or diamond)
    sweeps    (sweeps.py)     §3.4 the original sweeps (straight or imported)
    trace     (trace.py)      §3.2 field lines of the primitives (fields.py), with pliability
    offset    (offset.py)     §4.1-4.3 curliness, its parameters from multi-scale noise
    cluster   (cluster.py)    §4.4 pull strands towards their cell's representative
    render    (render/)       §5  or export (export/, formats/); colours, widths: colour.py

Randomness flows from the style's seed through named streams (`streams.stage(seed, name)`), so
a stage added later does not reshuffle the roots. Budgets are checked before the work they
bound."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__, ir
from ..errors import BudgetError, InputError
from . import jit, landmarks, stage_cache
from .mesh import TriangleMesh
from .stage_cache import StageCache
from .strands import Strands
from .streams import stage

MEMORY_BUDGET = 6 * 1024**3  # bytes the tracer's buffers may take


@dataclass
class Groom:
    style: ir.Style
    head: TriangleMesh
    centroid: np.ndarray
    strands: Strands
    timings: dict[str, float] = field(default_factory=dict)
    # seconds of the parts of a stage: the offset stage's "offsets", "cluster" and "collision
    # pass" (a stage taken from a cache has none); within `timings`' stages, not beside them
    parts: dict[str, float] = field(default_factory=dict)
    # the reference head's fit onto this head (4x4, `landmarks.fit`); None: grown as written
    fit: np.ndarray | None = None


def grow(
    style: ir.Style,
    *,
    verbose: bool = False,
    cache: StageCache | None = None,
    on_stage: Callable[[str, float], None] | None = None,
) -> Groom:
    """The groom of `style`; with a `cache` (stage_cache.py) the stages whose inputs it has
    seen are taken from it (the same bytes: `hairc watch`). `on_stage(name, seconds)` is
    called as each stage ends (the command line's progress bar)."""
    from .collision import build_depth_map
    from .scalp import sample_roots, scalp_frame
    from .shearing import strand_lengths
    from .sweeps import build_sweep
    from .trace import trace_strands

    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now
        if on_stage is not None:
            on_stage(name, timings[name])

    run = stage_cache.runner(style, cache)  # run(stage, fn): fn(), or its output kept
    world_head, fitted = run("head", lambda: _head_and_fit(style))
    head = world_head if fitted is None else fitted[1]  # the style grows on the reference head
    lap("head")
    frame, roots = run("scalp", lambda: (
        f := scalp_frame(head),
        sample_roots(
            head, f, style.regions, style.hairs,
            np.random.default_rng(stage(style.seed, "roots")), style.density,
        ),
    ))  # fmt: skip
    lap("scalp")
    depth = run("collision", lambda: (
        build_depth_map(head, frame.centroid, style.collision.resolution)
        if style.collision.enabled
        else None
    ))  # fmt: skip
    lap("collision")
    lengths = run("shearing", lambda: strand_lengths(roots, style.regions, style.length, frame))
    check_step_budget(style, lengths)
    lap("shearing")
    sweep = run("sweeps", lambda: build_sweep(style.sweep, roots.positions))
    lap("sweeps")
    root_map = np.stack([roots.azimuth, roots.polar], axis=1)
    traced = run("trace", lambda: trace_strands(
        roots.positions,
        roots.normals,
        lengths,
        roots.region,
        style,
        frame.centroid,
        depth,
        sweep,
        root_map,
    ))  # fmt: skip
    lap("trace")
    # without a cache nothing else has the traced strands, and the offsets, the clustering
    # and the push move their points in place (one array of the groom's points in all, no
    # page of it touched anew); a cached trace's stay as they are, each later step's points a
    # new array, freed once the next has its own
    own = cache is None
    parts: dict[str, float] = {}
    strands = run("offset+cluster", lambda: _offsets(traced.strands, style, frame, depth, own,
                                                     parts))  # fmt: skip
    lap("offset+cluster")
    if fitted is None:
        return Groom(style, head, frame.centroid, strands, timings, parts=parts)
    m = fitted[0]
    normal = strands.root_normal.astype(np.float64) @ np.linalg.inv(m[:3, :3])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)
    strands = dataclasses.replace(
        strands,
        points=landmarks.apply(m, strands.points).astype(np.float32),
        root_normal=normal.astype(np.float32),
    )
    centroid = landmarks.apply(m, frame.centroid[None, :])[0]
    timings["fit"] = time.perf_counter() - clock
    return Groom(style, world_head, centroid, strands, timings, parts=parts, fit=m)


def _head_and_fit(style: ir.Style) -> tuple[TriangleMesh, tuple | None]:
    """The head stage: the style's head mesh, and its fit (`_fit`)."""
    from .head import load_head

    world_head = load_head(style.head)
    return world_head, _fit(style, world_head)


def _offsets(
    strands: Strands, style: ir.Style, frame, depth, own: bool, parts: dict[str, float]
) -> Strands:
    """§4: curls and clustering, and the vertices they moved into the head pushed out; `own`:
    nothing else holds the strands, and each step moves their points in place (the same
    values). `parts` receives each part's seconds (`Groom.parts`)."""
    jit.ahead("noise")  # a first run: their kernels from the second process (jit.CompileAhead)
    jit.ahead("curl")
    strands = curl_and_cluster(strands, style, frame.centroid, own, parts)
    moved = style.curl is not None or (style.cluster is not None and style.cluster.amount > 0)
    start = time.perf_counter()
    if depth is not None and moved:
        jit.ahead("collide")
        strands = collide_after_offsets(strands, depth, style.collision.margin, own)
    parts["collision pass"] = time.perf_counter() - start
    return strands


def fitted_head(style: ir.Style, world_head: TriangleMesh) -> TriangleMesh:
    """The head the style grows on: `world_head` mapped back onto the reference head when the
    style is fitted to it (`_fit`), else `world_head` itself."""
    fitted = _fit(style, world_head)
    return world_head if fitted is None else fitted[1]


def _fit(style: ir.Style, world_head: TriangleMesh) -> tuple[np.ndarray, TriangleMesh] | None:
    """(T, the head mapped by T^-1) when the style is fitted onto its head (`landmarks.fit`):
    the reference head's frame, where the style's positions were written, carrying the world
    head's scalp; None when the style grows as written."""
    from .scalp import infer_scalp, scalp_frame

    if not style.head.fit:
        return None
    if isinstance(style.head, ir.BuiltinHead):
        m = landmarks.fit(style.head, world_head, np.zeros(3))
    else:
        if world_head.scalp is None:  # inferred where the head is Y up: in the world
            world_head = dataclasses.replace(world_head, scalp=infer_scalp(world_head))
        m = landmarks.fit(style.head, world_head, scalp_frame(world_head).centroid)
    if m is None:
        return None
    return m, landmarks.mapped_mesh(world_head, np.linalg.inv(m))


def check_inputs(style: ir.Style) -> None:
    """Read the files a style names as `grow` would (the head mesh with its scalp, the sweep's
    strands, the painted maps), raising the InputError `grow` would, with `path` set; `hairc
    check` runs it so that it does not pass what `build` then rejects."""
    from .head import load_head
    from .scalp import scalp_frame
    from .sweeps import load_sweep_curves

    if isinstance(style.head, ir.MeshHead):
        try:
            scalp_frame(load_head(style.head))
        except InputError as exc:
            exc.path = style.head.path
            raise
    if isinstance(style.sweep, ir.CurveSweep):
        try:
            load_sweep_curves(style.sweep)
        except InputError as exc:
            exc.path = style.sweep.path
            raise
    from .maps import check, maps_of

    for painted in maps_of(style):
        check(painted)


def curl_and_cluster(
    strands: Strands,
    style: ir.Style,
    centroid: np.ndarray,
    own: bool = False,
    parts: dict[str, float] | None = None,
) -> Strands:
    """The offset stage (§4.2) and then the clustering (§4.4), in place when `own` (as
    `_offsets`); `parts`, where given, receives the seconds of "offsets" and "cluster"."""
    from .cluster import cluster_strands
    from .offset import offset_strands

    seconds = {"offsets": 0.0, "cluster": 0.0}
    if strands.count:
        start = time.perf_counter()
        out = strands.points if own else None
        strands = offset_strands(strands, style.curl, centroid, stage(style.seed, "curl"), out)
        middle = time.perf_counter()
        jit.ahead("cluster")  # a first run: as "curl" in `_offsets`
        out = strands.points if own else None
        strands = cluster_strands(strands, style.cluster, stage(style.seed, "cluster"), out)
        seconds = {"offsets": middle - start, "cluster": time.perf_counter() - middle}
    if parts is not None:
        parts.update(seconds)
    return strands


def collide_after_offsets(strands: Strands, depth, margin: float, own: bool = False) -> Strands:
    """Curls and clustering move vertices sideways; push any that went into the head back
    out (§3.2's depth map), roots excepted, so no output vertex lies inside the head; in
    place when `own` (nothing else holds the strands)."""
    from .collision import push_out_strands

    out = strands.points if own else None
    pushed = push_out_strands(depth, strands.points, strands.offsets, margin, out)
    return strands if pushed is strands.points else strands.with_points(pushed)


def _smallest_step(style: ir.Style) -> float:
    step = style.step
    return step.size if isinstance(step, ir.FixedStep) else step.min_size


def check_step_budget(style: ir.Style, lengths: np.ndarray) -> None:
    """Named limits, checked before tracing: steps per strand and the tracer's memory."""
    if lengths.size == 0:
        return
    longest = float(np.max(lengths))
    ratio = longest / _smallest_step(style)  # compared as a float: a huge length is no overflow
    if not ratio - 1e-9 <= style.max_steps:
        needed = f"{math.ceil(ratio - 1e-9)}" if ratio < 1e15 else f"about {ratio:.3g}"
        raise BudgetError(
            f"the longest strand ({longest:.4g} m) needs {needed} steps, over the step "
            f"limit max_steps = {style.max_steps}",
            hint="raise max_steps, take longer steps, or shorten the cut",
        )
    needed = max(math.ceil(ratio - 1e-9), 0)
    estimate = lengths.size * (min(needed, style.max_steps) + 1) * 3 * 4 * 3
    if estimate > MEMORY_BUDGET:
        raise BudgetError(
            f"the groom would take about {estimate / 1024**3:.1f} GiB to trace, over the "
            f"memory limit of {MEMORY_BUDGET / 1024**3:.0f} GiB",
            hint="use fewer hairs or longer steps",
        )


# ---------------------------------------------------------------- outputs
def build(style: ir.Style, output: str, fmt: str | None = None) -> Groom:
    """Grow the style and write it to `output` in `fmt` (an `ir.formats` name with `output`;
    None: by the extension). The output's format is known before any work (OutputError)."""
    from .export import output_format, write_groom

    fmt = output_format(output, fmt)
    groom = grow(style)
    write_groom(groom, output, fmt)
    return groom


def image_metadata(style: ir.Style) -> dict[str, str]:
    return {
        "Software": f"hairc {__version__}",
        "hairc:version": __version__,
        "hairc:script_hash": ir.content_hash(style),
        "hairc:seed": str(style.seed),
        "hairc:style": style.name,
    }


def scalp_face_colours(style: ir.Style, head: TriangleMesh, centroid: np.ndarray) -> np.ndarray:
    """Linear per-triangle head colours: the scalp colour where a triangle's centre lies in
    one of the style's regions (so skin does not shine through the roots), the head colour
    elsewhere."""
    from .colour import srgb_to_linear
    from .scalp import flatten, region_mask

    v = head.vertices
    centres = (v[head.faces[:, 0]] + v[head.faces[:, 1]] + v[head.faces[:, 2]]) / 3.0
    azimuth, polar = flatten(centres, centroid)
    under_hair = np.zeros(len(centres), dtype=bool)
    for region in style.regions:
        under_hair |= region_mask(region, azimuth, polar)
    if head.scalp is not None:
        under_hair &= head.scalp | ~head.scalp.any()
    settings = style.render
    return np.where(
        under_hair[:, None],
        srgb_to_linear(settings.scalp_colour)[None, :],
        srgb_to_linear(settings.head_colour)[None, :],
    )


def render_settings(groom: Groom) -> ir.Render:
    """The style's render settings for its groom: where the style was fitted onto its head, the
    camera and the lights follow the head as the hair does (they were written for the
    reference head too)."""
    settings = groom.style.render
    if groom.fit is None:
        return settings
    m = groom.fit

    def turned(v: tuple[float, float, float]) -> tuple[float, float, float]:
        d = m[:3, :3] @ np.asarray(v, dtype=np.float64)
        n = float(np.linalg.norm(d))
        return tuple(float(x) for x in d / n) if n > 0 else v  # type: ignore[return-value]

    def moved(p: tuple[float, float, float]) -> tuple[float, float, float]:
        return tuple(float(x) for x in landmarks.apply(m, np.asarray(p)[None, :])[0])  # type: ignore[return-value]

    camera = dataclasses.replace(
        settings.camera,
        eye=moved(settings.camera.eye),
        target=moved(settings.camera.target),
        up=turned(settings.camera.up),
    )
    lights = tuple(dataclasses.replace(x, direction=turned(x.direction)) for x in settings.lights)
    return dataclasses.replace(settings, camera=camera, lights=lights)


def render_groom(
    groom: Groom, cache: StageCache | None = None, stats: dict[str, float] | None = None
) -> np.ndarray:
    """The groom's picture; with a `cache`, the groom is `grow(groom.style, cache=cache)`'s.
    `stats` receives the renderer's seconds per stage (`render`'s), none when the cache
    had the picture."""
    from .render import render

    jit.ahead("render")  # a first run: its kernels from the second process (jit.CompileAhead)
    style = groom.style
    return stage_cache.runner(style, cache)("render", lambda: render(
        groom.strands,
        groom.head,
        render_settings(groom),
        stage(style.seed, "render"),
        face_colours=scalp_face_colours(style, groom.head, groom.centroid),
        hairs=style.hairs,
        stats=stats,
    ))  # fmt: skip


ENGINES = ("builtin", "mitsuba")  # `hairc render --engine`: the rasteriser, the path tracer


def render_groom_mitsuba(groom: Groom, spp: int | None = None) -> np.ndarray:
    """The groom path-traced through Mitsuba 3 (render/mitsuba.py), with the same seeded
    colour jitter and head colours as `render_groom`."""
    from .render import mitsuba

    style = groom.style
    return mitsuba.render(
        groom.strands,
        groom.head,
        render_settings(groom),
        stage(style.seed, "render"),
        spp=mitsuba.DEFAULT_SPP if spp is None else spp,
        face_colours=scalp_face_colours(style, groom.head, groom.centroid),
    )


def render_to_file(
    style: ir.Style, output: str, engine: str = "builtin", spp: int | None = None
) -> Groom:
    """Grow the style and render it to `output` with `engine` (ENGINES); `spp` is the path
    tracer's samples per pixel (None: its default). The budgets, and for the path tracer that
    Mitsuba loads, are checked before any work."""
    from .image_io import check_image_path, write_image

    check_image_path(output)
    metadata = image_metadata(style)
    if engine == "mitsuba":
        from .render import mitsuba

        mi = mitsuba.load()  # DependencyError when the extra is missing, before growing
        spp = mitsuba.check_spp(mitsuba.DEFAULT_SPP if spp is None else spp)
        metadata.update({"hairc:engine": engine, "hairc:spp": str(spp),
                         "hairc:mitsuba": str(mi.__version__)})  # fmt: skip
    elif engine == "builtin":
        from .render import check_render_settings

        check_render_settings(style.render)  # the image budget, before any work
    else:
        raise ValueError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")
    groom = grow(style)
    image = render_groom(groom) if engine == "builtin" else render_groom_mitsuba(groom, spp)
    write_image(output, image, metadata)
    return groom


def visualize(style: ir.Style, what: str, output: str, options=None) -> None:
    """`hairc viz`: the figure `what` (visualize.FIGURES) with `options`
    (figures.FigureOptions; None: the defaults) written to `output`."""
    from . import visualize as viz
    from .image_io import check_image_path, write_image

    check_image_path(output)
    image = viz.figure(style, what, options)
    write_image(output, image, image_metadata(style))


@dataclass(frozen=True)
class DemoResult:
    strands: int
    vertices: int
    timings: dict[str, float]  # grow, render, write: seconds
    outputs: tuple[str, ...]


def demo(style: ir.Style, out_dir: str) -> DemoResult:
    """`make demo`: grow the style, render it to out_dir/demo.png, export out_dir/demo.glb."""
    from .export import write_groom
    from .image_io import write_image

    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    groom = grow(style)
    t1 = time.perf_counter()
    image = render_groom(groom)
    t2 = time.perf_counter()
    png, glb = folder / "demo.png", folder / "demo.glb"
    write_image(png, image, image_metadata(style))
    write_groom(groom, str(glb), "glb")
    t3 = time.perf_counter()
    return DemoResult(
        strands=groom.strands.count,
        vertices=int(groom.strands.points.shape[0]),
        timings={"grow": t1 - t0, "render": t2 - t1, "write": t3 - t2},
        outputs=(str(png), str(glb)),
    )
