"""`hairc snapshot FILE...` / `hairc snapshot --check FILE...`: golden tests of a user's styles.

A snapshot of `styles/bob.hair` lives beside it in `styles/__snapshots__/`:
- `bob.ir.json`: the compiled IR (canonical JSON), as `hairc ir` prints it;
- `bob.stats.json`: the groom's statistics, grown at snapshot settings (at most SNAPSHOT_HAIRS
  strands): strand and vertex counts, length quantiles and curliness quantiles
  (`runtime.metrics.curliness`), with the folder the IR's paths are relative to;
- `bob.png`: a thumbnail (THUMBNAIL pixels square).
With `--style NAME` the files are `bob.NAME.*`. `--check` compiles and grows each style again
and compares: the IR field by field (`irdiff`, exactly), the statistics within `--tolerance`
(relative; counts exactly). A style that moved is reported with what moved and its new
thumbnail is written as `bob.new.png` to look at; the check exits 1. So a change to a file that
several styles import shows every style it moves, and only those."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field

from hairc.cli import EXIT_IO, EXIT_OK, EXIT_SCRIPT, EXIT_USAGE  # the exit codes of every command

SNAPSHOT_HAIRS = 1000  # strands grown for the statistics and the thumbnail
THUMBNAIL = 192  # pixels a side
FOLDER = "__snapshots__"
QUANTILES = (5, 25, 50, 75, 95)  # of the strands' lengths, percent
CURL_QUANTILES = (50, 90)
TOLERANCE = 0.02  # relative change of a statistic that --check lets pass
LENGTH_FLOOR = 0.0005  # metres: length changes below this always pass
CURL_FLOOR = 0.005  # curliness changes below this always pass
STATS_VERSION = 1


def add_parser(sub, add_compile_options) -> None:
    p = sub.add_parser(
        "snapshot",
        help="store (or --check) each style's IR, strand statistics and thumbnail beside it",
        description="Golden tests for your own styles. Without --check, write "
        f"{FOLDER}/NAME.ir.json, NAME.stats.json and NAME.png beside each FILE. With --check, "
        "compile and grow each FILE again and fail (exit 1) with a report when its IR changed "
        "or its statistics moved beyond the tolerance.",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="a .hair script")
    p.add_argument("--check", action="store_true", help="compare with the stored snapshots")
    p.add_argument(
        "--tolerance",
        type=_fraction,
        default=TOLERANCE,
        metavar="FRACTION",
        help=f"relative change of a statistic that passes (default {TOLERANCE:g})",
    )
    add_compile_options(p)


def _fraction(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--tolerance must be a number, not {text!r}") from None
    if not 0.0 <= x <= 1.0:
        raise argparse.ArgumentTypeError(f"--tolerance must lie in 0..1, not {text!r}")
    return x


@dataclass
class Outcome:
    file: str
    status: str  # "written", "ok", "moved", "missing", "error"
    lines: list[str] = field(default_factory=list)


def run(opts: argparse.Namespace) -> int:
    from ..errors import HaircRuntimeError

    settings = list(opts.settings)
    if opts.hairs is not None:
        settings.append(f"hairs={opts.hairs}")
    if opts.seed is not None:
        settings.append(f"seed={opts.seed}")
    for f in opts.files:
        if f.startswith("stdlib:") or not f.lower().endswith(".hair"):
            sys.stderr.write(f"hairc: error: {f}: snapshot takes .hair scripts of your own\n")
            return EXIT_USAGE
    outcomes: list[Outcome] = []
    status = EXIT_OK
    for f in opts.files:
        try:
            outcome = _one(f, opts, settings)
        except HaircRuntimeError as exc:
            sys.stderr.write(exc.render() + "\n")
            outcome, status = Outcome(f, "error"), max(status, EXIT_IO)
        except _Failed as exc:
            outcome, status = Outcome(f, "error"), max(status, exc.code)
        except OSError as exc:  # the snapshot folder cannot be made or read
            sys.stderr.write(f"error: {f}: {exc.strerror or exc}: {exc.filename or ''}\n")
            outcome, status = Outcome(f, "error"), max(status, EXIT_IO)
        outcomes.append(outcome)
        _report(outcome)
    if opts.check:
        bad = [o for o in outcomes if o.status in ("moved", "missing")]
        ok = sum(o.status == "ok" for o in outcomes)
        summary = f"{ok} of {len(outcomes)} snapshot{'s' if len(outcomes) != 1 else ''} match"
        if bad:
            summary += f"; {len(bad)} moved or missing (`hairc snapshot FILE...` accepts them)"
            status = max(status, EXIT_SCRIPT)
        print(summary)
    return status


class _Failed(Exception):
    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def _report(o: Outcome) -> None:
    if o.status == "error":
        return
    print(f"{o.file}: {o.status}")
    for line in o.lines:
        print(f"  {line}")


def paths(file: str, style: str | None) -> tuple[str, str, str, str]:
    """(ir, stats, thumbnail, new thumbnail) paths of FILE's snapshot."""
    folder = os.path.join(os.path.dirname(os.path.abspath(file)), FOLDER)
    stem = os.path.basename(file)[: -len(".hair")]
    if style:
        stem = f"{stem}.{style}"
    base = os.path.join(folder, stem)
    return f"{base}.ir.json", f"{base}.stats.json", f"{base}.png", f"{base}.new.png"


