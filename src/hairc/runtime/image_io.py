"""Pictures through OpenImageIO: PNG, OpenEXR and TIFF, written atomically with metadata.

The renderer's images are linear RGBA float32 with premultiplied alpha. Integer formats
(PNG 8-bit, TIFF 16-bit) store straight alpha and sRGB-encoded colour, as viewers expect;
float formats (EXR half or float, TIFF float) store the linear premultiplied values as they are.
Every file is written to a temporary name in its own folder and moved into place with
`os.replace`, so a failed write never leaves a half-written picture behind.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from hairc import __version__
from hairc.errors import InputError, OutputError
from hairc.files import atomic_path, check_folder
from hairc.ir import formats
from hairc.runtime.colour import linear_to_srgb, srgb_to_linear

EXTENSIONS = formats.extensions("image")
# OIIO stamps the current time unless told otherwise; a fixed stamp keeps outputs
# byte-identical for the same script and seed.
FIXED_DATETIME = "1970:01:01 00:00:00"
_SRGB = "srgb_rec709_scene"
_LINEAR = "lin_rec709_scene"


def _as_rgba(image: np.ndarray) -> np.ndarray:
    arr = np.asarray(image, dtype=np.float32)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4) or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"expected an (H, W, 3) or (H, W, 4) image, got shape {arr.shape}")
    arr = np.nan_to_num(arr, nan=0.0, posinf=0.0, neginf=0.0)
    if arr.shape[2] == 3:
        arr = np.concatenate([arr, np.ones(arr.shape[:2] + (1,), np.float32)], axis=2)
    return arr


def _encode_integer(rgba: np.ndarray, keep_alpha: bool, bits: int) -> np.ndarray:
    """Premultiplied linear -> straight alpha, sRGB-encoded, quantised to `bits`."""
    alpha = np.clip(rgba[..., 3:4], 0.0, 1.0)
    safe = np.where(alpha > 0.0, alpha, 1.0)
    rgb = np.where(alpha > 0.0, rgba[..., :3] / safe, 0.0)
    encoded = linear_to_srgb(rgb)
    if keep_alpha:
        encoded = np.concatenate([encoded, alpha], axis=2)
    top = (1 << bits) - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    return np.ascontiguousarray(np.rint(encoded * top).astype(dtype))


def check_image_path(path: str | os.PathLike[str]) -> Path:
    """The path of a picture to write, checked before any work: an image extension
    (`ir.formats`) and an existing folder (OutputError)."""
    target = Path(path)
    if formats.by_extension(str(target), "image") is None:
        raise OutputError(
            f"cannot write a picture with extension {target.suffix or '(none)'!r}",
            hint=f"use one of {', '.join(EXTENSIONS)}",
            path=str(target),
        )
    check_folder(target)
    return target


def write_image(
    path: str | os.PathLike[str],
    rgba_linear: np.ndarray,
    metadata: dict[str, str] | None = None,
    *,
    float_data: bool = False,
) -> Path:
    """Write a linear, premultiplied RGB(A) float image to .png, .exr, .tif or .tiff.

    PNG: 8-bit sRGB, alpha only when some pixel is not opaque. EXR: half float (float with
    `float_data`), linear, with alpha. TIFF: 16-bit sRGB (linear float with `float_data`).
    `metadata` goes into the file's attributes ("Software" defaults to "hairc <version>");
    TIFF, which keeps no custom attributes, carries it as JSON in ImageDescription too.
    An unknown extension or a failed write raises OutputError and leaves no file."""
    target = check_image_path(path)
    ext = target.suffix.lower()
    rgba = _as_rgba(rgba_linear)
    h, w = rgba.shape[:2]
    opaque = bool(np.all(rgba[..., 3] >= 1.0))
    meta = {"Software": f"hairc {__version__}", "DateTime": FIXED_DATETIME}
    meta.update({str(k): str(v) for k, v in (metadata or {}).items()})
    if ext == ".exr":
        data = rgba
        fmt = oiio.FLOAT if float_data else oiio.HALF
        colourspace = _LINEAR
        unassociated = False
    elif ext in (".tif", ".tiff") and float_data:
        data = rgba
        fmt = oiio.FLOAT
        colourspace = _LINEAR
        unassociated = False
    else:
        bits = 8 if ext == ".png" else 16
        data = _encode_integer(rgba, keep_alpha=not opaque, bits=bits)
        fmt = oiio.UINT8 if bits == 8 else oiio.UINT16
        colourspace = _SRGB
        unassociated = True
    if ext in (".tif", ".tiff") and "ImageDescription" not in meta:
        meta["ImageDescription"] = json.dumps(
            {k: v for k, v in meta.items() if k != "DateTime"}, sort_keys=True
        )
    spec = oiio.ImageSpec(w, h, int(data.shape[2]), fmt)
    spec.channelnames = ("R", "G", "B", "A")[: data.shape[2]]
    if data.shape[2] == 4:
        spec.alpha_channel = 3
    for key in sorted(meta):
        spec.attribute(key, meta[key])
    spec.attribute("oiio:ColorSpace", colourspace)
    if unassociated:
        spec.attribute("oiio:UnassociatedAlpha", 1)
    if ext in (".exr", ".tif", ".tiff"):
        spec.attribute("compression", "zip")
    try:
        with atomic_path(target) as tmp:
            _write_oiio(tmp, spec, data, ext, target)
    except OSError as err:  # the temporary file itself could not be made
        raise OutputError(
            f"cannot write the file: {err.strerror or err}", path=str(target)
        ) from err
    return target


def _write_oiio(tmp: str, spec: oiio.ImageSpec, data: np.ndarray, ext: str, target: Path) -> None:
    out = oiio.ImageOutput.create(tmp)
    if out is None:
        raise OutputError(f"no writer for {ext}: {oiio.geterror()}", path=str(target))
    try:
        if not out.open(tmp, spec):
            raise OutputError(f"cannot open for writing: {out.geterror()}", path=str(target))
        if not out.write_image(data):
            raise OutputError(f"cannot write the picture: {out.geterror()}", path=str(target))
    finally:
        out.close()


def read_image(path: str | os.PathLike[str]) -> tuple[np.ndarray, dict[str, str]]:
    """Read a picture back: (linear premultiplied RGBA float32 (H, W, 4), string metadata).

    Integer files are decoded from sRGB and straight alpha; float files are returned as
    stored. JSON metadata in a TIFF's ImageDescription is merged into the dictionary."""
    source = str(path)
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(source, config)
    if inp is None:
        raise InputError(f"cannot read the picture: {oiio.geterror()}", path=source)
    try:
        spec = inp.spec()
        pixels = inp.read_image(format=oiio.FLOAT)
        if pixels is None:
            raise InputError(f"cannot read the picture: {inp.geterror()}", path=source)
    finally:
        inp.close()
    arr = np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    integer = spec.format.basetype in (oiio.UINT8, oiio.UINT16)
    rgb = arr[..., :3]
    alpha = arr[..., 3:4] if spec.nchannels >= 4 else np.ones_like(arr[..., :1])
    if integer:
        rgb = srgb_to_linear(rgb).astype(np.float32) * alpha
    rgba = np.concatenate([rgb, alpha], axis=2).astype(np.float32)
    meta: dict[str, str] = {}
    for attr in spec.extra_attribs:
        if isinstance(attr.value, str):
            meta[attr.name] = attr.value
    description = meta.get("ImageDescription", "")
    if description.startswith("{"):
        with contextlib.suppress(ValueError):
            extra = json.loads(description)
            if isinstance(extra, dict):
                for key, value in extra.items():
                    meta.setdefault(str(key), str(value))
    return rgba, meta
