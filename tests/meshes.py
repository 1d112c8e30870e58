"""Meshes and geometry checks shared by the tests (not a test module)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hairc.runtime.mesh import TriangleMesh


def uv_sphere(radius: float = 0.09, rings: int = 24, sectors: int = 48) -> TriangleMesh:
    theta = np.linspace(0.0, math.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * math.pi, sectors, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], axis=-1)
    verts = np.concatenate([[[0.0, 1.0, 0.0]], ring.reshape(-1, 3), [[0.0, -1.0, 0.0]]]) * radius
    idx = lambda r, s: 1 + r * sectors + s % sectors  # noqa: E731
    faces = []
    for s in range(sectors):
        faces.append((0, idx(0, s), idx(0, s + 1)))
        faces.append((len(verts) - 1, idx(rings - 2, s + 1), idx(rings - 2, s)))
        for r in range(rings - 2):
            faces += [(idx(r, s), idx(r + 1, s), idx(r, s + 1))]
            faces += [(idx(r, s + 1), idx(r + 1, s), idx(r + 1, s + 1))]
    return TriangleMesh(vertices=verts, faces=np.array(faces, dtype=np.int32))


@njit(cache=True)
def winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of a closed triangle mesh at each point (van Oosterom and
    Strackee's solid angle): 1 inside, 0 outside for an outward-wound mesh."""
    out = np.empty(points.shape[0])
    for k in range(points.shape[0]):
        px, py, pz = points[k, 0], points[k, 1], points[k, 2]
        total = 0.0
        for t in range(faces.shape[0]):
            i, j, m = faces[t, 0], faces[t, 1], faces[t, 2]
            ax, ay, az = vertices[i, 0] - px, vertices[i, 1] - py, vertices[i, 2] - pz
            bx, by, bz = vertices[j, 0] - px, vertices[j, 1] - py, vertices[j, 2] - pz
            cx, cy, cz = vertices[m, 0] - px, vertices[m, 1] - py, vertices[m, 2] - pz
            la = np.sqrt(ax * ax + ay * ay + az * az)
            lb = np.sqrt(bx * bx + by * by + bz * bz)
            lc = np.sqrt(cx * cx + cy * cy + cz * cz)
            det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
            ab = ax * bx + ay * by + az * bz
            bc = bx * cx + by * cy + bz * cz
            ca = cx * ax + cy * ay + cz * az
            total += np.arctan2(det, la * lb * lc + ab * lc + bc * la + ca * lb)
        out[k] = total / (2.0 * np.pi)
    return out


def vertices_inside(groom) -> int:
    """Vertices (roots excepted) closer to the scalp centroid than the exact outermost surface
    of the head along their ray."""
    from hairc.runtime.collision import build_ray_grid, outermost_hits

    pts = groom.strands.points.astype(np.float64)
    d = pts - groom.centroid
    r = np.linalg.norm(d, axis=1)
    grid = build_ray_grid(groom.head, groom.centroid, 256)
    surface, face = outermost_hits(grid, d / r[:, None])
    roots = np.zeros(len(pts), bool)
    roots[groom.strands.offsets[:-1]] = True
    return int(((face >= 0) & (r < surface - 1e-4) & ~roots).sum())
