"""USD BasisCurves (.usda / .usdc / .usd) read back as strands, for imported sweeps (§3.4).

Every BasisCurves prim the stage traverses (instance proxies included) gives its curves, in
traversal order, from curveVertexCounts and points at the earliest time (the default value
when nothing is animated), with the prim's local-to-world transform applied. Cubic curves
(bezier, bspline, catmullRom) give their control points as the polyline: §3.4 never fits a
curve and takes tangents by differences of control points anyway. A periodic curve is read
open. Units: when the stage authors `metersPerUnit` the points are scaled to metres (hairc's
own exports say 1), otherwise they stay in file units for `curves(..., scale:)` to convert
(USD's fallback would be centimetres; we do not guess). The up axis is not applied: place a
Z-up groom with the sweep's `transform`.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom

from hairc.errors import InputError
from hairc.files import input_problem

_HINT = "check that it is a valid USD layer (.usda text or .usdc crate)"


def read_usd_curves(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """(points float32 (V, 3), offsets int64 (N+1,)) of every BasisCurves prim of a USD stage,
    world frame, metres when the stage authors metersPerUnit (else file units). InputError when
    the file is missing, malformed, or holds no BasisCurves prim."""
    where = str(path)
    problem = input_problem(path)
    if problem is not None:
        raise InputError(f"the USD file {problem}", path=where)
    if Sdf.FileFormat.FindByExtension(Path(path).suffix) is None:  # USD picks by extension
        raise InputError(
            f"USD cannot open a file named {Path(path).suffix or '(no extension)'!r}",
            hint="name it .usda, .usdc or .usd",
            path=where,
        )
    try:
        stage = Usd.Stage.Open(where, Usd.Stage.LoadAll)
    except Tf.ErrorException as exc:
        raise InputError(
            f"cannot read the USD file: {_first_error(exc)}", hint=_HINT, path=where
        ) from None
    except Exception as exc:  # anything else pxr raises on a bad layer
        raise InputError(f"cannot read the USD file: {exc}", hint=_HINT, path=where) from None
    if stage is None:
        raise InputError("cannot read the USD file", hint=_HINT, path=where)
    time = Usd.TimeCode.EarliestTime()
    all_points: list[np.ndarray] = []
    all_counts: list[np.ndarray] = []
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    for prim in stage.Traverse(predicate):
        if not prim.IsA(UsdGeom.BasisCurves):
            continue
        points, counts = _prim_curves(UsdGeom.BasisCurves(prim), time, where)
        all_points.append(points)
        all_counts.append(counts)
    if not all_counts:
        raise InputError(
            "no BasisCurves prims on the USD stage",
            hint="a sweep file needs hair as BasisCurves (hairc export)",
            path=where,
        )
    points = np.concatenate(all_points)
    if stage.HasAuthoredMetadata(UsdGeom.Tokens.metersPerUnit):
        points = points * UsdGeom.GetStageMetersPerUnit(stage)
    counts = np.concatenate(all_counts)
    offsets = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return np.ascontiguousarray(points, dtype=np.float32), offsets


def _first_error(exc: Exception) -> str:
    """The first message of a Tf error ("Error in 'func' at line n in file f : 'message'")."""
    text = " ".join(str(exc).split())
    found = re.search(r" : '(.*?)'(?= Error in |$)", text)
    return (found.group(1) if found else text).strip()


def _prim_curves(
    curves: UsdGeom.BasisCurves, time: Usd.TimeCode, where: str
) -> tuple[np.ndarray, np.ndarray]:
    """(world points float64 (V, 3), counts int64 (N,)) of one BasisCurves prim."""
    name = str(curves.GetPath())
    raw_counts = curves.GetCurveVertexCountsAttr().Get(time)
    raw_points = curves.GetPointsAttr().Get(time)
    if raw_counts is None or raw_points is None:
        missing = "curveVertexCounts" if raw_counts is None else "points"
        raise InputError(f"BasisCurves {name} has no {missing}", hint=_HINT, path=where)
    counts = np.asarray(raw_counts, dtype=np.int64).reshape(-1)
    points = np.asarray(raw_points, dtype=np.float64).reshape(-1, 3)
    if np.any(counts < 0):
        raise InputError(f"BasisCurves {name} has a negative vertex count", path=where)
    if int(counts.sum()) != len(points):
        raise InputError(
            f"BasisCurves {name}: curveVertexCounts sum to {int(counts.sum())}, "
            f"but it has {len(points)} points",
            hint=_HINT,
            path=where,
        )
    if not np.all(np.isfinite(points)):
        raise InputError(f"BasisCurves {name} points hold NaN or infinity", path=where)
    # USD matrices act on row vectors: world = [p, 1] @ M
    m = np.asarray(UsdGeom.Xformable(curves).ComputeLocalToWorldTransform(time), dtype=np.float64)
    if not np.array_equal(m, np.eye(4)):
        points = points @ m[:3, :3] + m[3, :3]
    return points, counts
