"""Strand file formats: cyHair `.hair`, USC-HairSalon `.data`, TressFX `.tfx`, and the curves
of hairc's own exports: glTF lines `.glb`/`.gltf`, USD BasisCurves `.usda`/`.usdc`/`.usd`,
OBJ `l` polylines `.obj`.

`read_strands(path, format=None)` reads any of them into (points float32 (V, 3),
offsets int64 (N+1,)), choosing the reader by `format` ("cyhair" | "usc" | "tfx" | "gltf" |
"usd" | "obj") or else by the file's extension. The readers live in the submodules; this
module also holds the helpers they share (whole-file reads that raise InputError, atomic
writes that raise OutputError).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hairc.compiler.lower import SWEEP_FORMATS
from hairc.runtime.atomic import atomic_path
from hairc.runtime.errors import InputError

# extension -> format: one table, the compiler's (it infers curves(...) formats too)
EXTENSIONS = SWEEP_FORMATS


def read_strands(
    path: str | os.PathLike[str], format: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 (V, 3), offsets int64 (N+1,)) of a strand file, in file units."""
    if format is None:
        format = EXTENSIONS.get(Path(path).suffix.lower())
        if format is None:
            known = ", ".join(sorted(EXTENSIONS))
            raise InputError(
                f"unknown strand file extension {Path(path).suffix!r}",
                hint=f"use one of {known}",
                path=str(path),
            )
    if format == "cyhair":
        from hairc.runtime.formats.cyhair import read_cyhair

        points, offsets, *_ = read_cyhair(path)
    elif format == "usc":
        from hairc.runtime.formats.usc import read_usc

        points, offsets = read_usc(path)
    elif format == "tfx":
        from hairc.runtime.formats.tfx import read_tfx

        hair = read_tfx(path)
        points, offsets = hair.points, hair.offsets
    elif format == "gltf":
        from hairc.runtime.formats.gltf_lines import read_gltf_lines

        points, offsets = read_gltf_lines(path)
    elif format == "usd":
        from hairc.runtime.formats.usd_curves import read_usd_curves

        points, offsets = read_usd_curves(path)
    elif format == "obj":
        from hairc.runtime.formats.obj_lines import read_obj_lines

        points, offsets = read_obj_lines(path)
    else:
        raise InputError(
            f"unknown strand format {format!r}", hint="cyhair, usc, tfx, gltf, usd or obj"
        )
    return points, offsets


# ---------------------------------------------------------------- helpers for the readers
def read_bytes(path: str | os.PathLike[str], what: str) -> bytes:
    """The whole file, or InputError naming it."""
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} file not found", path=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read {what} file: {exc.strerror}", path=str(path)) from None


def write_atomic(path: str | os.PathLike[str], chunks: list[bytes]) -> None:
    """Write the chunks through `atomic.atomic_path`: a reader never sees a half-written file."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        for chunk in chunks:
            fh.write(chunk)


def check_curves(points: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validated little-endian float32 (V, 3) points and int64 (N+1,) offsets for a writer."""
    pts = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 3)
    offs = np.asarray(offsets, dtype=np.int64).reshape(-1)
    if offs.shape[0] < 1 or offs[0] != 0 or offs[-1] != len(pts) or np.any(np.diff(offs) < 0):
        raise ValueError("offsets must rise from 0 to the number of points")
    return pts, offs
