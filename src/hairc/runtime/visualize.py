"""The paper's figures as pictures: a slice of the vector field (Fig. 4(c)), the hair length
over the scalp (Fig. 4(b)) and the scalp regions.

Every function returns linear RGB float32 (H, W, 3), ready for `image_io.write_image`
(which sRGB-encodes it): pseudo-colours are chosen in display space and decoded to linear,
so the file shows exactly the intended colours.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from hairc import ir
from hairc.runtime.colour import srgb_to_linear
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.render import render_points

FIGURES = ("field", "lengths", "regions")

# matplotlib's viridis at t = 0, 1/4, 1/2, 3/4, 1 (sRGB), linearly interpolated between
_VIRIDIS = np.array(
    [
        (0.267004, 0.004874, 0.329415),
        (0.229739, 0.322361, 0.545706),
        (0.127568, 0.566949, 0.550556),
        (0.369214, 0.788888, 0.382914),
        (0.993248, 0.906157, 0.143936),
    ]
)
# a categorical palette (Tableau 10), sRGB
_PALETTE = np.array(
    [
        (0.122, 0.467, 0.706),
        (1.000, 0.498, 0.055),
        (0.173, 0.627, 0.173),
        (0.839, 0.153, 0.157),
        (0.580, 0.404, 0.741),
        (0.549, 0.337, 0.294),
        (0.890, 0.467, 0.761),
        (0.498, 0.498, 0.498),
        (0.737, 0.741, 0.133),
        (0.090, 0.745, 0.812),
    ]
)
NO_HAIR_COLOUR = (0.35, 0.35, 0.35)  # sRGB: roots whose length is <= 0


def viridis(t: np.ndarray) -> np.ndarray:
    """sRGB (..., 3) of the viridis colormap at t in 0..1 (clipped)."""
    x = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    lo = np.minimum(np.floor(x).astype(np.int64), len(_VIRIDIS) - 2)
    f = (x - lo)[..., None]
    return _VIRIDIS[lo] * (1.0 - f) + _VIRIDIS[lo + 1] * f


def palette(index: np.ndarray) -> np.ndarray:
    """sRGB (..., 3): a distinct colour per category (cycling after 10)."""
    return _PALETTE[np.asarray(index, dtype=np.int64) % len(_PALETTE)]


# ---------------------------------------------------------------- Fig. 4(c)
def field_slice_image(
    field_fn: Callable[[np.ndarray], np.ndarray],
    origin: Sequence[float],
    axis_u: Sequence[float],
    axis_v: Sequence[float],
    size: tuple[float, float],
    resolution: tuple[int, int],
) -> np.ndarray:
    """A planar slice of a vector field as pseudo-colour (Fig. 4(c)).

    The plane is centred at `origin`, spanned by the unit vectors `axis_u` (image right) and
    `axis_v` (image up) over `size` = (extent along u, extent along v) metres, sampled at the
    pixel centres of `resolution` = (width, height). The direction d of the field gives the
    hue, 0.5 + 0.5 d as (R, G, B); the strength gives the brightness, log-scaled and
    normalised: log(1 + |F| / m) / log(1 + max |F| / m), m the median non-zero strength.
    `field_fn` maps points (N, 3) to vectors (N, 3). Returns linear RGB (H, W, 3)."""
    width, height = int(resolution[0]), int(resolution[1])
    o = np.asarray(origin, dtype=np.float64)
    u = np.asarray(axis_u, dtype=np.float64)
    v = np.asarray(axis_v, dtype=np.float64)
    su = ((np.arange(width) + 0.5) / width - 0.5) * size[0]
    sv = (0.5 - (np.arange(height) + 0.5) / height) * size[1]
    pts = o + sv[:, None, None] * v + su[None, :, None] * u
    vec = np.asarray(field_fn(pts.reshape(-1, 3)), dtype=np.float64).reshape(height, width, 3)
    vec = np.nan_to_num(vec, nan=0.0, posinf=0.0, neginf=0.0)
    strength = np.linalg.norm(vec, axis=-1)
    direction = vec / np.maximum(strength, 1e-300)[..., None]
    nonzero = strength[strength > 0]
    if nonzero.size:
        m = float(np.median(nonzero))
        brightness = np.log1p(strength / m) / np.log1p(float(nonzero.max()) / m)
    else:
        brightness = np.zeros_like(strength)
    display = (0.5 + 0.5 * direction) * brightness[..., None]
    return srgb_to_linear(display).astype(np.float32)


# ---------------------------------------------------------------- Fig. 4(b), regions
def _composite_rgb(rgba: np.ndarray, settings: ir.Render) -> np.ndarray:
    background = srgb_to_linear(settings.background)
    return (rgba[..., :3] + (1.0 - rgba[..., 3:4]) * background).astype(np.float32)


def _figure_settings(settings: ir.Render) -> ir.Render:
    """The head lit for a figure: the style's camera and lights, no shadows."""
    return dataclasses.replace(settings, shadows=False)


