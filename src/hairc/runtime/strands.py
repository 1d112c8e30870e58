"""Strands: the groom as a structure of arrays (what every runtime stage passes on)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True, eq=False)
class Strands:
    """N polylines stored back to back.

    points:  float32 (V, 3), metres, world frame; strand i is
             points[offsets[i]:offsets[i + 1]], its root first.
    offsets: int64 (N + 1,), offsets[0] == 0, offsets[-1] == V; every strand has >= 2 points.
    region:  int16 (N,), index into the style's regions of the strand's root.
    root_normal: float32 (N, 3), the scalp normal at the root.
    root_map: float32 (N, 2), (azimuth, polar) of the root in the flattened scalp map.
    width:   float32 (V,), metres, per vertex (tapered root -> tip); None until set.
    colour:  float32 (V, 3), linear 0..1 per vertex; None until set.
    """

    points: np.ndarray
    offsets: np.ndarray
    region: np.ndarray
    root_normal: np.ndarray
    root_map: np.ndarray
    width: np.ndarray | None = None
    colour: np.ndarray | None = None

    @property
    def count(self) -> int:
        return int(self.offsets.shape[0] - 1)

    @property
    def counts(self) -> np.ndarray:
        return np.diff(self.offsets)

    def strand(self, i: int) -> np.ndarray:
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    def with_points(self, points: np.ndarray) -> Strands:
        return replace(self, points=np.ascontiguousarray(points, dtype=np.float32))

    @staticmethod
    def from_dense(
        dense: np.ndarray,
        counts: np.ndarray,
        region: np.ndarray,
        root_normal: np.ndarray,
        root_map: np.ndarray,
    ) -> Strands:
        """From a padded (N, K, 3) array whose strand i uses its first counts[i] points."""
        counts = np.asarray(counts, dtype=np.int64)
        k = dense.shape[1]
        mask = np.arange(k)[None, :] < counts[:, None]
        offsets = np.zeros(counts.shape[0] + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        return Strands(
            points=np.ascontiguousarray(dense[mask], dtype=np.float32),
            offsets=offsets,
            region=np.asarray(region, dtype=np.int16),
            root_normal=np.asarray(root_normal, dtype=np.float32),
            root_map=np.asarray(root_map, dtype=np.float32),
        )

    def arc_length(self) -> np.ndarray:
        """float32 (V,): the accumulated arc length from each vertex's root."""
        seg = np.linalg.norm(np.diff(self.points.astype(np.float64), axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        starts = self.offsets[:-1]
        per_vertex_start = np.repeat(cum[starts], self.counts)
        return (cum - per_vertex_start).astype(np.float32)