def _one(file: str, opts: argparse.Namespace, settings: list[str]) -> Outcome:
    from .. import ir
    from .sources import SourceError, load

    try:
        loaded = load(file, style=opts.style, settings=settings)
    except SourceError as exc:
        raise _Failed(exc.code) from None
    ir_path, stats_path, png_path, new_png = paths(file, opts.style)
    groom, picture = _grow(loaded.style)
    stats = statistics(groom)
    stats_doc = {"version": STATS_VERSION, "root": loaded.root, **stats}
    if not opts.check:
        from ..files import write_atomic
        from ..runtime.image_io import write_image

        os.makedirs(os.path.dirname(ir_path), exist_ok=True)
        write_atomic(ir_path, ir.to_json(loaded.style))
        write_atomic(stats_path, json.dumps(stats_doc, indent=2, sort_keys=True) + "\n")
        write_image(png_path, picture)
        if os.path.exists(new_png):
            os.remove(new_png)
        return Outcome(file, "written", [f"wrote {os.path.relpath(ir_path)} and beside it"])
    stored = _stored(ir_path, stats_path)
    if isinstance(stored, str):
        return Outcome(file, "missing", [stored])
    old_style, old_stats = stored
    lines = _ir_changes(old_style, old_stats.get("root", ""), loaded)
    lines += compare_stats(old_stats, stats, opts.tolerance)
    if not lines:
        if os.path.exists(new_png):
            os.remove(new_png)
        return Outcome(file, "ok")
    from ..runtime.image_io import write_image

    write_image(new_png, picture)
    lines.append(f"new thumbnail: {os.path.relpath(new_png)} (stored: {os.path.relpath(png_path)})")
    return Outcome(file, "moved", lines)


def _stored(ir_path: str, stats_path: str):
    """(the stored style, the stored statistics), or why there are none."""
    from .. import ir

    try:
        with open(ir_path, encoding="utf-8") as f:
            text = f.read()
        with open(stats_path, encoding="utf-8") as f:
            stats = json.load(f)
    except FileNotFoundError:
        return f"no snapshot ({os.path.relpath(ir_path)}): `hairc snapshot FILE` writes one"
    except (OSError, ValueError) as exc:
        return f"the snapshot cannot be read ({exc}): `hairc snapshot FILE` writes it again"
    try:
        style = ir.from_json(text, ir_path)
    except ir.IRError as exc:
        return (
            f"the stored IR cannot be read ({exc.diagnostic.message}): `hairc snapshot FILE` "
            "writes it again"
        )
    if not isinstance(stats, dict) or stats.get("version") != STATS_VERSION:
        return "the stored statistics are of another version: `hairc snapshot FILE` rewrites them"
    return style, stats


def _ir_changes(old_style, old_root: str, loaded) -> list[str]:
    from .irdiff import Side, diff_styles, group

    changes = diff_styles(Side(old_style, old_root), Side(loaded.style, loaded.root))
    return [f"IR: {line}" for line in group(changes)]


def _grow(style):
    from .diff import render_preview

    return render_preview(style, SNAPSHOT_HAIRS, THUMBNAIL)


def statistics(groom) -> dict:
    """The groom's strand statistics: counts, length quantiles (metres) and curliness quantiles,
    rounded to 6 decimals (1 um: the strands are float32)."""
    import numpy as np

    from ..runtime.metrics import curliness

    strands = groom.strands
    pts = np.asarray(strands.points, dtype=np.float64)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    offsets = np.asarray(strands.offsets)
    # the segments between a strand's last point and the next one's root are not strands'
    within = np.ones(len(seg), dtype=bool)
    within[offsets[1:-1] - 1] = False
    csum = np.concatenate([[0.0], np.cumsum(np.where(within, seg, 0.0))])
    lengths = csum[offsets[1:] - 1] - csum[offsets[:-1]]
    curl = curliness(strands)
    curl = curl[np.isfinite(curl)]

    def q(values, qs) -> dict[str, float | None]:
        if values.size == 0:
            return {f"p{p}": None for p in qs}
        return {f"p{p}": round(float(np.percentile(values, p)), 6) for p in qs}

    return {
        "strands": strands.count,
        "vertices": int(offsets[-1]),
        "length": q(lengths, QUANTILES),
        "curliness": q(curl, CURL_QUANTILES),
    }


def compare_stats(old: dict, new: dict, tolerance: float) -> list[str]:
    """What moved beyond the tolerance, one line each (empty: nothing did)."""
    from ..ir.units import LENGTH
    from .irdiff import quantity

    out = []
    for key in ("strands", "vertices"):
        a, b = old.get(key), new.get(key)
        if key == "strands" and a != b:
            out.append(f"statistics: strands {a} -> {b}")
        elif key == "vertices" and not _close(a, b, tolerance, 0):
            out.append(f"statistics: vertices {a} -> {b}{_percent(a, b)}")
    for key, floor, dim in (("length", LENGTH_FLOOR, LENGTH), ("curliness", CURL_FLOOR, None)):
        a_q, b_q = old.get(key) or {}, new.get(key) or {}
        moved = []
        for name in sorted(set(a_q) | set(b_q), key=lambda n: int(n[1:])):
            a, b = a_q.get(name), b_q.get(name)
            if not _close(a, b, tolerance, floor):
                ta = "none" if a is None else quantity(float(a), dim, b)
                tb = "none" if b is None else quantity(float(b), dim, a)
                moved.append(f"{name} {ta} -> {tb}{_percent(a, b)}")
        if moved:
            out.append(f"statistics: {key} {'; '.join(moved)}")
    return out


def _close(a, b, tolerance: float, floor: float) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=tolerance, abs_tol=floor)


def _percent(a, b) -> str:
    if not a or b is None:
        return ""
    return f" ({100.0 * (b - a) / abs(a):+.1f}%)"
