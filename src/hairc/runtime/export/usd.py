"""USD export (.usda text, .usdc crate; .usd is crate) via usd-core.

/Groom (Xform, the default prim, kind component) holds /Groom/Head, a Mesh
(faceVertexCounts, faceVertexIndices, points, vertex normals, displayColor) and /Groom/Hair,
linear BasisCurves (curveVertexCounts, points, widths and displayColor per vertex). The stage
is in metres (metersPerUnit = 1) with Y up; arrays go to USD straight from numpy.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from pxr import Gf, Kind, Tf, Usd, UsdGeom, Vt

from hairc import __version__, ir
from hairc.errors import OutputError
from hairc.files import atomic_path
from hairc.runtime.bounds import bounds
from hairc.runtime.export import head_colour, strand_base_colours, vertex_colours, vertex_widths
from hairc.runtime.mesh import TriangleMesh
from hairc.runtime.strands import Strands

EXTENSIONS = (".usda", ".usdc", ".usd")


def _extent(points: np.ndarray) -> Vt.Vec3fArray:
    lo, hi = bounds(points)
    return Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))])


def build_stage(
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render | None = None,
    seed: Any = 0,
) -> Usd.Stage:
    """An in-memory stage holding the groom (see the module docstring)."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    root = UsdGeom.Xform.Define(stage, "/Groom")
    stage.SetDefaultPrim(root.GetPrim())
    Usd.ModelAPI(root.GetPrim()).SetKind(Kind.Tokens.component)
    stage.GetRootLayer().documentation = f"hairc {__version__}"
    if head is not None and head.faces.shape[0]:
        mesh = UsdGeom.Mesh.Define(stage, "/Groom/Head")
        verts = np.ascontiguousarray(head.vertices, dtype=np.float32)
        faces = np.ascontiguousarray(head.faces, dtype=np.int32)
        normals = np.asarray(head.vertex_normals(), dtype=np.float32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(verts))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1)))
        mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(normals)))
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)  # counter-clockwise outside
        mesh.CreateExtentAttr(_extent(verts))
        colour = Gf.Vec3f(*map(float, head_colour(settings)))
        mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([colour]))
    if strands is not None and strands.count:
        curves = UsdGeom.BasisCurves.Define(stage, "/Groom/Hair")
        points = np.ascontiguousarray(strands.points, dtype=np.float32)
        counts = np.ascontiguousarray(np.diff(strands.offsets), dtype=np.int32)
        widths = vertex_widths(strands, settings)
        colours, per_vertex = strand_base_colours(strands, settings, seed)
        curves.CreateTypeAttr(UsdGeom.Tokens.linear)
        curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(counts))
        curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
        curves.CreateWidthsAttr(Vt.FloatArray.FromNumpy(widths))
        curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
        # extent: the points' box grown by half the widest hair (what UsdGeom computes)
        lo, hi = bounds(points)
        pad = 0.5 * float(widths.max(initial=0.0))
        curves.CreateExtentAttr(
            Vt.Vec3fArray([Gf.Vec3f(*map(float, lo - pad)), Gf.Vec3f(*map(float, hi + pad))])
        )
        if per_vertex:
            primvar = curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
            primvar.Set(Vt.Vec3fArray.FromNumpy(vertex_colours(colours, True, strands.offsets)))
        else:
            primvar = curves.CreateDisplayColorPrimvar(UsdGeom.Tokens.uniform)
            primvar.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(colours)))
    return stage


def write_usd(
    path: str | os.PathLike[str],
    strands: Strands | None,
    head: TriangleMesh | None,
    settings: ir.Render | None = None,
    *,
    seed: Any = 0,
) -> None:
    """Write the groom as .usda (text) or .usdc / .usd (crate) atomically."""
    target = str(path)
    ext = os.path.splitext(target)[1].lower()
    if ext not in EXTENSIONS:
        raise OutputError(
            f"cannot write USD with extension {ext or '(none)'!r}",
            hint=f"use one of {', '.join(EXTENSIONS)}",
            path=target,
        )
    stage = build_stage(strands, head, settings, seed)
    args = {"format": "usdc"} if ext == ".usd" else {}
    try:
        with atomic_path(target) as tmp:
            try:
                ok = stage.GetRootLayer().Export(tmp, args=args)
            except Tf.ErrorException as err:
                raise OutputError(f"USD could not write the layer: {err}", path=target) from err
            if not ok:
                raise OutputError("USD could not write the layer", path=target)
    except OSError as err:
        raise OutputError(f"cannot write the file: {err.strerror or err}", path=target) from err
