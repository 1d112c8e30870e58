"""The folder hairc keeps what it can make again (compiled kernels, heads' depth maps, parsed
standard modules): the first writable of $HAIRC_CACHE_DIR, $NUMBA_CACHE_DIR,
$XDG_CACHE_HOME/hairc (~/.cache/hairc), or a folder in the system's temporary directory (a
service account with no home, a read-only container), so no command fails for want of a
writable cache. Imports nothing heavy: the compiler uses it too."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def cache_root() -> Path:
    """The first writable folder of the candidates (see the module doc)."""
    candidates = [os.environ.get("HAIRC_CACHE_DIR"), os.environ.get("NUMBA_CACHE_DIR")]
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    candidates.append(os.path.join(xdg, "hairc"))
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    candidates.append(os.path.join(tempfile.gettempdir(), f"hairc-cache-{uid}"))
    for candidate in candidates:
        if candidate and _writable(Path(candidate)):
            return Path(candidate)
    return Path(tempfile.mkdtemp(prefix="hairc-cache-"))


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True
