"""Strand file formats: cyHair `.hair`, USC-HairSalon `.data`, TressFX `.tfx`, and the curves
of hairc's own exports: glTF lines `.glb`/`.gltf`, USD BasisCurves `.usda`/`.usdc`/`.usd`,
OBJ `l` polylines `.obj`.

`read_strands(path, format=None)` reads any of them into (points float32 (V, 3),
offsets int64 (N+1,)), choosing the reader by `format` (a name of `ir.formats` with `strands`)
or else by the file's extension. The readers live in the submodules; this
module also holds what the writers share (validated curve arrays); whole-file reads and atomic
writes are `hairc.files`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hairc.errors import InputError
from hairc.ir import formats


def _cyhair(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    from hairc.runtime.formats.cyhair import read_cyhair

    points, offsets, *_ = read_cyhair(path)
    return points, offsets


def _usc(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    from hairc.runtime.formats.usc import read_usc

    return read_usc(path)


def _tfx(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    from hairc.runtime.formats.tfx import read_tfx

    hair = read_tfx(path)
    return hair.points, hair.offsets


def _gltf(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    from hairc.runtime.formats.gltf_lines import read_gltf_lines

    return read_gltf_lines(path)


def _usd(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    from hairc.runtime.formats.usd_curves import read_usd_curves

    return read_usd_curves(path)


def _obj(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    from hairc.runtime.formats.obj_lines import read_obj_lines

    return read_obj_lines(path)


# format name (ir.formats, those with `strands`) -> its reader of (points, offsets)
READERS: dict[str, Callable[[str | os.PathLike[str]], tuple[np.ndarray, np.ndarray]]] = {
    "cyhair": _cyhair,
    "usc": _usc,
    "tfx": _tfx,
    "glb": _gltf,
    "gltf": _gltf,
    "usd": _usd,
    "obj": _obj,
}


def read_strands(
    path: str | os.PathLike[str], format: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 (V, 3), offsets int64 (N+1,)) of a strand file, in file units; the
    format by name (ir.formats) or else by the file's extension."""
    if format is None:
        found = formats.by_extension(str(path), "strands")
        if found is None:
            known = ", ".join(formats.extensions("strands"))
            raise InputError(
                f"unknown strand file extension {Path(path).suffix!r}",
                hint=f"use one of {known}",
                path=str(path),
            )
        format = found.name
    if format not in READERS:
        raise InputError(
            f"unknown strand format {format!r}", hint=", ".join(formats.STRAND_FORMATS)
        )
    return READERS[format](path)


# ---------------------------------------------------------------- helpers for the writers
def check_curves(points: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validated little-endian float32 (V, 3) points and int64 (N+1,) offsets for a writer."""
    pts = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 3)
    offs = np.asarray(offsets, dtype=np.int64).reshape(-1)
    if offs.shape[0] < 1 or offs[0] != 0 or offs[-1] != len(pts) or np.any(np.diff(offs) < 0):
        raise ValueError("offsets must rise from 0 to the number of points")
    return pts, offs
