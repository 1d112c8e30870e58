"""§5 rendering: hair as one-pixel lines in a supersampled image, filtered down.

The paper renders every strand segment as a one-pixel-wide line in a super-resolution image
and filters it down "regarding the diameter of the strands"; each strand is shaded with
Kajiya-Kay [10] and self-shadowed with a shadow buffer [12], or better, with deep shadows [14].
This package does exactly that, on whole arrays with numba kernels; `frame.render` runs the
stages in this order:

1. the head mesh z-buffered in the supersampled image (perspective-correct) (raster.py);
2. widths and colours (`hairc.runtime.colour`, from `ir.Render` when the strands carry none);
   the strands in the Morton order of their roots, so neighbouring strands share caches
   (`raster.spatial_order`);
3. every vertex projected; a segment is dropped when it is off the picture or hidden behind
   the head in every 8 x 8 tile it touches (exact, conservative culling), else it gets a
   front-to-back depth bucket (raster.py);
4. per light, a deep opacity map (the hair's coverage accumulated in depth layers that start
   at the first hair seen from the light: Yuksel & Keyser's deep opacity maps, a cheap form of
   the deep shadow maps of [14]) and a depth map of the head, read at every drawn segment
   (shadows.py);
5. Kajiya-Kay shading per segment and light, times its shadow (shading.py);
6. segments binned to horizontal bands of the image (sorted front to back in each band, so
   bands rasterise in parallel without write races) and drawn with a DDA; each covered pixel
   gains the opacity w / pixel_size of the hair there, composited front to back (raster.py);
7. the head (Lambert + ambient, shadowed by hair and head) or the background under the hair
   (composite.py);
8. a box (or tent) filter down to the output size (composite.py).

frame.py also holds the budgets, checked before any buffer is allocated, and `render_points`
(the head with dots, for the figures).

The result is linear RGBA float32 with premultiplied (associated) alpha. Every parallel loop
writes disjoint memory or reduces over a fixed number of chunks, so the same input gives the
same bytes whatever the number of threads.
"""

from hairc.runtime.bounds import bounds
from hairc.runtime.render.composite import downsample
from hairc.runtime.render.frame import (
    check_render_settings,
    render,
    render_memory,
    render_points,
)
from hairc.runtime.render.raster import BAND_ROWS, bin_segments, line_coverage, spatial_order
from hairc.runtime.render.shading import kajiya_kay
from hairc.runtime.render.shadows import ShadowMaps, build_shadow_maps

__all__ = [
    "BAND_ROWS",
    "ShadowMaps",
    "bin_segments",
    "bounds",
    "build_shadow_maps",
    "downsample",
    "kajiya_kay",
    "line_coverage",
    "render",
    "render_memory",
    "render_points",
    "check_render_settings",
    "spatial_order",
]
