"""The folder hairc keeps what it can make again (compiled kernels, heads' depth maps, parsed
standard modules): the first writable of $HAIRC_CACHE_DIR, $NUMBA_CACHE_DIR,
$XDG_CACHE_HOME/hairc (~/.cache/hairc), or a private folder in the system's temporary
directory (a service account with no home, a read-only container), so no command fails for
want of a writable cache. Imports nothing heavy: the compiler uses it too."""

from __future__ import annotations

import functools
import os
import stat
import tempfile
from pathlib import Path


def cache_root() -> Path:
    """The first writable folder of the candidates (see the module doc). The one in the
    temporary directory, a place every account can write, is taken only when this account
    owns it and no other may write in it: the cache holds pickles (numba's indexes, parsed
    modules) that are loaded as code, so a folder someone else made there first is passed
    over for a new private one."""
    candidates = [os.environ.get("HAIRC_CACHE_DIR"), os.environ.get("NUMBA_CACHE_DIR")]
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    candidates.append(os.path.join(xdg, "hairc"))
    for candidate in candidates:
        if candidate and _writable(Path(candidate)):
            return Path(candidate)
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    shared = Path(tempfile.gettempdir()) / f"hairc-cache-{uid}"
    if _writable(shared, private=True) and _private(shared):
        return shared
    return _made_here()


@functools.cache
def _made_here() -> Path:
    """A new private folder, one a process (every caller of cache_root in it shares it)."""
    return Path(tempfile.mkdtemp(prefix="hairc-cache-"))


def _private(folder: Path) -> bool:
    """Owned by this account, and no one else may write in it (always, where there are no
    accounts)."""
    if not hasattr(os, "getuid"):
        return True
    try:
        link, st = folder.lstat(), folder.stat()  # a symbolic link, and what it names
    except OSError:
        return False
    mine = link.st_uid == os.getuid() and st.st_uid == os.getuid()
    return mine and stat.S_ISDIR(st.st_mode) and not st.st_mode & 0o022


def _writable(folder: Path, private: bool = False) -> bool:
    try:
        folder.mkdir(mode=0o700 if private else 0o777, parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True
