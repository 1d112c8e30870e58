"""Strand file formats: cyHair .hair, USC-HairSalon .data, TressFX .tfx (shared/docs/FORMATS.md)."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest

from conftest import third_party
from hairc.errors import InputError, OutputError
from hairc.runtime.formats import read_strands
from hairc.runtime.formats.cyhair import read_cyhair, write_cyhair
from hairc.runtime.formats.tfx import read_tfx, write_tfx
from hairc.runtime.formats.usc import read_usc, write_usc


def curves(counts: list[int], seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return rng.normal(size=(int(offsets[-1]), 3)).astype(np.float32), offsets


def strand_lengths(points: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    seg = np.linalg.norm(np.diff(points.astype(np.float64), axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return cum[offsets[1:] - 1] - cum[offsets[:-1]]


# ---------------------------------------------------------------- cyHair
@pytest.mark.parametrize("counts", [[3, 5, 1, 65536], [4, 4, 4]], ids=["segments", "default"])
def test_cyhair_round_trip_with_and_without_optional_arrays(tmp_path, counts):
    """GIVEN strands of varying point counts (segments array) or equal ones (default count)
    WHEN written with and without thickness/transparency/colour and read back
    THEN points and offsets are bit-identical, given arrays come back, absent ones are None."""
    pts, offs = curves(counts)
    v = len(pts)
    thick = np.linspace(0.1, 1.0, v, dtype=np.float32)
    transp = np.linspace(0.0, 0.5, v, dtype=np.float32)
    col = np.random.default_rng(1).random((v, 3)).astype(np.float32)
    path = tmp_path / "a.hair"
    write_cyhair(path, pts, offs, thickness=thick, transparency=transp, colour=col)
    p2, o2, t2, tr2, c2 = read_cyhair(path)
    np.testing.assert_array_equal(p2, pts)
    np.testing.assert_array_equal(o2, offs)
    np.testing.assert_array_equal(t2, thick)
    np.testing.assert_array_equal(tr2, transp)
    np.testing.assert_array_equal(c2, col)
    write_cyhair(path, pts, offs)
    p3, o3, t3, tr3, c3 = read_cyhair(path)
    np.testing.assert_array_equal(p3, pts)
    np.testing.assert_array_equal(o3, offs)
    assert t3 is None and tr3 is None and c3 is None
    flags = struct.unpack_from("<I", path.read_bytes(), 12)[0]
    assert bool(flags & 1) == (len(set(counts)) > 1)
    assert path.stat().st_size == 128 + 12 * v + (2 * len(counts) if flags & 1 else 0)


def test_cyhair_header_layout_is_the_reference_one(tmp_path):
    """GIVEN two strands written with info b"hairc"
    WHEN the raw header is decoded by hand
    THEN signature, counts, flags, defaults and info sit at the documented byte offsets."""
    pts, offs = curves([2, 3])
    path = tmp_path / "h.hair"
    write_cyhair(path, pts, offs, info=b"hairc")
    raw = path.read_bytes()
    assert raw[:4] == b"HAIR"
    assert struct.unpack_from("<III", raw, 4) == (2, 5, 1 | 2)
    assert struct.unpack_from("<5f", raw, 20) == (1.0, 0.0, 1.0, 1.0, 1.0)
    assert raw[40:45] == b"hairc" and raw[45:128] == bytes(83)
    assert struct.unpack_from("<HH", raw, 128) == (1, 2)


def test_cyhair_rejects_truncated_garbage_and_bad_headers(tmp_path):
    """GIVEN a valid file, then truncated, extended, re-signed, with unknown flags, without
    points, and with segment counts that disagree with the header
    WHEN each is read
    THEN each raises InputError (never a raw traceback or garbage arrays)."""
    pts, offs = curves([3, 4])
    path = tmp_path / "x.hair"
    write_cyhair(path, pts, offs)
    raw = bytearray(path.read_bytes())
    bad = {
        "truncated": raw[:-1],
        "extra": raw + b"\0\0\0\0",
        "short": raw[:50],
        "signature": b"HAIX" + raw[4:],
        "flags": raw[:12] + struct.pack("<I", 2 | 1 | 64) + raw[16:],
        "no_points": raw[:12] + struct.pack("<I", 1) + raw[16:],
        "counts": raw[:8] + struct.pack("<I", 8) + raw[12:128] + raw[128:] + bytes(12),
    }
    for name, data in bad.items():
        p = tmp_path / f"{name}.hair"
        p.write_bytes(bytes(data))
        with pytest.raises(InputError):
            read_cyhair(p)
    with pytest.raises(InputError):
        read_cyhair(tmp_path / "missing.hair")


def test_cyhair_write_limits_and_atomic_replace(tmp_path):
    """GIVEN a strand of 65,537 points, and an existing file
    WHEN writing the oversized strand, then a valid one over the existing file
    THEN the first raises OutputError and leaves the old file intact; the second replaces it
    and leaves no temporary file behind."""
    path = tmp_path / "keep.hair"
    small, so = curves([2])
    write_cyhair(path, small, so)
    before = path.read_bytes()
    big, bo = curves([65537])
    with pytest.raises(OutputError):
        write_cyhair(path, big, bo)
    assert path.read_bytes() == before
    p2, o2 = curves([5, 2])
    write_cyhair(path, p2, o2)
    assert read_cyhair(path)[0].shape == (7, 3)
    assert sorted(os.listdir(tmp_path)) == ["keep.hair"]


# ---------------------------------------------------------------- USC
def test_usc_round_trip_keeps_placeholder_strands(tmp_path):
    """GIVEN strands of 4, 1 (placeholder), 0 and 3 points
    WHEN written as USC .data and read back
    THEN points and offsets are identical and the file size is 4 + sum(4 + 12 n)."""
    pts, offs = curves([4, 1, 0, 3])
    path = tmp_path / "a.data"
    write_usc(path, pts, offs)
    p2, o2 = read_usc(path)
    np.testing.assert_array_equal(p2, pts)
    np.testing.assert_array_equal(o2, offs)
    assert path.stat().st_size == 4 + 4 * 4 + 12 * 8
    p3, o3 = read_strands(path)
    np.testing.assert_array_equal(p3, pts)


def test_usc_rejects_truncation_and_trailing_bytes(tmp_path):
    """GIVEN a valid USC file
    WHEN it is truncated, extended, or given a negative or huge count
    THEN reading raises InputError."""
    pts, offs = curves([4, 3])
    path = tmp_path / "a.data"
    write_usc(path, pts, offs)
    raw = path.read_bytes()
    cases = [
        raw[:-4],
        raw[:-2],
        raw + bytes(4),
        struct.pack("<i", -1) + raw[4:],
        raw[:4] + struct.pack("<i", 70000) + raw[8:],
        struct.pack("<i", 3) + raw[4:],
    ]
    for k, data in enumerate(cases):
        p = tmp_path / f"bad{k}.data"
        p.write_bytes(data)
        with pytest.raises(InputError):
            read_usc(p)


# ---------------------------------------------------------------- TressFX
PONYTAIL = {  # LICENSES.md: strands, vertices per strand, length min/mean/max (cm)
    "front_top.tfx": (876, 16, 3.40, 15.33, 39.39),
    "side.tfx": (3066, 16, 5.96, 25.03, 59.43),
    "back.tfx": (517, 16, 4.91, 14.99, 31.31),
    "tail.tfx": (474, 16, 28.27, 65.64, 92.42),
}


@pytest.mark.parametrize("name", sorted(PONYTAIL))
def test_tressfx3_ponytail_samples_match_their_documented_counts_and_lengths(name):
    """GIVEN AMD's TressFX 3.0 ponytail parts
    WHEN read
    THEN strand and vertex counts and min/mean/max strand lengths match LICENSES.md."""
    strands, verts, lo, mean, hi = PONYTAIL[name]
    hair = read_tfx(third_party("strands", "tressfx3_ponytail", name))
    assert hair.version == 3.0 and hair.inverse_mass is None
    assert hair.points.shape == (strands * verts, 3) and hair.points.dtype == np.float32
    np.testing.assert_array_equal(hair.offsets, np.arange(strands + 1) * verts)
    lengths = strand_lengths(hair.points, hair.offsets)
    np.testing.assert_allclose(
        [lengths.min(), lengths.mean(), lengths.max()], [lo, mean, hi], atol=0.006
    )


def test_tressfx3_testhair_and_tressfx4_ratboy_samples():
    """GIVEN TestHair1 (3.0) and Ratboy's mohawk (4.0)
    WHEN read (by extension through read_strands, and with read_tfx)
    THEN TestHair1 has 10027 x 4 points, every strand 11.00 long; Ratboy has 2228 x 32 points
    in metres (bbox about 0.2 x 0.9 x 0.6) with inverse mass 0 at every root and 1 at every tip."""
    pts, offs = read_strands(third_party("strands", "tressfx3_testhair1", "TestHair1.tfx"))
    assert pts.shape == (40108, 3) and len(offs) == 10028
    np.testing.assert_allclose(strand_lengths(pts, offs), 11.0, atol=1e-4)
    rat = read_tfx(third_party("strands", "tressfx4_ratboy", "Ratboy_mohawk.tfx"))
    assert rat.version == 4.0 and rat.points.shape == (71296, 3)
    np.testing.assert_array_equal(rat.offsets, np.arange(2229) * 32)
    assert rat.inverse_mass is not None
    assert np.all(rat.inverse_mass[rat.offsets[:-1]] == 0.0)
    assert np.all(rat.inverse_mass[rat.offsets[1:] - 1] == 1.0)
    ext = rat.points.max(axis=0) - rat.points.min(axis=0)
    assert np.all(ext < 1.0) and ext.max() > 0.5


@pytest.mark.parametrize("version", [3, 4])
def test_tressfx_round_trip_and_truncation(tmp_path, version):
    """GIVEN 5 strands of 6 vertices
    WHEN written as TressFX 3.0/4.0, read back, then read truncated or with a bad version
    THEN points come back identical; the damaged files raise InputError."""
    pts, offs = curves([6] * 5)
    path = tmp_path / "a.tfx"
    write_tfx(path, pts, offs, version=version)
    hair = read_tfx(path)
    np.testing.assert_array_equal(hair.points, pts)
    np.testing.assert_array_equal(hair.offsets, offs)
    assert hair.version == float(version)
    raw = path.read_bytes()
    for k, data in enumerate([raw[:-4], struct.pack("<f", 2.5) + raw[4:], raw[:100]]):
        p = tmp_path / f"bad{k}.tfx"
        p.write_bytes(data)
        with pytest.raises(InputError):
            read_tfx(p)


def test_read_strands_dispatches_by_extension_and_rejects_unknown(tmp_path):
    """GIVEN the same curves written as .hair and .data, and a .txt file
    WHEN read with read_strands (by extension, and by explicit format)
    THEN both give the same points and offsets; the unknown extension raises InputError."""
    pts, offs = curves([3, 2, 4])
    write_cyhair(tmp_path / "a.hair", pts, offs)
    write_usc(tmp_path / "a.data", pts, offs)
    for name in ("a.hair", "a.data"):
        p, o = read_strands(tmp_path / name)
        assert p.dtype == np.float32 and o.dtype == np.int64
        np.testing.assert_array_equal(p, pts)
        np.testing.assert_array_equal(o, offs)
    (tmp_path / "b.bin").write_bytes((tmp_path / "a.hair").read_bytes())
    np.testing.assert_array_equal(read_strands(tmp_path / "b.bin", "cyhair")[0], pts)
    (tmp_path / "a.txt").write_text("x")
    with pytest.raises(InputError):
        read_strands(tmp_path / "a.txt")
