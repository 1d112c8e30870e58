"""One item of a batch, as a worker runs it: compile the item's style (its base style with its
`--set` texts and seed), grow it once, write each strand file and picture atomically, hash
them, measure the strands, and return the manifest's row. Through `hairc.api`, so the files
are the bytes `hairc build` / `hairc render` write for the same settings.

A style that does not compile, or that the runtime refuses (an input, a budget), is a failed
row with its diagnostic; the batch goes on. Nothing of the groom leaves the worker but the
row: the strands stream to disk."""

from __future__ import annotations

import hashlib
import math
import os
import socket
import time
import traceback
from pathlib import Path
from typing import Any

from .spec import Item, number_of

CURLINESS_SAMPLE = 128  # strands, evenly spaced, whose curliness a row reports
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
QUANTILE_NAMES = ("min", "p05", "p25", "p50", "p75", "p95", "max")

# kinds of failure: "style" (the drawn style itself: it does not compile, or the runtime
# refuses it; the same again on a rerun, so a rerun keeps the row), "io" (an output that could
# not be written), "lost" (the worker died), "internal" (a bug); a rerun retries all but "style"
STYLE, IO, LOST, INTERNAL = "style", "io", "lost", "internal"


def sha256_file(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def base_row(item: Item) -> dict[str, Any]:
    return {
        "index": item.index,
        "status": None,
        "seed": item.seed,
        "style": item.style,
        "values": dict(item.values),
        "numbers": {k: number_of(v) for k, v in item.values.items() if k != "style"},
        "key": item.key,
        "ir_hash": None,
        "stats": None,
        "timings": {},
        "outputs": {},
        "error": None,
    }


def failed(row: dict[str, Any], code: str, text: str, kind: str) -> dict[str, Any]:
    row.update(status="failed", error={"code": str(code), "kind": kind, "message": text})
    return row


def run_item(item: Item, folder: str) -> dict[str, Any]:
    """Build one item into `folder` (the dataset's): its manifest row."""
    from .. import api, codes, ir
    from ..errors import BudgetError, HaircRuntimeError, InputError

    start, cpu = time.perf_counter(), time.process_time()
    row = base_row(item)
    row["host"] = f"{socket.gethostname()}:{os.getpid()}"
    timings: dict[str, float] = {}
    row["timings"] = timings
    outputs = item.outputs()
    try:
        style = api.compile(item.style, set=list(item.settings), seed=item.seed)
        pictures = {
            name: api.compile(item.style, set=list(item.render_settings(name)), seed=item.seed)
            for name in outputs
            if name.startswith("render:") or name == "thumbnail"
        }
    except api.CompileError as exc:
        return failed(row, exc.codes[0] if exc.codes else "", exc.text, STYLE)
    row["ir_hash"] = ir.content_hash(style)
    timings["compile"] = time.perf_counter() - start
    try:
        for name, picture in pictures.items():
            api.check_render(picture, Path(folder) / outputs[name])  # before any work
        groom = api.grow(style)
        timings.update(groom.timings)
        clock = time.perf_counter()
        for fmt in item.strands:
            api.export(groom, Path(folder) / outputs[fmt], fmt)
        timings["write"] = time.perf_counter() - clock
        clock = time.perf_counter()
        for name, picture in pictures.items():
            api.render(groom, Path(folder) / outputs[name], style=picture)
        if pictures:
            timings["render"] = time.perf_counter() - clock
        clock = time.perf_counter()
        row["stats"] = strand_stats(groom)
        timings["stats"] = time.perf_counter() - clock
    except HaircRuntimeError as exc:
        kind = STYLE if isinstance(exc, (InputError, BudgetError)) else IO
        return failed(row, exc.code, exc.render(), kind)
    except MemoryError:
        return failed(row, codes.RESOURCE_LIMIT, "out of memory", IO)
    except Exception as exc:  # a bug: the row says where, and the batch goes on
        tail = "".join(traceback.format_exception(exc)[-6:])
        return failed(row, "", f"internal error: {type(exc).__name__}: {exc}\n{tail}", INTERNAL)
    clock = time.perf_counter()
    row["outputs"] = {
        name: {
            "path": rel,
            "sha256": sha256_file(Path(folder) / rel),
            "bytes": (Path(folder) / rel).stat().st_size,
        }
        for name, rel in outputs.items()
    }
    timings["hash"] = time.perf_counter() - clock
    timings["total"] = time.perf_counter() - start
    timings["cpu"] = time.process_time() - cpu  # the worker's CPU seconds: < total when it waited
    row["status"] = "done"
    return row


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def strand_stats(groom) -> dict[str, Any]:
    """Strands, vertices, the quantiles of the strands' lengths (metres), and the curliness
    (`runtime.metrics.curliness`: arc length over its 2 cm moving average's) of up to
    CURLINESS_SAMPLE strands evenly spaced: its median and 90th percentile."""
    import numpy as np

    from ..runtime.metrics import curliness
    from ..runtime.strands import Strands

    n = groom.count
    out: dict[str, Any] = {"strands": n, "vertices": int(groom.points.shape[0])}
    if n == 0:
        out["length_m"] = None
        out["curliness"] = None
        return out
    lengths = groom.lengths()
    q = np.quantile(lengths, QUANTILES)
    out["length_m"] = {k: round(float(v), 6) for k, v in zip(QUANTILE_NAMES, q, strict=True)}
    pick = np.unique(np.linspace(0, n - 1, min(n, CURLINESS_SAMPLE)).round().astype(np.int64))
    counts = np.diff(groom.offsets)[pick]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    points = np.concatenate([groom.strand(int(i)) for i in pick])
    sample = Strands(points, offsets, groom.region[pick], groom.root_normal[pick],
                     groom.root_map[pick])  # fmt: skip
    c = curliness(sample)
    c = c[np.isfinite(c)]
    out["curliness"] = (
        {
            "p50": round(float(np.median(c)), 6),
            "p90": round(float(np.quantile(c, 0.9)), 6),
            "sampled": int(c.size),
        }  # fmt: skip
        if c.size
        else None
    )
    return out
