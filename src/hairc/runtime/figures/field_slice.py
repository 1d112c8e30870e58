"""Fig. 4(c): "a visualization of a vector field generated from twelve field primitives. The
orientation at each point is pseudo-colored with brightness indicating field strength."

A slice plane perpendicular to a world axis is sampled at pixel centres, and the superimposed
field of the style's primitives (§3, `fields.primitive_field`, each evaluated only where its
support sphere meets the plane) is drawn per pixel as `colormaps.direction_colour`:

- hue: the in-plane angle of the vector, counter-clockwise from the panel's right;
- saturation: its in-plane fraction |F_uv| / |F| (a vector straight through the plane is grey);
- brightness: its strength on a log scale, b = log(1 + |F| / m) / log(1 + s99 / m), clipped to
  1, where m is the median and s99 the 99th percentile of the non-zero strengths outside the
  head over all the figure's slices (so a uniform field is at full brightness and the panels
  compare).

The head's cross-section (the mesh's triangles cut by the plane) is filled grey and outlined;
evenly spaced field lines of the in-plane field (streamlines.py) may be drawn over the slice,
with an arrowhead along the field. The views: x, the sagittal plane seen from the character's
left (panel right = -z, up = +y); y, the transverse plane seen from above (right = -x, up =
+z, the face at the top); z, the coronal plane seen from the front (right = +x, up = +y)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hairc import ir
from hairc.runtime import csr
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.figures import (
    Figure,
    FigureOptions,
    SlicePlane,
    check_figure_size,
    draw,
    font,
    legends,
    paper,
    text_scale,
)
from hairc.runtime.figures.colormaps import direction_colour
from hairc.runtime.mesh import TriangleMesh

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class PlaneView:
    name: str  # anatomical
    seen: str  # where from
    u: tuple[float, float, float]  # panel right
    v: tuple[float, float, float]  # panel up; u x v points at the viewer
    u_label: str
    v_label: str


VIEWS = {
    "x": PlaneView("sagittal", "seen from the left", (0.0, 0.0, -1.0), (0.0, 1.0, 0.0), "-z", "+y"),
    "y": PlaneView("transverse", "seen from above", (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0), "-x", "+z"),
    "z": PlaneView("coronal", "seen from the front", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), "+x", "+y"),
}
HEAD_FILL = (0.13, 0.13, 0.14)  # sRGB: the head's cross-section, hatched as a cut
HEAD_HATCH = (0.36, 0.36, 0.38)
HEAD_OUTLINE = (0.93, 0.93, 0.93)
LINE_COLOUR = (1.0, 1.0, 1.0)  # field lines, drawn at LINE_ALPHA
LINE_ALPHA = 0.6
HALO = (0.0, 0.0, 0.0)
PERCENTILE = 99.0  # the strength shown at full brightness
LEGEND_TEXT = (
    "hue: angle in the plane",
    "grey: across the plane",
    "log scale, white at",
    "the 99th percentile",
    "no field in these planes",
)
ARROW_SPACING = 7.0  # field-line separations between the arrowheads along a line
MAX_NAMED = 12  # primitives named on a slice; more are not marked at all
FIT_MARGIN = 1.5  # a fitted slice is this many times the head's larger extent in the plane


# ---------------------------------------------------------------- the slice's pixels
@dataclass(frozen=True)
class SliceGrid:
    """Pixel centres of a slice: `centre` the world point at the picture's middle, `u` and `v`
    the world directions of its right and up, `size` (extent along u, along v) metres over
    `shape` (height, width) pixels."""

    centre: np.ndarray
    u: np.ndarray
    v: np.ndarray
    size: tuple[float, float]
    shape: tuple[int, int]

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.u, self.v)

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(su (W,), sv (H,)): the metres along u of each column, along v of each row."""
        h, w = self.shape
        su = ((np.arange(w) + 0.5) / w - 0.5) * self.size[0]
        sv = (0.5 - (np.arange(h) + 0.5) / h) * self.size[1]
        return su, sv

    def points(self) -> np.ndarray:
        su, sv = self.coordinates()
        return self.centre + sv[:, None, None] * self.v + su[None, :, None] * self.u

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """(..., 2) pixel coordinates (x right, y down) of world points (..., 3), projected
        along the normal."""
        d = np.asarray(points, dtype=np.float64) - self.centre
        h, w = self.shape
        x = (d @ self.u / self.size[0] + 0.5) * w
        y = (0.5 - d @ self.v / self.size[1]) * h
        return np.stack([x, y], axis=-1)


