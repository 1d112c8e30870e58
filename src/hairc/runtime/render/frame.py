"""§5 the rendering pipeline: `render` runs the stages listed in the package's doc, in order, on
one supersampled frame (`_Frame`); `render_points` draws the head with dots (for the figures).
The budgets (`check_render_settings`, `render_memory`) are checked before any buffer is
allocated."""

from __future__ import annotations

import time

import numpy as np

from hairc import ir
from hairc.errors import BudgetError
from hairc.runtime import memo, parallel
from hairc.runtime.bounds import bounds
from hairc.runtime.camera import NEAR, camera_basis, focal_pixels
from hairc.runtime.colour import srgb_to_linear, strand_colours, strand_widths
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.render.composite import FILTERS, _composite, downsample
from hairc.runtime.render.raster import (
    _TILE,
    BAND_ROWS,
    DEPTH_BUCKETS,
    _band_order,
    _head_tiles,
    _project_segments,
    _raster_hair,
    _raster_head,
    _splat_dots,
    bin_segments,
    spatial_order,
)
from hairc.runtime.render.shading import _light_table, _shade_segments, power_tables
from hairc.runtime.render.shadows import (
    _DISC,
    HEAD_SHADOW_SOFTNESS,
    MAP_CHANNELS,
    MAX_SHADOW_RESOLUTION,
    MIN_SHADOW_RESOLUTION,
    OPACITY_LAYERS,
    SHADOW_CHUNKS,
    ShadowMaps,
    _box_corners,
    build_shadow_maps,
)
from hairc.runtime.strands import Strands

MAX_SUPERSAMPLED_PIXELS = 8192 * 8192
MEMORY_BUDGET = 12 * 1024**3  # bytes the renderer's buffers may take


# ---------------------------------------------------------------- budgets
def shadow_texels(settings: ir.Render) -> int:
    """Texels per side of each light's shadow maps: `shadow_resolution`, but no finer than the
    picture's larger side (a 512 x 512 preview needs no 1024-texel map: the maps cover about
    the framed scene, so a texel is then about a pixel; their clearing, filling and blurring
    cost does not depend on the hair, and dominated a preview's render)."""
    side = max(int(settings.width), int(settings.height), 64)
    return min(int(settings.shadow_resolution), side)


def render_memory(settings: ir.Render, vertices: int) -> int:
    """Bytes the renderer's buffers take for `vertices` hair vertices (an estimate that
    `render` checks against MEMORY_BUDGET before allocating)."""
    ss = int(settings.supersample)
    pixels = int(settings.width) * int(settings.height) * ss * ss
    lights = len(settings.lights)
    res = shadow_texels(settings) if settings.shadows else 0
    shadow = lights * res * res * (MAP_CHANNELS + 1) * 4
    shadow += SHADOW_CHUNKS * res * res * (OPACITY_LAYERS + 1) * 4
    per_vertex = 4 + 16 + 12 + 4 + 5 + 4 * lights  # width, proj, colour, key, entries, shadow
    head_lit = pixels * lights * 4 if settings.shadows else 0
    return pixels * 32 + head_lit + shadow + vertices * per_vertex


def check_render_settings(settings: ir.Render) -> tuple[int, int, int]:
    ss = int(settings.supersample)
    w = int(settings.width) * ss
    h = int(settings.height) * ss
    if ss < 1 or settings.width < 1 or settings.height < 1:
        raise BudgetError(
            f"image size {settings.width}x{settings.height} x{ss} is empty",
            hint="width, height and supersample must be at least 1",
        )
    if w * h > MAX_SUPERSAMPLED_PIXELS:
        raise BudgetError(
            f"the supersampled image would have {w}x{h} pixels, over the limit of "
            f"{MAX_SUPERSAMPLED_PIXELS} pixels",
            hint="lower width, height or supersample",
        )
    lo, hi = MIN_SHADOW_RESOLUTION, MAX_SHADOW_RESOLUTION
    if settings.shadows and not lo <= settings.shadow_resolution <= hi:
        raise BudgetError(
            f"shadow_resolution {settings.shadow_resolution} is outside {lo}..{hi}",
            hint=f"use a shadow resolution between {lo} and {hi}",
        )
    return ss, w, h


def coverage_scale(settings: ir.Render, hairs: int) -> float:
    """The factor on every width so that `hairs` hairs cover the picture like
    settings.coverage_hairs of them: coverage_hairs / hairs when that is over 1, else 1 (and 1
    when coverage_hairs is 0)."""
    if settings.coverage_hairs <= 0 or hairs <= 0:
        return 1.0
    return max(1.0, settings.coverage_hairs / hairs)


