"""The dataset folder of `hairc batch SPEC -o DIR`:

    DIR/batch.json        the spec's record: what defines the items, the base styles' files
                          and their sha256 (a rerun compares it: E0805 unless --force)
    DIR/manifest.jsonl    one JSON row per item, in index order (written atomically when a
                          run ends, or is interrupted)
    DIR/.journal.jsonl    the rows of the run in progress, appended and flushed as each item
                          ends: what a killed run leaves for the next to resume from
    DIR/README.md         the dataset card
    DIR/<output>/NNNNNN.* the items' files (usc/000042.data, render-front/000042.png, ...)

A rerun keeps an item whose row is for the same item (its key) and whose files are all there
with the sha256 its row records, or whose style itself failed; it does every other item
again. Rows are read by their offsets in the files, one at a time, so the client's memory does
not grow with the rows' contents."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

from .. import __version__, codes
from ..errors import HaircRuntimeError
from ..files import write_atomic
from .item import STYLE, sha256_file
from .spec import BatchSpec, Item

RECORD, MANIFEST, JOURNAL, CARD = "batch.json", "manifest.jsonl", ".journal.jsonl", "README.md"


class FolderError(HaircRuntimeError):
    """DIR holds another dataset, or files that are not one (exit 2 unless --force)."""

    code = codes.BATCH_FOLDER


def _dump(row: dict[str, Any]) -> str:
    return json.dumps(row, sort_keys=True, separators=(",", ":"), allow_nan=False)


class Folder:
    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)
        self._journal: TextIO | None = None
        self._lock: int | None = None

    # ---------------------------------------------------------------- the spec's record
    def prepare(self, spec: BatchSpec, inputs: dict[str, str], force: bool) -> bool:
        """Check that DIR is new, empty, or this spec's dataset (FolderError otherwise,
        unless `force`), and write the spec's record. True when the rows there are stale
        whatever their keys say: the base styles' files changed (forced)."""
        record = self.root / RECORD
        stale = False
        if record.is_file():
            try:
                old = json.loads(record.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = {}
            changed = [
                what
                for what, same in (
                    ("the spec", old.get("identity") == spec.identity()),
                    ("its base styles' files", old.get("inputs") == inputs),
                )
                if not same
            ]
            stale = old.get("inputs") != inputs
            if changed and not force:
                raise FolderError(
                    f"{self.root} holds a dataset made from another spec: "
                    f"{' and '.join(changed)} changed since",
                    hint="use another folder, or --force to rebuild the items that differ",
                )
        elif self.root.is_dir() and any(self.root.iterdir()) and not force:
            raise FolderError(
                f"{self.root} is not empty and holds no hairc dataset (no {RECORD})",
                hint="name a new or empty folder, or --force to write into this one",
            )
        self.root.mkdir(parents=True, exist_ok=True)
        self.lock()
        write_atomic(record, json.dumps(self.record(spec, inputs), indent=2, sort_keys=True))
        return stale

    def lock(self) -> None:
        """Hold DIR for this run (an advisory lock on the folder itself, released when the
        run ends or its process dies): a second `hairc batch` into DIR would remove the
        first one's temporary files and interleave its rows (FolderError)."""
        try:
            import fcntl
        except ImportError:  # no advisory locks here: the user keeps one run a folder
            return
        fd = os.open(self.root, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise FolderError(
                f"{self.root} is being built by another hairc batch right now",
                hint="wait for it to end (or stop it); a rerun then resumes where it left off",
            ) from None
        self._lock = fd

    def unlock(self) -> None:
        if self._lock is not None:
            os.close(self._lock)  # closing the descriptor releases the lock
            self._lock = None

    @staticmethod
    def record(spec: BatchSpec, inputs: dict[str, str]) -> dict[str, Any]:
        return {
            "hairc": __version__,
            "identity": spec.identity(),
            "spec": spec.canonical(),
            "spec_file": spec.file,
            "count": spec.count,
            "inputs": inputs,
        }

    def make_folders(self, item: Item) -> None:
        for rel in item.outputs().values():
            (self.root / rel).parent.mkdir(parents=True, exist_ok=True)

    def clean_temporaries(self) -> int:
        """Remove the temporary files of writes that never finished (a killed worker's
        `.NAME.*` beside its target, `files.atomic_path`); their targets were never
        replaced. Returns how many."""
        removed = 0
        for sub in self.root.iterdir() if self.root.is_dir() else ():
            if not sub.is_dir() or sub.name.startswith("."):
                continue
            for f in sub.iterdir():
                if f.name.startswith(".") and f.is_file():
                    f.unlink(missing_ok=True)
                    removed += 1
        return removed

    # ---------------------------------------------------------------- rows
    def _lines(self, name: str) -> Iterator[tuple[int, int, int]]:
        """(index, offset, length) of every whole, valid row of DIR/name (a torn last line,
        as a killed run leaves, is skipped)."""
        path = self.root / name
        if not path.is_file():
            return
        with open(path, "rb") as f:
            offset = 0
            for line in f:
                length = len(line)
                if line.endswith(b"\n"):
                    try:
                        index = int(json.loads(line)["index"])
                    except (ValueError, KeyError, TypeError):
                        index = -1
                    if index >= 0:
                        yield index, offset, length
                offset += length

    def rows(self) -> dict[int, tuple[str, int, int]]:
        """Each item's latest row as (file, offset, length): the manifest's, then the
        journal's over them."""
        found: dict[int, tuple[str, int, int]] = {}
        for name in (MANIFEST, JOURNAL):
            for index, offset, length in self._lines(name):
                found[index] = (name, offset, length)
        return found

    def read(self, ref: tuple[str, int, int]) -> dict[str, Any]:
        name, offset, length = ref
        with open(self.root / name, "rb") as f:
            f.seek(offset)
            return json.loads(f.read(length))

    def reusable(self, row: dict[str, Any], item: Item) -> bool:
        """A row a rerun keeps: the same item, and done with every file there with its
        recorded size and sha256, or failed by its style itself."""
        if row.get("key") != item.key:
            return False
        if row.get("status") == "failed":
            return (row.get("error") or {}).get("kind") == STYLE
        if row.get("status") != "done" or set(row.get("outputs", {})) != set(item.outputs()):
            return False
        for out in row["outputs"].values():
            path = self.root / out["path"]
            try:
                if path.stat().st_size != out["bytes"] or sha256_file(path) != out["sha256"]:
                    return False
            except OSError:
                return False
        return True

    def append(self, row: dict[str, Any]) -> None:
        """Add a row to the journal, flushed to disk before the next item's row."""
        if self._journal is None:
            self._journal = open(self.root / JOURNAL, "a", encoding="utf-8")  # noqa: SIM115
        self._journal.write(_dump(row) + "\n")
        self._journal.flush()
        os.fsync(self._journal.fileno())

    def compact(self, count: int) -> dict[str, Any]:
        """Write DIR/manifest.jsonl atomically: the latest row of each item below `count`, in
        index order; then drop the journal. Returns the dataset's summary for the card."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None
        refs = self.rows()
        summary = Summary()

        def chunks() -> Iterator[bytes]:
            for index in sorted(i for i in refs if i < count):
                row = self.read(refs[index])
                summary.add(row)
                yield (_dump(row) + "\n").encode()

        write_atomic(self.root / MANIFEST, chunks())
        (self.root / JOURNAL).unlink(missing_ok=True)
        return summary.as_dict(count)


class Summary:
    """What the card says of the rows, gathered as they stream past (bounded memory)."""

    def __init__(self) -> None:
        self.done = self.failed = self.strands = 0
        self.codes: dict[str, int] = {}
        self.median_lengths: list[float] = []  # one float per item: bounded by the count
        self.seconds = 0.0

    def add(self, row: dict[str, Any]) -> None:
        if row.get("status") == "done":
            self.done += 1
            stats = row.get("stats") or {}
            self.strands += int(stats.get("strands", 0))
            if stats.get("length_m"):
                self.median_lengths.append(float(stats["length_m"]["p50"]))
            self.seconds += float(row.get("timings", {}).get("total", 0.0))
        else:
            self.failed += 1
            code = (row.get("error") or {}).get("code") or "internal"
            self.codes[code] = self.codes.get(code, 0) + 1

    def as_dict(self, count: int) -> dict[str, Any]:
        lengths = sorted(self.median_lengths)
        return {
            "count": count,
            "done": self.done,
            "failed": self.failed,
            "missing": count - self.done - self.failed,
            "strands": self.strands,
            "failed_codes": dict(sorted(self.codes.items())),
            "median_length_m": (
                [lengths[0], lengths[len(lengths) // 2], lengths[-1]] if lengths else None
            ),
            "item_seconds": self.seconds,
        }


# ---------------------------------------------------------------- the dataset card
def write_card(folder: Path, spec: BatchSpec, summary: dict[str, Any]) -> None:
    """DIR/README.md: what the dataset is, how it was made, its distributions and files."""
    item = spec.item(0) if spec.count else None
    lines = [
        f"# A hairc dataset: {summary['count']} hairstyles",
        "",
        f"Made by hairc {__version__} with `hairc batch {Path(spec.file).name} -o "
        f"{folder.name}` from the spec below. Each item is a style drawn from the spec and "
        "grown by hairc (Yu 2001, *Modeling Realistic Virtual Hairstyles*); "
        "`manifest.jsonl` has one row per item.",
        "",
        f"- items: {summary['count']} ({summary['done']} built, {summary['failed']} failed, "
        f"{summary['missing']} missing)",
        f"- strands in all: {summary['strands']:,}",
        f"- base seed: {spec.seed}; item k's style seed and each drawn value come from their "
        "own streams seeded by (base seed, k, the setting's path)",
    ]
    if summary["median_length_m"]:
        lo, mid, hi = (x * 100 for x in summary["median_length_m"])
        lines.append(
            f"- an item's median strand length: {lo:.1f} to {hi:.1f} cm (median {mid:.1f} cm)"
        )
    if summary["failed_codes"]:
        shown = ", ".join(f"{c} x{n}" for c, n in summary["failed_codes"].items())
        lines.append(f"- failures by code (`hairc explain CODE`): {shown}")
    lines += ["", "## Base styles", ""]
    lines += [f"- `{s}`" for s in spec.styles]
    lines += ["", "## Settings", "", "| setting | value |", "| --- | --- |"]
    lines += [f"| `{s.path}` | `{s.value}` (every item) |" for s in spec.settings]
    lines += [f"| `{d.path}` | `{d.describe()}` (drawn) |" for d in spec.draws]
    if not spec.settings and not spec.draws:
        lines.append("| (none) | the base styles as written |")
    lines += ["", "## Files", "", "| output | path | what |", "| --- | --- | --- |"]
    what = {"usc": "USC-HairSalon .data strands", "npz": "numpy arrays (points, offsets, ...)"}
    for name, rel in (item.outputs() if item else {}).items():
        pattern = rel.replace("000000", "NNNNNN")
        text = what.get(name, "a picture" if "render" in name or name == "thumbnail" else name)
        lines.append(f"| `{name}` | `{pattern}` | {text} |")
    lines += [
        "",
        "## The manifest",
        "",
        "`manifest.jsonl`, one JSON object a line: `index`, `status` (done or failed), `seed` "
        "(the style's), `style`, `values` (every drawn value as the language writes it), "
        "`numbers` (the same as numbers, in the unit written), `ir_hash`, `stats` (strands, "
        "vertices, `length_m` quantiles, `curliness` p50 and p90 over up to 128 strands), "
        "`timings` (seconds per stage), `outputs` (path, sha256 and bytes of each file), "
        "`error` (code, kind and the diagnostic of a failed item), `key`, `host`.",
        "",
        "`hairc batch SPEC -o DIR --item K --print` prints the `hairc build` command that "
        "writes item K's files byte for byte.",
        "",
        "## The spec",
        "",
        "```",
        spec.text.rstrip("\n"),
        "```",
        "",
    ]
    write_atomic(folder / CARD, "\n".join(lines))
