"""Files in and out, for every part of hairc.

Output is atomic: written to a temporary file beside the target, then renamed over it, so a
failure (or Ctrl-C) never leaves a half-written file. Input is read whole, with errors that name
the file."""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

from .errors import InputError, OutputError

if TYPE_CHECKING:
    import numpy as np


def check_folder(path: str | os.PathLike[str]) -> None:
    """An output's folder must exist: checked before the work that produces the output."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"cannot write '{target}': the folder '{folder}' does not exist")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary path in the target's folder; on success it replaces `path`."""
    target = Path(path)
    check_folder(target)
    folder = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=suffix or target.suffix or ".tmp", dir=folder
    )
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual mode
    try:
        yield tmp
        os.replace(tmp, target)
    except OSError as exc:
        raise OutputError(f"cannot write '{target}': {exc.strerror or exc}") from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_atomic(
    path: str | os.PathLike[str], data: bytes | str | Iterable[bytes], size: int | None = None
) -> None:
    """Write text (UTF-8), bytes or a sequence of byte chunks atomically (OutputError). A
    file of a known size of at least RESERVE_BYTES has its blocks allocated before it is
    written (`reserve`): a list's or tuple's size is summed, an iterator's (chunks made as
    they are written) is `size`."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    chunks = [data] if isinstance(data, (bytes, bytearray, memoryview)) else data
    if isinstance(chunks, (list, tuple)):
        size = sum(memoryview(chunk).nbytes for chunk in chunks)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        if size is not None and size >= RESERVE_BYTES:
            reserve(f.fileno(), size)
        for chunk in chunks:
            write_pieces(f, chunk)
        if size is not None and f.tell() != size:  # a blocks' reserve would extend the file
            raise ValueError(f"wrote {f.tell()} bytes where {size} were announced")


RESERVE_BYTES = 1 << 20
# The most bytes handed to one write(2). Linux (6.x) gives a write's new page-cache pages in
# folios as large as the write, up to 2 MiB; on this project's machines (virtual machines that
# hand freed memory back to their host) a large folio costs several times as much to fill the
# first time as small ones: a new 631 MB file (braid's cyHair) in one write 0.72-0.81 s, in
# 1-2 MiB pieces 0.72-0.86 s, 128-256 KiB 0.12-0.87 s from one minute to the next, 64 KiB
# 0.14-0.36 s, 32 KiB 0.20 s (bench/memory.py, docs/PERFORMANCE.md). 10,000 calls cost ~15 ms.
WRITE_PIECE = 1 << 16


def write_pieces(f: BinaryIO, data: bytes | bytearray | memoryview | np.ndarray) -> None:
    """Write a bytes-like object (a C-contiguous array's bytes) to an open binary file in
    pieces of at most WRITE_PIECE bytes."""
    view = memoryview(data).cast("B")
    if view.nbytes <= WRITE_PIECE:
        f.write(view)
        return
    for start in range(0, view.nbytes, WRITE_PIECE):
        f.write(view[start : start + WRITE_PIECE])


def reserve(fd: int, size: int) -> None:
    """Allocate an empty file's blocks for `size` bytes before writing it (Linux's fallocate;
    write_atomic's large files and the .glb writer call it): a disk too full for it fails at
    once (OSError), before anything is written, and the writes land in blocks already
    allocated. On ext4 a 276 MB groom then writes in 0.05-0.09 s instead of 0.15-0.5 s, most
    of that the delayed allocation of the blocks and, when the file replaces the previous
    output, the release of that file's (docs/PERFORMANCE.md).
    Nothing happens where the system or the filesystem has no fallocate (no emulation by
    writing zeros, as posix_fallocate would do)."""
    call = _fallocate()
    if call is None or call(fd, 0, 0, size) == 0:
        return
    import ctypes

    code = ctypes.get_errno()
    if code in (errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL, errno.EPERM):
        return  # this filesystem allocates as it writes
    raise OSError(code, os.strerror(code))


@functools.cache
def _fallocate():
    """libc's fallocate(fd, mode, offset, len), or None where there is none."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        call = ctypes.CDLL(None, use_errno=True).fallocate
    except (OSError, AttributeError):
        return None
    call.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64]
    call.restype = ctypes.c_int
    return call


MAX_INPUT_BYTES = 2 * 1024**3  # the largest mesh, strand or IR file hairc reads


def input_problem(path: str | os.PathLike[str], limit: int = MAX_INPUT_BYTES) -> str | None:
    """Why `path` cannot be read as an input, checked before reading it, or None: it must be
    an existing regular file (not a directory, a device such as /dev/zero, a pipe or a socket,
    which read without bound or block) of at most `limit` bytes. A path with a NUL character
    in it names no file on any system."""
    if "\0" in os.fsdecode(path):
        return "is not a valid path: it contains a NUL character"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "does not exist"
    except OSError as exc:
        return f"cannot be read: {exc.strerror or exc}"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory, not a file"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a device, a pipe or a socket)"
    if st.st_size > limit:
        return f"is {st.st_size} bytes, over the input limit of {limit} bytes"
    return None


def read_bytes(path: str | os.PathLike[str], what: str, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The whole file, checked first (`input_problem`), or InputError naming it and `what` it
    should have been."""
    problem = input_problem(path, limit)
    if problem is not None:
        raise InputError(f"the {what} file {problem}", path=str(path))
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise InputError(f"cannot read the {what} file: {exc.strerror}", path=str(path)) from None
    if len(data) > limit:  # it grew while we looked
        message = f"the {what} file is over the input limit of {limit} bytes"
        raise InputError(message, path=str(path))
    return data
