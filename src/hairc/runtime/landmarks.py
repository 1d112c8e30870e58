"""Landmarks on the head a style grows on, and the fit of the reference head onto it.

A style is written for the reference head (the built-in head, untransformed: `head.crown` is a
point of it, and so are the primitives' places). To grow it on another head, the runtime fits
the reference head onto that head with an affine map T (`fit`), grows the style on T^-1 of the
head (where the style's fields were made for), and maps the strands back by T (`pipeline.grow`).
Field lines map onto field lines under T, so the groom follows the head: exactly for a moved,
turned or scaled built-in head (T is its transform), by least squares for a mesh.

A mesh's landmarks are measured as the reference head's are defined (`ir.landmarks`): where the
ray from its scalp centroid at the landmark's (azimuth, polar) leaves it, outermost; the ones a
script gives (`mesh(..., landmarks: landmarks(crown: ...))`) replace the measured ones. T is the
affine map that takes the reference landmarks and scalp centroid onto the mesh's with the
least squared error."""

from __future__ import annotations

import numpy as np

from hairc import ir
from hairc.errors import InputError
from hairc.runtime.collision import build_ray_grid, outermost_hits
from hairc.runtime.mesh import TriangleMesh

MIN_LANDMARKS = 5  # points (with the centroid) for a well-posed affine fit
FIT_ROUNDS = 4  # landmarks measured again along the fitted rays, and refitted
# a fit whose axes stretch or shrink the reference head more than this is not a head
MAX_STRETCH = 4.0


def measure(
    mesh: TriangleMesh, centroid: np.ndarray, directions: dict[str, np.ndarray] | None = None
) -> dict[str, np.ndarray]:
    """Each landmark of `ir.LANDMARKS` that the head has: the outermost point where the ray from
    `centroid` leaves the mesh, the ray at the landmark's scalp-map place (or along
    `directions[name]`); a ray that misses gives none."""
    names = list(ir.LANDMARKS)
    if directions is None:
        rays = np.array([ir.landmarks.direction(*ir.LANDMARKS[n][:2]) for n in names])
    else:
        rays = np.array([directions[n] for n in names], dtype=np.float64)
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    grid = build_ray_grid(mesh, centroid, 128)
    t, face = outermost_hits(grid, rays)
    origin = np.asarray(centroid, np.float64)
    return {n: origin + rays[i] * t[i] for i, n in enumerate(names) if face[i] >= 0}


def _affine(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The 4x4 affine map taking the source points (N, 3) nearest to the target (N, 3)."""
    a = np.concatenate([source, np.ones((len(source), 1))], axis=1)
    solution, *_ = np.linalg.lstsq(a, target, rcond=None)
    m = np.eye(4)
    m[:3, :3] = solution[:3].T
    m[:3, 3] = solution[3]
    return m


def fit(head: ir.Head, mesh: TriangleMesh, centroid: np.ndarray) -> np.ndarray | None:
    """The 4x4 affine map (float64) from the reference head onto `mesh` (the style's head in
    world coordinates, its scalp centroid `centroid`), or None where the style grows as written:
    `fit = false`, or the untransformed built-in head. InputError when a mesh's landmarks do not
    fit the reference head (too few found, or a map that is not a head's).

    A first fit takes the landmarks measured from the mesh's own scalp centroid, and that
    centroid, onto the reference's; then, FIT_ROUNDS times, each landmark is measured again
    along the ray from the fitted centroid through the fitted landmark, and the map refitted to
    the landmarks alone. The rounds converge on T for a mesh that is T of the reference head
    (T's rays are the mapped rays), where the first fit is off by the scalp centroid, which a
    stretch does not carry along."""
    if not head.fit:
        return None
    if isinstance(head, ir.BuiltinHead):
        m = np.array(head.transform, dtype=np.float64).reshape(4, 4)
        return None if np.array_equal(m, np.eye(4)) else m
    given = {mark.name: np.array(mark.point, np.float64) for mark in head.landmarks}
    found = {**measure(mesh, centroid), **given}
    names = [n for n in ir.LANDMARKS if n in found]
    if len(names) + 1 < MIN_LANDMARKS:
        missing = ", ".join(n for n in ir.LANDMARKS if n not in found)
        raise InputError(
            f"the head mesh has {len(names)} of the {len(ir.LANDMARKS)} landmarks (missing: "
            f"{missing}): too few to fit the style to it",
            hint="give them: mesh(..., landmarks: landmarks(crown: (x, y, z), ...)), "
            "or grow the style as written with mesh(..., fit: false)",
            path=head.path,
        )
    reference = {n: np.array(ir.REFERENCE[n]) for n in ir.LANDMARKS}
    source = np.array([reference[n] for n in names] + [ir.REFERENCE_CENTROID])
    m = _affine(source, np.array([found[n] for n in names] + [np.asarray(centroid)]))
    _check(m, head)
    for _ in range(FIT_ROUNDS):
        origin = apply(m, np.array([ir.REFERENCE_CENTROID]))[0]
        towards = {n: apply(m, reference[n][None, :])[0] - origin for n in ir.LANDMARKS}
        found = {**measure(mesh, origin, towards), **given}
        names = [n for n in ir.LANDMARKS if n in found]
        if len(names) < MIN_LANDMARKS:
            break
        m = _affine(np.array([reference[n] for n in names]), np.array([found[n] for n in names]))
        _check(m, head)
    return m


def _check(m: np.ndarray, head: ir.MeshHead) -> None:
    stretch = np.linalg.svd(m[:3, :3], compute_uv=False)
    if not (np.all(np.isfinite(m)) and stretch.min() > 1.0 / MAX_STRETCH
            and stretch.max() < MAX_STRETCH and np.linalg.det(m[:3, :3]) > 0.0):  # fmt: skip
        raise InputError(
            "the head mesh's landmarks do not fit the built-in head (the fit stretches it by "
            f"{stretch.min():.2g} to {stretch.max():.2g}, or mirrors it)",
            hint="orient the mesh Y up and facing +Z (mesh(..., transform: ...)), give its "
            "landmarks, or grow the style as written with mesh(..., fit: false)",
            path=head.path,
        )


def apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) under the affine map m (float64)."""
    p = np.asarray(points, dtype=np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def mapped_mesh(mesh: TriangleMesh, m: np.ndarray) -> TriangleMesh:
    """The mesh under the affine map m (faces reversed when m mirrors, so they stay
    counter-clockwise seen from outside); the scalp mask is kept."""
    faces = mesh.faces if np.linalg.det(m[:3, :3]) > 0 else mesh.faces[:, ::-1].copy()
    return TriangleMesh(vertices=apply(m, mesh.vertices), faces=faces, scalp=mesh.scalp)