# ---------------------------------------------------------------- the pipeline
class _Frame:
    """The supersampled frame: camera, head buffers and the hair accumulation buffer."""

    def __init__(self, settings: ir.Render, head: TriangleMesh | None):
        self.ss, self.w, self.h = check_render_settings(settings)
        eye, right, up, forward = camera_basis(settings.camera)
        self.eye = eye
        self.view = np.stack([eye, right, up, forward])
        self.focal = focal_pixels(settings.camera, self.h)
        self.band_rows = BAND_ROWS
        self.order = _band_order((self.h + self.band_rows - 1) // self.band_rows)
        self.head = head
        has_head = head is not None and head.faces.shape[0] > 0
        self.head_key = memo.digest(head.vertices, head.faces) if has_head else ""
        self.view_key = memo.digest(self.head_key, self.view, self.focal, self.w, self.h,
                                    self.band_rows) if has_head else ""  # fmt: skip
        self.depth, self.tri, self.bary, self.tiles = _head_view(self, head)
        self.acc = np.zeros((self.h, self.w, 4), dtype=np.float32)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = np.asarray(points, dtype=np.float64) - self.eye
        z = d @ self.view[3]
        safe = np.where(z > NEAR, z, 1.0)
        sx = 0.5 * self.w + self.focal * (d @ self.view[1]) / safe
        sy = 0.5 * self.h - self.focal * (d @ self.view[2]) / safe
        return sx, sy, z

    def _head_lit(self, shadows: ShadowMaps, use_shadows: bool) -> tuple[np.ndarray, bool]:
        """(planes, keep) for `_composite`: float32 (L, H, W), the head's own shadow per light
        and sample, NaN where not computed yet, kept in the process with the head's raster (by
        a digest of its key and of the head's shadow frames) so that the next frame of the
        same head, camera and lights fills in only the samples this one did not need. The
        first frame of a view keeps none (a single `hairc render` would only pay for
        allocating them): the planes come from its second frame on."""
        none = np.zeros((1, 1, 1), dtype=np.float32)
        if not (use_shadows and self.head_key):
            return none, False
        key = memo.digest(self.view_key, shadows.basis, shadows.head_frame,
                          HEAD_SHADOW_SOFTNESS, _DISC)  # fmt: skip
        found = _HEAD_LIT.fetch(key)
        if found is None:
            if _HEAD_LIT_SEEN.fetch(key) is None:
                _HEAD_LIT_SEEN.keep(key, True)
                return none, False
            found = _HEAD_LIT.keep(key, np.full((shadows.basis.shape[0], self.h, self.w),
                                                np.nan, dtype=np.float32))  # fmt: skip
        return found, True

    def finish(
        self,
        settings: ir.Render,
        lights: np.ndarray,
        shadows: ShadowMaps,
        use_shadows: bool,
        filter_kind: str,
        face_colours: np.ndarray | None = None,
    ) -> np.ndarray:
        head = self.head
        if head is not None and head.faces.shape[0]:
            verts = np.ascontiguousarray(head.vertices, dtype=np.float64)
            faces = np.ascontiguousarray(head.faces, dtype=np.int64)
            normals = _head_normals(self.head_key, head)
        else:
            verts = np.zeros((1, 3))
            faces = np.zeros((1, 3), dtype=np.int64)
            normals = np.zeros((1, 3))
        if face_colours is None:
            face_rgb = np.tile(srgb_to_linear(settings.head_colour), (faces.shape[0], 1))
        else:
            face_rgb = np.asarray(face_colours, dtype=np.float64).reshape(faces.shape[0], 3)
        if settings.transparent:
            background = np.zeros(4)
        else:
            background = np.concatenate([srgb_to_linear(settings.background), [1.0]])
        parallel.over(
            self.acc.shape[0],
            _composite,
            self.acc,
            self.tri,
            self.bary,
            verts,
            faces,
            normals,
            self.eye,
            np.ascontiguousarray(face_rgb),
            lights,
            float(settings.ambient),
            use_shadows,
            shadows.basis,
            shadows.frame,
            shadows.maps,
            shadows.head_frame,
            shadows.head,
            *self._head_lit(shadows, use_shadows),
            background,
            _DISC,
            HEAD_SHADOW_SOFTNESS,
        )
        return downsample(self.acc, self.ss, filter_kind)


# The head's raster in a frame: its depth, triangle and barycentric coordinates per sample and
# the farthest depth per tile. They depend only on the head and the camera, and every frame of
# `hairc watch` (or a batch of pictures of one head) has the same ones: the last few are kept in
# the process by a digest of the head's arrays and the camera, and a frame gets the same arrays
# as a raster of its own, byte for byte. Every later stage only reads them (they stay writeable
# arrays all the same: a read-only array is another type to numba, compiled anew for every
# kernel that takes one); a test renders twice and compares the kept arrays with a new raster.
HEAD_VIEWS_KEPT = 2
_HEAD_VIEWS = memo.Kept(HEAD_VIEWS_KEPT)


def _head_view(frame: _Frame, head: TriangleMesh | None) -> tuple[np.ndarray, ...]:
    """(depth, tri, bary, tiles) of `head` seen by `frame`'s camera (see HEAD_VIEWS_KEPT)."""
    has_head = bool(frame.head_key)
    if has_head:
        found = _HEAD_VIEWS.fetch(frame.view_key)
        if found is not None:
            return found
    depth = np.full((frame.h, frame.w), np.inf, dtype=np.float32)
    tri = np.full((frame.h, frame.w), -1, dtype=np.int32)
    bary = np.zeros((frame.h, frame.w, 2), dtype=np.float32)
    if has_head:
        d = np.asarray(head.vertices, dtype=np.float64) - frame.eye
        right, up, forward = frame.view[1], frame.view[2], frame.view[3]
        z = d @ forward
        safe = np.where(z > NEAR, z, 1.0)
        sx = 0.5 * frame.w + frame.focal * (d @ right) / safe
        sy = 0.5 * frame.h - frame.focal * (d @ up) / safe
        parallel.over(
            len(frame.order),
            _raster_head,
            np.ascontiguousarray(sx),
            np.ascontiguousarray(sy),
            np.ascontiguousarray(z),
            np.ascontiguousarray(head.faces, dtype=np.int64),
            frame.order,
            frame.band_rows,
            depth,
            tri,
            bary,
        )
    tiles = np.empty(((frame.h + _TILE - 1) // _TILE, (frame.w + _TILE - 1) // _TILE),
                     dtype=np.float32)  # fmt: skip
    parallel.over(len(tiles), _head_tiles, depth, _TILE, tiles)
    found = (depth, tri, bary, tiles)
    return _HEAD_VIEWS.keep(frame.view_key, found) if has_head else found


_HEAD_NORMALS = memo.Kept(HEAD_VIEWS_KEPT)
_HEAD_LIT = memo.Kept(HEAD_VIEWS_KEPT)
_HEAD_LIT_SEEN = memo.Kept(8 * HEAD_VIEWS_KEPT)  # views rendered once, keeping nothing


def _head_normals(key: str, head: TriangleMesh) -> np.ndarray:
    """The head's vertex normals, float64 (V, 3), kept like the head's views (by its digest)."""
    found = _HEAD_NORMALS.fetch(key)
    if found is None:
        found = _HEAD_NORMALS.keep(key, np.ascontiguousarray(head.vertex_normals(), np.float64))
    return found


def render(
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render,
    seed: int | np.random.SeedSequence | np.random.Generator = 0,
    *,
    filter: str = "box",
    stats: dict[str, float] | None = None,
    face_colours: np.ndarray | None = None,
    hairs: int | None = None,
) -> np.ndarray:
    """Render the groom and the head (§5): linear RGBA float32 (height, width, 4), alpha
    premultiplied; alpha 0 where nothing is drawn on a transparent background.

    `hairs` is the groom's hair count (the style's `hairs`; default: the strands drawn): with
    fewer than settings.coverage_hairs, every width is scaled by coverage_hairs / hairs
    (`coverage_scale`), in the picture and in the shadows, so that a preview covers the head
    like the final groom. `seed` drives the per-strand colour jitter only. When `stats` is a
    dict it receives the seconds spent in each stage. `face_colours` (F, 3), linear, colours
    the head per triangle (default: settings.head_colour everywhere)."""
    if filter not in FILTERS:
        raise ValueError(f"unknown filter {filter!r}; expected one of {', '.join(FILTERS)}")
    clock = _Clock(stats)
    check_render_settings(settings)
    need = render_memory(settings, 0 if strands is None else int(strands.points.shape[0]))
    if need > MEMORY_BUDGET:
        raise BudgetError(
            f"rendering would take about {need / 1024**3:.1f} GiB, over the memory limit of "
            f"{MEMORY_BUDGET / 1024**3:.0f} GiB",
            hint="use fewer hairs, longer steps, a smaller picture or less supersampling",
        )
    frame = _Frame(settings, head)
    clock.lap("head")
    lights = _light_table(settings)
    use_shadows = bool(settings.shadows) and lights.shape[0] > 0
    shadows = ShadowMaps.empty()
    if strands is not None and strands.count > 0:
        points = np.ascontiguousarray(strands.points, dtype=np.float32)
        offsets = np.ascontiguousarray(strands.offsets, dtype=np.int64)
        widths = strand_widths(strands, settings)
        scale = coverage_scale(settings, strands.count if hairs is None else hairs)
        if scale != 1.0:
            widths = widths * np.float32(scale)
        if strands.colour is not None:
            colours = np.ascontiguousarray(strands.colour, dtype=np.float32)
            per_vertex = True
        else:
            colours = strand_colours(strands, settings, np.random.default_rng(seed))
            per_vertex = False
        order = spatial_order(points, offsets)
        box = bounds(points)
        clock.lap("attributes")
        proj, seg_key = _project(frame, points, offsets, order, widths, box)
        clock.lap("projection")
        # per segment: first each light's transmittance, then (in place) the shaded colour
        columns = max(3, lights.shape[0]) if use_shadows else 3
        seg_buf = np.empty((points.shape[0], columns), dtype=np.float32)
        if use_shadows:
            shadows = build_shadow_maps(
                points,
                offsets,
                widths,
                head,
                lights[:, :3],
                shadow_texels(settings),
                order,
                seg_buf,
                seg_key,
                box,
            )
        clock.lap("shadows")
        shading = np.array([settings.ambient, settings.specular, settings.shininess,
                            settings.tinted_specular, settings.tinted_shift])  # fmt: skip
        tables, ranges = power_tables(float(settings.shininess))
        parallel.over(len(order), _shade_segments, points, offsets, order, colours,
                      per_vertex, frame.view, lights, shading, use_shadows, seg_buf, seg_key,
                      seg_buf, tables, ranges, grain=16)  # fmt: skip
        clock.lap("shading")
        entries, band_start = bin_segments(proj, seg_key, frame.h, frame.band_rows)
        clock.lap("binning")
        parallel.over(len(frame.order), _raster_hair, proj, seg_buf, entries, band_start,
                      frame.order, frame.band_rows, frame.depth, frame.acc)  # fmt: skip
        clock.lap("raster")
    elif use_shadows and head is not None:
        shadows = build_shadow_maps(
            np.zeros((0, 3), np.float32),
            np.zeros(1, np.int64),
            np.zeros(0, np.float32),
            head,
            lights[:, :3],
            shadow_texels(settings),
        )
        clock.lap("shadows")
    image = frame.finish(settings, lights, shadows, use_shadows, filter, face_colours)
    clock.lap("composite + filter")
    return image


def _project(
    frame: _Frame,
    points: np.ndarray,
    offsets: np.ndarray,
    order: np.ndarray,
    widths: np.ndarray,
    box: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """(proj float32 (V, 4), seg_key int32 (V,)): see `_project_segments`; `box` is the
    points' bounding box."""
    depths = (_box_corners(*box) - frame.eye) @ frame.view[3]
    zmin = max(float(depths.min()), NEAR)
    zmax = max(float(depths.max()), zmin + 1e-6)
    scale = DEPTH_BUCKETS / (zmax - zmin)
    image = np.array(
        [frame.focal, 0.5 * frame.w, 0.5 * frame.h, frame.w, frame.h, zmin, scale, DEPTH_BUCKETS]
    )
    proj = np.empty((points.shape[0], 4), dtype=np.float32)
    seg_key = np.empty(points.shape[0], dtype=np.int32)
    parallel.over(len(order), _project_segments, points, offsets, order, widths, frame.view,
                  image, frame.tiles, proj, seg_key, grain=16)  # fmt: skip
    return proj, seg_key


def render_points(
    head: TriangleMesh | None,
    points: np.ndarray,
    colours: np.ndarray,
    settings: ir.Render,
    radius: float = 2.0,
    *,
    depth_tolerance: float = 0.004,
    face_colours: np.ndarray | None = None,
) -> np.ndarray:
    """The head (as in `render`, without hair) with opaque dots of `radius` output pixels at
    `points` (N, 3) coloured `colours` (N, 3) linear; a dot hidden by the head more than
    `depth_tolerance` metres is not drawn; `face_colours` (F, 3) linear colour the head's
    triangles (default: the head colour). Linear premultiplied RGBA float32 (for figures)."""
    frame = _Frame(settings, head)
    lights = _light_table(settings)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0]:
        sx, sy, z = frame.project(pts)
        order = np.argsort(-z, kind="stable")  # far first: nearer dots paint over
        _splat_dots(
            sx[order],
            sy[order],
            z[order],
            np.ascontiguousarray(np.asarray(colours, dtype=np.float64)[order]),
            radius * frame.ss,
            depth_tolerance,
            frame.depth,
            frame.acc,
        )
    return frame.finish(settings, lights, ShadowMaps.empty(), False, "box", face_colours)


class _Clock:
    def __init__(self, stats: dict[str, float] | None):
        self.stats = stats
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        if self.stats is not None:
            self.stats[name] = self.stats.get(name, 0.0) + now - self.t
        self.t = now