def length_map_image(
    head: TriangleMesh | None,
    roots: np.ndarray,
    lengths: np.ndarray,
    settings: ir.Render,
    radius: float = 2.0,
) -> np.ndarray:
    """The head rendered with each root splatted (a dot of `radius` pixels, hidden behind
    the head) in the viridis colour of its hair length, shortest dark blue to longest
    yellow (Fig. 4(b)); roots without hair (length <= 0) in grey. Linear RGB (H, W, 3)."""
    pts = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    lengths = np.asarray(lengths, dtype=np.float64).reshape(-1)
    if lengths.shape[0] != pts.shape[0]:
        raise ValueError("one length per root expected")
    grown = lengths > 0
    colours = np.tile(np.asarray(NO_HAIR_COLOUR), (pts.shape[0], 1))
    if grown.any():
        lo, hi = float(lengths[grown].min()), float(lengths[grown].max())
        t = (lengths[grown] - lo) / (hi - lo) if hi > lo else np.ones(int(grown.sum()))
        colours[grown] = viridis(t)
    rgba = render_points(head, pts, srgb_to_linear(colours), _figure_settings(settings), radius)
    return _composite_rgb(rgba, settings)


def regions_image(
    head: TriangleMesh | None,
    roots: np.ndarray,
    region: np.ndarray,
    settings: ir.Render,
    radius: float = 2.0,
) -> np.ndarray:
    """The head with each root splatted in its region's colour (a categorical palette, by
    region index). Linear RGB (H, W, 3)."""
    pts = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    colours = srgb_to_linear(palette(np.asarray(region).reshape(-1)))
    rgba = render_points(head, pts, colours, _figure_settings(settings), radius)
    return _composite_rgb(rgba, settings)


# ---------------------------------------------------------------- the CLI's figures
def figure(style: ir.Style, what: str) -> np.ndarray:
    """`hairc viz WHAT`: "field" (the sagittal slice through the scalp centroid, seen from
    the character's left, 50 cm square), "lengths" or "regions" (the style's roots on its
    head, seen by the style's camera). Linear RGB at the style's render size."""
    from hairc.runtime.fields import field_at
    from hairc.runtime.head import load_head
    from hairc.runtime.scalp import sample_roots, scalp_frame
    from hairc.runtime.shearing import strand_lengths
    from hairc.runtime.streams import stage

    if what not in FIGURES:
        raise ValueError(f"unknown figure {what!r}; expected one of {', '.join(FIGURES)}")
    settings = style.render
    head = load_head(style.head)
    frame = scalp_frame(head)
    centroid = np.asarray(frame.centroid, dtype=np.float64)
    if what == "field":
        return field_slice_image(
            lambda p: field_at(style.primitives, p, centroid),
            origin=centroid + np.array([0.0, -0.08, 0.0]),
            axis_u=(0.0, 0.0, -1.0),
            axis_v=(0.0, 1.0, 0.0),
            size=(0.5, 0.5 * settings.height / settings.width),
            resolution=(settings.width, settings.height),
        )
    rng = np.random.default_rng(stage(style.seed, "roots"))
    roots = sample_roots(head, frame, style.regions, style.hairs, rng)
    if what == "lengths":
        lengths = strand_lengths(roots, style.regions, style.length, frame)
        return length_map_image(head, roots.positions, lengths, settings)
    return regions_image(head, roots.positions, roots.region, settings)
