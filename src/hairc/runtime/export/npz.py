"""NumPy `.npz` strands, for scripts and training code: `np.load(path)` gives

    points       float32 (V, 3), metres, Y up; strand i is points[offsets[i]:offsets[i + 1]]
    offsets      int64 (N + 1,)
    roots        float32 (N, 3), each strand's first point
    length       float32 (N,), each strand's arc length, metres
    region       int16 (N,), each root's scalp region, an index into region_names
    region_names str (R,), the style's regions in order
    root_normal  float32 (N, 3), the scalp normal at each root
    root_map     float32 (N, 2), each root's (azimuth, polar) on the flattened scalp map

The archive is stored uncompressed with fixed timestamps, so the same groom gives the same
bytes (numpy's own `savez` stamps the time of writing)."""

from __future__ import annotations

import io
import os
import zipfile

import numpy as np

from hairc.files import atomic_path, write_pieces

_EPOCH = (1980, 1, 1, 0, 0, 0)  # the earliest time a zip entry can hold


def strand_lengths(points: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """float64 (N,): the arc length of each strand."""
    offs = np.asarray(offsets, dtype=np.int64)
    if offs.shape[0] < 2:
        return np.zeros(0)
    d = np.diff(np.asarray(points), axis=0)
    seg = np.sqrt(np.einsum("ij,ij->i", d, d, dtype=np.float64))  # no float64 copy of the points
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return cum[offs[1:] - 1] - cum[offs[:-1]]


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A deterministic .npz archive of `arrays` (in the given order)."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        for name, array in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_EPOCH)
            info.external_attr = 0o644 << 16
            z.writestr(info, buf.getvalue())
    return out.getvalue()


def write_npz(path: str | os.PathLike[str], strands, region_names: tuple[str, ...]) -> None:
    """The groom's strands as .npz (see the module), atomically."""
    offsets = np.asarray(strands.offsets, dtype=np.int64)
    points = np.asarray(strands.points, dtype=np.float32)
    names = np.asarray(region_names, dtype=str) if region_names else np.zeros(0, dtype="<U1")
    arrays: dict[str, np.ndarray] = {
        "points": points,
        "offsets": offsets,
        "roots": points[offsets[:-1]],
        "length": strand_lengths(points, offsets).astype(np.float32),
        "region": np.asarray(strands.region, dtype=np.int16),
        "region_names": names,
        "root_normal": np.asarray(strands.root_normal, dtype=np.float32),
        "root_map": np.asarray(strands.root_map, dtype=np.float32),
    }
    data = npz_bytes(arrays)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write_pieces(f, data)