def plane_grid(
    plane: SlicePlane, head: TriangleMesh, centroid: np.ndarray, side: float, pixels: int
) -> SliceGrid:
    """The square slice of `plane`, `side` metres, centred on the head's bounding box."""
    view = VIEWS[plane.axis]
    u = np.array(view.u)
    v = np.array(view.v)
    normal = np.cross(u, v)
    box = head_box(head, centroid)
    middle = 0.5 * (box[0] + box[1])
    k = AXES.index(plane.axis)
    at = float(centroid[k]) if plane.offset is None else float(plane.offset)
    centre = middle - normal * float(middle @ normal) + normal * at
    return SliceGrid(centre, u, v, (side, side), (pixels, pixels))


def head_box(head: TriangleMesh, centroid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if head.vertices.shape[0] == 0:
        c = np.asarray(centroid, dtype=np.float64)
        return c - 0.1, c + 0.1
    return head.vertices.min(axis=0).astype(np.float64), head.vertices.max(axis=0).astype(float)


def fitted_side(head: TriangleMesh, centroid: np.ndarray, planes: Sequence[SlicePlane]) -> float:
    """One side for every slice: FIT_MARGIN times the head's largest extent in their planes."""
    lo, hi = head_box(head, centroid)
    ext = hi - lo
    best = 0.0
    for plane in planes:
        view = VIEWS[plane.axis]
        best = max(best, float(np.abs(np.array(view.u)) @ ext), float(np.abs(view.v) @ ext))
    return FIT_MARGIN * max(best, 0.05)


# ---------------------------------------------------------------- the field on the slice
def sample_field(
    primitives: Sequence[ir.Primitive], centroid: np.ndarray, grid: SliceGrid
) -> np.ndarray:
    """float64 (H, W, 3): the superimposed field at the slice's pixel centres. A primitive is
    evaluated (`fields.primitive_field`) only on the pixels inside the disc where its support
    sphere meets the plane: the same sum, without the work where it is exactly 0."""
    from hairc.runtime.fields import primitive_field, primitive_support

    h, w = grid.shape
    su, sv = grid.coordinates()
    total = np.zeros((h, w, 3))
    normal = grid.normal
    for prim in primitives:
        centre, radius = primitive_support(prim, centroid)
        if radius <= 0.0:
            continue
        rows, cols = slice(0, h), slice(0, w)
        if math.isfinite(radius):
            d = np.asarray(centre, dtype=np.float64) - grid.centre
            off = float(d @ normal)
            if abs(off) >= radius:
                continue
            reach = math.sqrt(radius * radius - off * off)
            cu, cv = float(d @ grid.u), float(d @ grid.v)
            c = np.nonzero(np.abs(su - cu) <= reach)[0]
            r = np.nonzero(np.abs(sv - cv) <= reach)[0]
            if not len(c) or not len(r):
                continue
            rows, cols = slice(int(r[0]), int(r[-1]) + 1), slice(int(c[0]), int(c[-1]) + 1)
        pts = grid.centre + sv[rows, None, None] * grid.v + su[None, cols, None] * grid.u
        vec = primitive_field(prim, pts.reshape(-1, 3), centroid)
        total[rows, cols] += vec.reshape(pts.shape)
    return np.nan_to_num(total, nan=0.0, posinf=0.0, neginf=0.0)


def strength_scale(strength: np.ndarray, where: np.ndarray | None = None) -> tuple[float, float]:
    """(m, s99): the median and the PERCENTILE-th percentile of the non-zero strengths (of the
    pixels `where`); (0, 0) when there are none."""
    s = np.asarray(strength, dtype=np.float64)
    if where is not None:
        s = s[np.asarray(where, dtype=bool)]
    s = s[s > 0]
    if not s.size:
        return 0.0, 0.0
    return float(np.median(s)), float(np.percentile(s, PERCENTILE))


def brightness(strength: np.ndarray, median: float, reference: float) -> np.ndarray:
    """b = log(1 + |F| / m) / log(1 + s99 / m), clipped to 0..1 (0 everywhere when m = 0)."""
    s = np.asarray(strength, dtype=np.float64)
    if not median > 0 or not reference > 0:
        return np.zeros_like(s)
    return np.clip(np.log1p(s / median) / math.log1p(reference / median), 0.0, 1.0)


def slice_colours(
    vectors: np.ndarray, grid: SliceGrid, median: float, reference: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(display RGB (H, W, 3), fu, fv): the pseudo-colours of the field vectors (H, W, 3) on
    the slice, and their components along the panel's right and up."""
    fu = vectors @ grid.u
    fv = vectors @ grid.v
    strength = np.linalg.norm(vectors, axis=-1)
    in_plane = np.hypot(fu, fv) / np.where(strength > 0, strength, 1.0)
    rgb = direction_colour(np.arctan2(fv, fu), in_plane, brightness(strength, median, reference))
    return rgb, fu, fv


def field_slice_image(
    field_fn: Callable[[np.ndarray], np.ndarray],
    origin: Sequence[float],
    axis_u: Sequence[float],
    axis_v: Sequence[float],
    size: tuple[float, float],
    resolution: tuple[int, int],
) -> np.ndarray:
    """A planar slice of a vector field as pseudo-colour (the module's docstring), without
    legends: the plane centred at `origin`, spanned by the unit vectors `axis_u` (right) and
    `axis_v` (up) over `size` = (extent along u, along v) metres, sampled at the pixel centres
    of `resolution` = (width, height); `field_fn` maps points (N, 3) to vectors (N, 3); the
    brightness scale is that of this slice's own strengths. Linear RGB (H, W, 3)."""
    width, height = int(resolution[0]), int(resolution[1])
    grid = SliceGrid(
        np.asarray(origin, dtype=np.float64),
        np.asarray(axis_u, dtype=np.float64),
        np.asarray(axis_v, dtype=np.float64),
        (float(size[0]), float(size[1])),
        (height, width),
    )
    pts = grid.points().reshape(-1, 3)
    vec = np.asarray(field_fn(pts), dtype=np.float64).reshape(height, width, 3)
    vec = np.nan_to_num(vec, nan=0.0, posinf=0.0, neginf=0.0)
    m, ref = strength_scale(np.linalg.norm(vec, axis=-1))
    rgb, _, _ = slice_colours(vec, grid, m, ref)
    return srgb_to_linear(rgb).astype(np.float32)


def primitives_near(
    primitives: Sequence[ir.Primitive], centroid: np.ndarray, grid: SliceGrid, near: float
) -> list[tuple[str, float, float]]:
    """(name, x, y): the primitives whose local origin (the scalp centroid for the volume
    wave) lies within `near` metres of the slice and on it, at their pixels; a uniform
    field, which has no place, is never listed."""
    from hairc.runtime.fields import primitive_support

    out = []
    h, w = grid.shape
    for prim in primitives:
        if prim.kind == "uniform_field":
            continue
        origin = np.asarray(primitive_support(prim, centroid)[0], dtype=np.float64)
        if abs(float((origin - grid.centre) @ grid.normal)) > near:
            continue
        x, y = grid.to_pixels(origin)
        if 0 <= x < w and 0 <= y < h:
            out.append((prim.name, float(x), float(y)))
    return out


# ---------------------------------------------------------------- the head's cross-section
def head_section(head: TriangleMesh, grid: SliceGrid) -> np.ndarray:
    """float64 (S, 4): the segments (x0, y0, x1, y1), in the slice's pixels, where the head
    mesh's triangles cross the plane. A vertex on the plane counts as in front of it, and an
    edge's crossing is computed from its lower-numbered vertex, so neighbouring triangles share
    their segments' end points exactly."""
    if head.faces.shape[0] == 0:
        return np.zeros((0, 4))
    verts = np.asarray(head.vertices, dtype=np.float64)
    faces = np.asarray(head.faces, dtype=np.int64)
    dist = (verts - grid.centre) @ grid.normal
    front = dist >= 0.0
    f = faces[front[faces].any(axis=1) & ~front[faces].all(axis=1)]
    if not len(f):
        return np.zeros((0, 4))
    ends = []
    for a_col, b_col in ((0, 1), (1, 2), (2, 0)):
        a = np.minimum(f[:, a_col], f[:, b_col])
        b = np.maximum(f[:, a_col], f[:, b_col])
        crosses = front[a] != front[b]
        t = dist[a] / np.where(crosses, dist[a] - dist[b], 1.0)
        p = verts[a] + (verts[b] - verts[a]) * t[:, None]
        ends.append((crosses, p))
    cross = np.stack([c for c, _ in ends], axis=1)  # (F, 3): exactly two per face
    pts = np.stack([p for _, p in ends], axis=1)  # (F, 3, 3)
    order = np.argsort(~cross, axis=1, kind="stable")[:, :2]
    pair = np.take_along_axis(pts, order[:, :, None], axis=1)
    px = grid.to_pixels(pair)  # (F, 2, 2)
    return px.reshape(-1, 4)


def section_inside(segments: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """bool (H, W): the pixel centres inside the closed cross-section (even-odd: a horizontal
    ray to the right crosses the segments an odd number of times)."""
    h, w = shape
    inside = np.zeros((h, w), dtype=bool)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    if not len(seg):
        return inside
    x0, y0, x1, y1 = seg.T
    lo, hi = np.minimum(y0, y1), np.maximum(y0, y1)
    first = np.ceil(lo - 0.5).astype(np.int64)  # rows whose centre is in [lo, hi)
    last = np.ceil(hi - 0.5).astype(np.int64)
    first, last = np.clip(first, 0, h), np.clip(last, 0, h)
    n = np.maximum(last - first, 0)
    if not n.sum():
        return inside
    which, k = csr.spread(n)
    rows = first[which] + k
    yc = rows + 0.5
    dy = y1[which] - y0[which]
    x = x0[which] + (yc - y0[which]) * (x1[which] - x0[which]) / np.where(dy != 0, dy, 1.0)
    k = np.clip(np.ceil(x - 0.5), 0, w).astype(np.int64)  # pixel centres left of the crossing
    count = np.zeros((h, w + 1), dtype=np.int64)
    np.add.at(count, (rows, k), 1)
    right = np.cumsum(count[:, ::-1], axis=1)[:, ::-1]  # right[:, j]: crossings at k >= j
    return (right[:, 1:] % 2) == 1


# ---------------------------------------------------------------- the figure
def parse_length(text: str) -> float:
    """Metres from "2cm", "-15 mm", "0.1m" or "0" (ValueError otherwise)."""
    t = text.strip().lower().replace(" ", "")
    unit = next((u for u in ("mm", "cm", "m") if t.endswith(u)), "")
    number = t[: len(t) - len(unit)]
    factor = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "": 0.0}[unit]
    try:
        value = float(number)
    except ValueError:
        raise ValueError(
            f"{text!r} is no length (write it with a unit: 2cm, -15mm, 0.1m)"
        ) from None
    if not math.isfinite(value):
        raise ValueError(f"{text!r} is no finite length")
    if factor == 0.0:
        if value != 0.0:
            raise ValueError(f"{text!r} needs a unit: {text}cm, {text}mm or {text}m")
        return 0.0
    return value * factor


def parse_plane(text: str) -> SlicePlane:
    """A --plane value: "x", "y" or "z" (through the scalp centroid), or AXIS=LENGTH, the
    world coordinate of the plane ("y=-5cm")."""
    axis, _, offset = text.strip().partition("=")
    axis = axis.strip().lower()
    if axis not in AXES:
        raise ValueError(f"{text!r}: a plane is x, y or z, optionally with =OFFSET (y=-5cm)")
    if not _:
        return SlicePlane(axis)
    value = parse_length(offset)
    if abs(value) > 10.0:
        raise ValueError(f"{text!r}: the plane lies more than 10 m from the origin")
    return SlicePlane(axis, value)


def field_layout(panel: int, planes: int) -> dict[str, int]:
    """Where the field figure's parts go (pixels), from the panel size and the plane count."""
    s = text_scale(panel)
    gap = 8 * s
    line = font.LINE_HEIGHT * s
    legend = max(int(0.3 * panel), max(draw.text_box(t, s)[0] for t in LEGEND_TEXT) + gap)
    top = gap + line + gap // 2 + line + gap // 2
    width = gap + planes * (panel + gap) + legend + gap
    height = top + panel + gap
    return {"scale": s, "gap": gap, "line": line, "legend": legend, "top": top,
            "width": width, "height": height}  # fmt: skip


def field_figure(style: ir.Style, options: FigureOptions, panel: int) -> Figure:
    """`hairc viz field`: the slices of `options.planes` side by side, `panel` pixels square
    each, with the orientation wheel and the strength ramp on the right."""
    from hairc.runtime.head import load_head
    from hairc.runtime.scalp import scalp_frame

    planes = tuple(options.planes) or (SlicePlane("x"),)
    lay = field_layout(panel, len(planes))
    check_figure_size(lay["width"], lay["height"], "field")
    primitives = style.primitives
    if options.region is not None:
        names = [r.name for r in style.regions]
        if options.region not in names:
            raise ValueError(f"no region {options.region!r}; the style has {', '.join(names)}")
        primitives = tuple(p for p in primitives if options.region in p.domain)
    head = load_head(style.head)
    centroid = np.asarray(scalp_frame(head).centroid, dtype=np.float64)
    side = options.extent if options.extent is not None else fitted_side(head, centroid, planes)

    grids = [plane_grid(p, head, centroid, side, panel) for p in planes]
    vectors = [sample_field(primitives, centroid, g) for g in grids]
    sections = [head_section(head, g) for g in grids]
    insides = [section_inside(seg, g.shape) for seg, g in zip(sections, grids, strict=True)]
    strengths = np.concatenate([np.linalg.norm(v, axis=-1)[~m].ravel()
                                for v, m in zip(vectors, insides, strict=True)])  # fmt: skip
    median, reference = strength_scale(strengths)

    s, gap = lay["scale"], lay["gap"]
    image = paper(lay["width"], lay["height"])
    count = len(primitives)
    header = f"{style.name}: the field of {count} primitive{'s' if count != 1 else ''}"
    if options.region is not None:
        header += f" felt by region {options.region}"
    draw.draw_text(image, header, gap, gap, s, legends.INK)
    marks: dict = {"panels": [], "scale": (median, reference), "side": side}
    y = lay["top"]
    for k, (plane, grid, vec, seg, inside) in enumerate(
        zip(planes, grids, vectors, sections, insides, strict=True)
    ):
        x = gap + k * (panel + gap)
        tile, colours, lines = _slice_panel(
            grid, vec, seg, inside, median, reference, options.lines, s
        )
        named = primitives_near(primitives, centroid, grid, max(0.01, 0.02 * side))
        if len(named) <= MAX_NAMED:
            _name_primitives(tile, named, s)
        image[y : y + panel, x : x + panel] = tile
        view = VIEWS[plane.axis]
        at = float(grid.centre @ grid.normal)
        title = f"{plane.axis} = {at * 100 + 0.0:.1f} cm".replace("-0.0 ", "0.0 ")
        long = f"{title}  {view.name}, {view.seen}"
        if draw.text_box(long, s)[0] <= panel:
            title = long
        draw.draw_text(image, title, x, y - gap // 2, s, legends.INK, valign="bottom")
        marks["panels"].append(
            {
                "box": (x, y, x + panel, y + panel),
                "grid": grid,
                "outline": seg,
                "inside": inside,
                "lines": lines,
                "colours": colours,
                "named": named if len(named) <= MAX_NAMED else [],
            }
        )
    lx = gap + len(planes) * (panel + gap)
    marks["legend"] = _legend(image, lx, y, lay["legend"], panel, median, reference, s,
                              options.lines)  # fmt: skip
    return Figure(image, marks)


def _slice_panel(
    grid: SliceGrid,
    vectors: np.ndarray,
    outline: np.ndarray,
    inside: np.ndarray,
    median: float,
    reference: float,
    with_lines: bool,
    s: int,
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """One slice, linear RGB: the colours, the head, field lines, the axes and a scale bar;
    and the colours alone (linear, before the head and the marks)."""
    n = grid.shape[0]
    rgb, fu, fv = slice_colours(vectors, grid, median, reference)
    tile = srgb_to_linear(rgb).astype(np.float32)
    colours = tile.copy()
    _hatch(tile, inside, s)
    lines: list[np.ndarray] = []
    if with_lines:
        from hairc.runtime.figures.streamlines import evenly_spaced_lines

        strength = np.hypot(fu, fv)
        valid = ~inside & (strength > 1e-3 * max(reference, 1e-300))
        d_sep = max(n / 40.0, 6.0)
        lines = evenly_spaced_lines(fu, -fv, valid, d_sep, step=max(1.0, n / 1024))
        width = max(1.0, 0.45 * s)
        segs = [draw.polyline_segments(p[:: max(1, s // 2)]) for p in lines]
        heads = []
        spacing = ARROW_SPACING * d_sep
        for i, p in enumerate(lines):
            arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
            if arc[-1] < 3 * d_sep:
                continue
            # every `spacing` along the line, staggered from line to line (no rows of arrows)
            phase = (i * 0.6180339887498949) % 1.0
            at = (np.arange(int(arc[-1] / spacing) + 1) + phase) * spacing
            at = at[(at > d_sep) & (at < arc[-1] - d_sep)]
            if not len(at):
                at = np.array([0.5 * arc[-1]])
            for where in at:
                tip = int(np.searchsorted(arc, where))
                back = int(np.searchsorted(arc, arc[tip] - 2.0 * s))
                heads.append(draw.arrow_segments(p[back], p[tip], 2.5 * s + 2))
        allsegs = np.concatenate(segs + heads) if segs else np.zeros((0, 4))
        draw.draw_segments(tile, allsegs, width, LINE_COLOUR, LINE_ALPHA)
    draw.draw_segments(tile, outline, max(1.5, 0.7 * s), HEAD_OUTLINE)
    _axes_key(tile, grid, s)
    _scale_bar(tile, grid, s)
    return tile, colours, lines


def _name_primitives(tile: np.ndarray, named: list[tuple[str, float, float]], s: int) -> None:
    """A small ring at each primitive's origin, its name beside it."""
    width = max(1.0, 0.5 * s)
    r = 2.5 * s + 1
    for name, x, y in named:
        ring = draw.polyline_segments(draw.circle_points(x, y, r, 24), closed=True)
        draw.draw_segments(tile, ring, width + 2.0 * max(1, s // 2), HALO, 0.7)
        draw.draw_segments(tile, ring, width, (1, 1, 1))
        draw.draw_text(tile, name, x + r + 2 * s, y - r, s, (1, 1, 1), valign="bottom",
                       halo=HALO)  # fmt: skip


def _hatch(tile: np.ndarray, inside: np.ndarray, s: int) -> None:
    """Fill the head's cross-section dark, with light diagonal lines (a cut, as in a drawing)."""
    tile[inside] = draw.linear(HEAD_FILL)
    h, w = inside.shape
    yy, xx = np.mgrid[0:h, 0:w]
    t = (xx + yy + 1.0) / math.sqrt(2.0)
    period = 4.0 * s + 2.0
    d = np.minimum(np.mod(t, period), period - np.mod(t, period))
    cov = np.clip(0.5 * max(1.0, 0.4 * s) + 0.5 - d, 0.0, 1.0).astype(np.float32)
    draw.blend(tile, cov * inside, HEAD_HATCH)


def _axes_key(tile: np.ndarray, grid: SliceGrid, s: int) -> None:
    """Arrows along the panel's right and up, in their direction colours, named by axis."""
    n = tile.shape[0]
    view = next(v for v in VIEWS.values() if np.allclose(v.u, grid.u) and np.allclose(v.v, grid.v))
    length = max(0.08 * n, 12.0 * s)
    ox, oy = 6.0 * s + 2.0, n - 6.0 * s - 2.0
    tip = 2.5 * s + 2
    right = draw.arrow_segments((ox, oy), (ox + length, oy), tip)
    up = draw.arrow_segments((ox, oy), (ox, oy - length), tip)
    width = max(1.5, 0.6 * s)
    for segs, angle in ((right, 0.0), (up, 0.5 * math.pi)):
        draw.draw_segments(tile, segs, width + 2.0 * max(1, s // 2), HALO, 0.7)
        draw.draw_segments(tile, segs, width, direction_colour(angle, 1.0, 1.0))
    g = 3 * s + 2
    draw.draw_text(tile, view.u_label, ox + length + g, oy, s, (1, 1, 1), valign="middle",
                   halo=HALO)  # fmt: skip
    draw.draw_text(tile, view.v_label, ox + g, oy - length, s, (1, 1, 1), valign="middle",
                   halo=HALO)  # fmt: skip


def _scale_bar(tile: np.ndarray, grid: SliceGrid, s: int) -> None:
    """A bar of a round length (about a fifth of the panel) at the bottom right."""
    n = tile.shape[1]
    per_px = grid.size[0] / n
    target = 0.2 * grid.size[0]
    power = 10.0 ** math.floor(math.log10(target))
    length = max(m * power for m in (1, 2, 5) if m * power <= target * 1.0001)
    px = length / per_px
    x1 = n - 6.0 * s - 2.0
    x0 = x1 - px
    y = tile.shape[0] - 6.0 * s - 2.0
    bar = np.array([[x0, y, x1, y], [x0, y - 2 * s, x0, y + 2 * s], [x1, y - 2 * s, x1, y + 2 * s]])
    width = max(1.5, 0.6 * s)
    draw.draw_segments(tile, bar, width + 2.0 * max(1, s // 2), HALO, 0.7)
    draw.draw_segments(tile, bar, width, (1, 1, 1))
    cm = length * 100
    label = f"{cm:g} cm" if cm >= 1 else f"{length * 1000:g} mm"
    draw.draw_text(tile, label, 0.5 * (x0 + x1), y - 4 * s, s, (1, 1, 1), align="centre",
                   valign="bottom", halo=HALO)  # fmt: skip


def _legend(
    image: np.ndarray,
    x: int,
    y: int,
    width: int,
    height: int,
    median: float,
    reference: float,
    s: int,
    with_lines: bool,
) -> dict:
    """The orientation wheel and the strength ramp in the column at x."""
    gap = 8 * s
    line = font.LINE_HEIGHT * s
    ink = legends.INK
    draw.draw_text(image, "orientation", x, y, s, ink)
    label_w = draw.text_box("180\u00b0", s)[0] + 3 * s
    radius = max(8.0, min(0.5 * width - label_w - gap, 0.16 * height))
    cx = x + label_w + radius + s
    cy = y + line + gap + line + radius
    legends.direction_wheel(image, cx, cy, radius, s)
    ty = int(cy + radius + line + gap)
    draw.draw_text(image, "hue: angle in the plane", x, ty, s, ink)
    draw.draw_text(image, "grey: across the plane", x, ty + line, s, ink)
    ry = ty + 2 * line + 2 * gap
    draw.draw_text(image, "strength |F|", x, ry, s, ink)
    ramp_w = max(width - 2 * gap, 40)
    ramp_h = max(2 * line, 8)
    top = reference if reference > 0 else 1.0
    ticks = legends.brightness_ramp(image, x, ry + line + gap // 2, ramp_w, ramp_h,
                                    lambda v: brightness(v, median, reference), top, s)  # fmt: skip
    cy2 = ry + line + gap // 2 + ramp_h + line + gap
    notes = LEGEND_TEXT[2:4] if reference > 0 else LEGEND_TEXT[4:]
    for i, note in enumerate(notes):
        draw.draw_text(image, note, x, cy2 + i * line, s, ink)
    cy2 += (len(notes) - 1) * line
    marks = {"wheel": (cx, cy, radius), "ramp_ticks": ticks}
    if with_lines:
        ly = cy2 + line + gap
        mid = (x + 2.5 * line, ly + 0.5 * line)
        seg = np.concatenate([
            [[x, ly + 0.5 * line, x + 4 * line, ly + 0.5 * line]],
            draw.arrow_segments((mid[0] - 2.0 * s, mid[1]), mid, 2.5 * s + 2),
        ])  # fmt: skip
        draw.fill_rect(image, x - s, ly - s, x + 4 * line + s, ly + line + s, (0.25, 0.25, 0.25))
        draw.draw_segments(image, seg, max(1.0, 0.45 * s), LINE_COLOUR, LINE_ALPHA)
        draw.draw_text(image, "field lines", x + 4 * line + 2 * gap, ly + 0.5 * line - 0.5 * s,
                       s, ink, valign="middle")  # fmt: skip
    return marks
