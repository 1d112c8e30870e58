"""The bounding box of points, shared by the renderer (the shadow maps' extent, the depth
range of the hair) and the exporters (glTF accessor bounds, USD extents)."""

from __future__ import annotations

import numpy as np
from numba import njit

from hairc.runtime.kernel_ops import ENTRY, empty


@njit(**ENTRY)
def _bounds(points):
    lo = empty(3, np.float64)
    hi = empty(3, np.float64)
    for k in range(3):
        lo[k] = np.inf
        hi[k] = -np.inf
    for i in range(points.shape[0]):
        for k in range(3):
            v = points[i, k]
            if v < lo[k]:
                lo[k] = v
            if v > hi[k]:
                hi[k] = v
    return lo, hi


def bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float64 (3,) (lo, hi): the bounding box of (N, 3) points (N > 0)."""
    return _bounds(np.ascontiguousarray(points))
