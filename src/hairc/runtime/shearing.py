"""Shearing (§2): the length of every strand from where its root sits on the scalp.

Two length distributions, as in the paper:
- a BSP tree whose inner planes split the scalp into regions and whose leaf planes are the
  hairdresser's reference planes: "setting the length of a strand to be the length of the
  shortest path outside the scalp between its root and that reference plane ... We actually use
  a sphere to approximate the shape of the scalp";
- the six-point "diamond": lengths at the head's intersections with the axes of the frame at
  the scalp centroid, interpolated linearly over the eight triangles those six points span,
  on the triangle that a root's central projection from the centroid hits.

Lengths <= 0 mean "no hair here": they are returned as they are and the caller drops those
strands (the diamond may interpolate to negative lengths; a root past its cut plane gets 0).
"""

from __future__ import annotations

import numpy as np

from hairc import ir
from hairc.runtime.scalp import Roots, ScalpFrame


def cut_length(
    positions: np.ndarray, plane: ir.Plane, sphere_centre: np.ndarray, sphere_radius: float
) -> np.ndarray:
    """float64 (N,): the shortest path outside the sphere from each root (projected onto the
    sphere) to the plane (§2).

    Work in the 2D plane through the sphere's centre o spanned by m, the plane's unit normal
    turned to point from o towards the plane, and the root's radial direction u. With H >= 0
    the distance from o to the plane and alpha the angle between u and m, the root is at
    R (sin alpha, cos alpha) and the plane is the line z = H:
    - R cos alpha > H: the root is already past the plane (on the far side from the centre): 0;
    - cos alpha >= 0: the perpendicular from the root to the plane never enters the sphere
      (its distance to o grows along the way): H - R cos alpha;
    - cos alpha < 0: the perpendicular would cross the sphere; the shortest path wraps the
      great circle to the tangent point at alpha = pi/2, whose tangent is the perpendicular
      itself, then goes straight: R (alpha - pi/2) + H. (A path leaving the sphere earlier,
      at angle beta in (pi/2, alpha), reaches the plane along its tangent after
      (H - R cos beta) / sin beta, and R (alpha - beta) + (H - R cos beta) / sin beta falls
      monotonically towards beta = pi/2.)
    When the plane passes through o (H = 0), m is the plane's own normal."""
    o = np.asarray(sphere_centre, dtype=np.float64)
    radius = float(sphere_radius)
    n = np.asarray(plane.normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    offset = float(plane.offset) / float(np.linalg.norm(plane.normal))
    signed = float(n @ o) - offset  # > 0: the centre is on the normal's side
    m = -n if signed > 0.0 else n
    height = abs(signed)
    d = np.asarray(positions, dtype=np.float64) - o
    r = np.linalg.norm(d, axis=1)
    cos_a = np.where(r > 0.0, (d @ m) / np.maximum(r, 1e-300), 1.0)
    cos_a = np.clip(cos_a, -1.0, 1.0)
    alpha = np.arccos(cos_a)
    straight = height - radius * cos_a
    wrapped = height + radius * (alpha - 0.5 * np.pi)
    length = np.where(cos_a >= 0.0, straight, wrapped)
    return np.where(radius * cos_a > height, 0.0, length)


def _bsp(
    node: ir.BspNode, positions: np.ndarray, index: np.ndarray, frame: ScalpFrame, out: np.ndarray
) -> None:
    if index.size == 0:
        return
    if isinstance(node, ir.BspCut):
        out[index] = cut_length(
            positions[index], node.plane, frame.sphere_centre, frame.sphere_radius
        )
        return
    n = np.asarray(node.plane.normal, dtype=np.float64)
    above = positions[index] @ n >= node.plane.offset
    _bsp(node.above, positions, index[above], frame, out)
    _bsp(node.below, positions, index[~above], frame, out)


def bsp_lengths(model: ir.BspLength, positions: np.ndarray, frame: ScalpFrame) -> np.ndarray:
    """float64 (N,): each root sent down the tree (to `above` when dot(n, x) >= offset, x the
    root in world coordinates) and cut to its leaf's plane (`cut_length`)."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(p.shape[0])
    _bsp(model.root, p, np.arange(p.shape[0]), frame, out)
    return out


def diamond_lengths(
    model: ir.DiamondLength, positions: np.ndarray, centroid: np.ndarray, reach: np.ndarray
) -> np.ndarray:
    """float64 (N,): §2's diamond. Its six vertices are where the head meets the axes from the
    centroid, at distances `reach` (+X, -X, +Y, -Y, +Z, -Z; ScalpFrame.reach). A root's
    direction d from the centroid, projected centrally onto the plane of its octant's
    triangle (the vertices a_x sx e_x, a_y sy e_y, a_z sz e_z, s the signs of d), hits it
    where |dx| / a_x + |dy| / a_y + |dz| / a_z scales d to the plane; the barycentric
    coordinates of that point are the three terms over their sum, and weight the lengths at
    the triangle's corners (left/right, top/bottom, front/back)."""
    d = np.asarray(positions, dtype=np.float64).reshape(-1, 3) - np.asarray(centroid, float)
    r = np.asarray(reach, dtype=np.float64).reshape(6)
    a = np.abs(d) / np.where(d >= 0.0, r[[0, 2, 4]], r[[1, 3, 5]])
    total = a.sum(axis=1)
    w = np.where(total[:, None] > 0.0, a / np.maximum(total, 1e-300)[:, None], 0.0)
    w[total == 0.0, 1] = 1.0  # the centroid itself: the top's length
    lx = np.where(d[:, 0] >= 0.0, model.left, model.right)
    ly = np.where(d[:, 1] >= 0.0, model.top, model.bottom)
    lz = np.where(d[:, 2] >= 0.0, model.front, model.back)
    return w[:, 0] * lx + w[:, 1] * ly + w[:, 2] * lz


def lengths_of(model: ir.LengthModel, positions: np.ndarray, frame: ScalpFrame) -> np.ndarray:
    """float64 (N,): the lengths of strands rooted at `positions` under one length model."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if isinstance(model, ir.FixedLength):
        return np.full(p.shape[0], float(model.length))
    if isinstance(model, ir.BspLength):
        return bsp_lengths(model, p, frame)
    if isinstance(model, ir.DiamondLength):
        return diamond_lengths(model, p, frame.centroid, frame.reach)
    if isinstance(model, ir.MapLength):  # painted: read at each root's map place
        from .maps import sample
        from .scalp import flatten

        azimuth, polar = flatten(p, frame.centroid)
        return sample(model.map, azimuth, polar)
    raise TypeError(f"not a length model: {model!r}")


def strand_lengths(
    roots: Roots,
    regions: tuple[ir.Region, ...],
    default_length: ir.LengthModel,
    frame: ScalpFrame,
) -> np.ndarray:
    """float64 (N,): the length of each root's strand (§2), by its region's `length` or, where
    that is None, the style's `default_length`. Lengths <= 0 mean no hair: callers drop those
    strands."""
    out = np.zeros(roots.count)
    region = np.asarray(roots.region)
    for index, reg in enumerate(regions):
        sel = np.flatnonzero(region == index)
        if sel.size:
            model = reg.length if reg.length is not None else default_length
            out[sel] = lengths_of(model, roots.positions[sel], frame)
    return out
