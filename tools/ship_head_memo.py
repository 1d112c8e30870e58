"""Write the built-in head's depth map and ray grid that hairc ships
(`src/hairc/runtime/builtin_head_memo.npz`, `runtime/memo.py`'s `SHIPPED`).

    .venv/bin/python tools/ship_head_memo.py          # rewrite the file
    .venv/bin/python tools/ship_head_memo.py --check  # exit 1 when it is out of date

Run it after a change to `runtime/collision.py` (which builds them) or to the built-in head:
their entries are named by a digest of both, so the old file no longer serves a first run
(it builds them, compiling their kernels) and tests/test_collision.py says so.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from hairc.runtime import memo
from hairc.runtime.head import shipped_memo_entries


def _same(made: dict[str, dict[str, np.ndarray]]) -> bool:
    """Whether `made`, written, is the shipped file byte for byte (the writing is
    deterministic: the archive's members are dated alike)."""
    with tempfile.TemporaryDirectory() as folder:
        again = Path(folder) / memo.SHIPPED.name
        memo.write_shipped(made, again)
        try:
            return again.read_bytes() == memo.SHIPPED.read_bytes()
        except OSError:
            return False


def main(argv: list[str]) -> int:
    if argv not in ([], ["--check"]):
        print(__doc__)
        return 2
    made = shipped_memo_entries()
    if argv == ["--check"]:
        same = _same(made)
        state = "up to date" if same else "out of date: run without --check"
        print(f"{memo.SHIPPED.name}: {state}")
        return 0 if same else 1
    memo.write_shipped(made)
    print(f"wrote {memo.SHIPPED} ({', '.join(sorted(made))})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
