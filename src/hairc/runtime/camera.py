"""Cameras for §5 rendering: presets, view and projection matrices, projection to pixels.

Conventions: world metres, Y up, the face looks down +Z, the character's left is +X.
Camera space is OpenGL's: the camera looks down -Z, +Y up, +X right. Pixel coordinates put
(0, 0) at the top-left corner of the image, x to the right, y down; pixel (i, j) covers
[i, i + 1) x [j, j + 1) so its centre is (i + 0.5, j + 0.5). Depth is the distance in front
of the camera along its viewing axis (positive for visible points).
"""

from __future__ import annotations

import math

import numpy as np

from hairc import ir

# The presets are IR data (ir.presets); re-exported for the renderer's callers.
from hairc.ir.presets import (  # noqa: F401
    PRESET_DISTANCE,
    PRESET_FOV,
    PRESET_TARGET,
    preset_camera,
)
from hairc.ir.types import CAMERA_PRESETS as PRESETS  # noqa: F401

NEAR = 0.01  # metres: points closer to the eye than this are not drawn
FAR = 100.0


def camera_basis(camera: ir.Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(eye, right, up, forward) as float64 unit vectors (forward points at the target)."""
    eye = np.asarray(camera.eye, dtype=np.float64)
    forward = np.asarray(camera.target, dtype=np.float64) - eye
    norm = np.linalg.norm(forward)
    if norm <= 0.0:
        raise ValueError("the camera's eye and target coincide")
    forward /= norm
    right = np.cross(forward, np.asarray(camera.up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:  # up parallel to the view: pick any perpendicular
        right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
        if np.linalg.norm(right) < 1e-9:
            right = np.cross(forward, np.array([1.0, 0.0, 0.0]))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return eye, right, up, forward


def view_matrix(camera: ir.Camera) -> np.ndarray:
    """The 4x4 world -> camera matrix (look-at; the camera looks down its -Z)."""
    eye, right, up, forward = camera_basis(camera)
    m = np.eye(4)
    m[0, :3] = right
    m[1, :3] = up
    m[2, :3] = -forward
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective_matrix(
    fov: float, aspect: float, near: float = NEAR, far: float = FAR
) -> np.ndarray:
    """The 4x4 OpenGL perspective projection (vertical `fov` in radians, aspect = w / h)."""
    f = 1.0 / math.tan(0.5 * fov)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def focal_pixels(camera: ir.Camera, height: int) -> float:
    """The focal length in pixels for an image `height` pixels tall."""
    return 0.5 * height / math.tan(0.5 * camera.fov)


def project(
    points: np.ndarray, camera: ir.Camera, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3) to pixel coordinates (N, 2) and depth (N,), float64.

    Identical to applying `perspective_matrix @ view_matrix`, the perspective divide and the
    viewport transform; points behind the eye get depth <= 0 (their pixels are meaningless)."""
    eye, right, up, forward = camera_basis(camera)
    d = np.asarray(points, dtype=np.float64) - eye
    cx = d @ right
    cy = d @ up
    depth = d @ forward
    f = focal_pixels(camera, height)
    safe = np.where(np.abs(depth) > 1e-12, depth, 1e-12)
    px = np.empty((d.shape[0], 2))
    px[:, 0] = 0.5 * width + f * cx / safe
    px[:, 1] = 0.5 * height - f * cy / safe
    return px, depth
