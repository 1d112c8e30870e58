"""Maps painted over the scalp (`ir.ScalarMap`): lengths, root density, region masks, curl.

Groom artists paint over the scalp (XGen and Blender both work that way). A painted map is a
square image whose inscribed disc is the §2 flattened scalp map, as `hairc viz scalpmap` draws
its template: the crown at the centre, the front at the top, the character's left on the left,
polar angle `ir.MAP_RIM_DEGREES` at the rim (the template's convention is `scalp_map.MapFrame`
with the disc filling the square). A map point (azimuth, polar) is read bilinearly from one
channel of the image: v in 0..1 as stored (8- and 16-bit files scaled to 0..1, with no colour
conversion: a painted value is data, not a colour), then low + v (high - low). Points past
the rim read the rim.

Maps are read once per file and content (a small cache keyed by path, size and time), through
OpenImageIO, so any image it reads works; a map larger than MAX_MAP_SIZE pixels a side is
refused before it is decoded."""

from __future__ import annotations

import functools
import math
import os

import numpy as np
import OpenImageIO as oiio

from hairc import ir
from hairc.errors import BudgetError, InputError
from hairc.files import input_problem

MAX_MAP_SIZE = 8192  # pixels per side of a painted map


def template_frame(size: int):
    """The template's map frame: the disc filling a `size` x `size` image."""
    from hairc.runtime.figures.scalp_map import MapFrame

    half = 0.5 * size
    return MapFrame(size, half, half, half, math.radians(ir.MAP_RIM_DEGREES))


def _read(path: str, channel: int) -> np.ndarray:
    problem = input_problem(path)
    if problem is not None:
        raise InputError(f"the painted map file {problem}", hint="paths are relative to the "
                         "script that names them", path=path)  # fmt: skip
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise InputError(
            f"cannot read the painted map: {oiio.geterror()}",
            hint="a map is an image OpenImageIO reads: PNG, TIFF, OpenEXR",
            path=path,
        )
    try:
        spec = inp.spec()
        if max(spec.width, spec.height) > MAX_MAP_SIZE:
            raise BudgetError(
                f"the painted map is {spec.width} x {spec.height} pixels, over the map limit "
                f"of {MAX_MAP_SIZE} a side",
                hint="scale it down: a map is sampled once per root",
                path=path,
            )
        if spec.width != spec.height:
            raise InputError(
                f"the painted map is {spec.width} x {spec.height} pixels; a map is square",
                hint="paint over the template of `hairc viz scalpmap STYLE -o template.png`",
                path=path,
            )
        if channel >= spec.nchannels:
            raise InputError(
                f"the painted map has {spec.nchannels} channel(s); channel {channel} is "
                "not one of them",
                hint="channel: 0 reads the first (red, or grey)",
                path=path,
            )
        pixels = inp.read_image(format=oiio.FLOAT)
        if pixels is None:
            raise InputError(f"cannot read the painted map: {inp.geterror()}", path=path)
    finally:
        inp.close()
    arr = np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    out = np.ascontiguousarray(arr[..., channel], dtype=np.float64)
    if not np.all(np.isfinite(out)):
        raise InputError("the painted map holds values that are not numbers", path=path)
    return out


@functools.lru_cache(maxsize=16)
def _cached(path: str, size: int, mtime: int, channel: int) -> np.ndarray:
    return _read(path, channel)


def pixels(m: ir.ScalarMap) -> np.ndarray:
    """The map's channel as float64 (size, size), as stored (0..1 for integer files)."""
    try:
        st = os.stat(m.path)
    except OSError:
        return _read(m.path, m.channel)  # reports the missing file
    return _cached(m.path, st.st_size, st.st_mtime_ns, m.channel)


def sample(m: ir.ScalarMap, azimuth: np.ndarray, polar: np.ndarray) -> np.ndarray:
    """float64: the map read at the map points (radians), low + v (high - low), bilinearly."""
    image = pixels(m)
    size = image.shape[0]
    frame = template_frame(size)
    rim = math.radians(ir.MAP_RIM_DEGREES)
    p = np.minimum(np.asarray(polar, dtype=np.float64), rim)
    xy = frame.to_pixels(np.asarray(azimuth, dtype=np.float64), p) - 0.5  # pixel centres
    x = np.clip(xy[..., 0], 0.0, size - 1.0)
    y = np.clip(xy[..., 1], 0.0, size - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), size - 2) if size > 1 else np.zeros_like(x, int)
    y0 = np.minimum(np.floor(y).astype(np.int64), size - 2) if size > 1 else np.zeros_like(y, int)
    if size == 1:
        v = np.full(np.shape(x), image[0, 0])
    else:
        fx, fy = x - x0, y - y0
        v = (image[y0, x0] * (1 - fx) * (1 - fy) + image[y0, x0 + 1] * fx * (1 - fy)
             + image[y0 + 1, x0] * (1 - fx) * fy + image[y0 + 1, x0 + 1] * fx * fy)  # fmt: skip
    return m.low + v * (m.high - m.low)


def check(m: ir.ScalarMap | None) -> None:
    """Read a map as growing would (InputError, BudgetError with its path), for `hairc check`."""
    if m is not None:
        pixels(m)


def maps_of(style: ir.Style) -> list[ir.ScalarMap]:
    """Every painted map a style reads."""
    out = [style.density] + [r.mask for r in style.regions]
    out += [style.length.map] if isinstance(style.length, ir.MapLength) else []
    out += [r.length.map for r in style.regions if isinstance(r.length, ir.MapLength)]
    out += [style.curl.amount] if style.curl is not None else []
    return [m for m in out if m is not None]


__all__ = ["MAX_MAP_SIZE", "check", "maps_of", "pixels", "sample", "template_frame"]
