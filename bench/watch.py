"""`hairc watch` from a save to the new picture, at preview settings (issue 13: under 1 s).

    .venv/bin/python bench/watch.py [--repeats 5] [--style stdlib:default] [--set PATH=VALUE]

Copies the style's script into a temporary folder, runs `hairc watch style.hair --preview -o
preview.png` on it (3,000 hairs, 512x512), waits for the first picture, then edits the script as
an author would, one setting at a time, each kind `--repeats` times, the kinds in turn: a render
setting (the hair colour), a curl setting (the curl's magnitude) and a field setting (the
gravity's strength), a new value each time (so that no edit finds its groom in the stage cache
already). It times each
from the moment the file is written to the moment the new picture has replaced the old one (its
inode changes: the picture is written atomically), and prints those times and the watcher's
own breakdown of the last edit of each kind (compile, the stages that ran, render, write)."""

from __future__ import annotations

import argparse
import os
import queue
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

EDITS = [  # (what, the text in the script, the text of the i-th edit: a new value each time)
    ("render setting: hair_colour", "hair_colour = #3b2417",
     lambda i: f"hair_colour = #3b24{0x18 + i:02x}"),
    ("curl setting: magnitude", "curl = uniplanar(magnitude: 3mm",
     lambda i: f"curl = uniplanar(magnitude: {3 + 0.1 * (i + 1):.1f}mm"),
    ("field setting: gravity strength", "direction: (0, -1, 0), strength: 0.6",
     lambda i: f"direction: (0, -1, 0), strength: {0.6 + 0.01 * (i + 1):.2f}"),
]  # fmt: skip


def _source(style: str) -> str:
    sys.path.insert(0, str(REPO / "src"))
    from hairc.compiler.resolve import stdlib_text

    text = stdlib_text(style.removeprefix("stdlib:")) if style.startswith("stdlib:") else None
    return text if text is not None else Path(style).read_text()


def _picture(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--style", default="stdlib:default")
    ap.add_argument("--set", dest="settings", action="append", default=[], metavar="PATH=VALUE",
                    help="passed to hairc watch, e.g. --set render.shadows=false")  # fmt: skip
    args = ap.parse_args()

    folder = Path(tempfile.mkdtemp(prefix="hairc-bench-watch-"))
    script, picture = folder / "style.hair", folder / "preview.png"
    text = _source(args.style)
    for _, old, _ in EDITS:
        assert old in text, f"{args.style} has no {old!r}"
    script.write_text(text)
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    command = ["watch", "style.hair", "--preview", "-o", "preview.png"]
    command += [x for s in args.settings for x in ("--set", s)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "hairc.cli", *command],
        cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    lines: queue.Queue[str] = queue.Queue()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line.rstrip("\n"))

    threading.Thread(target=read, daemon=True).start()

    def next_build(timeout: float) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = lines.get(timeout=0.05)
            except queue.Empty:
                continue
            if "hairs in" in line:
                return line
            if "error" in line:
                raise SystemExit(f"the watch reported: {line}")
        raise SystemExit("no picture in time")

    try:
        first = next_build(300)
        while "watching" not in lines.get(timeout=30):
            pass
        time.sleep(0.5)
        shown = " ".join(f"--set {x}" for x in args.settings)
        print(f"# hairc watch {args.style} --preview {shown} (3,000 hairs, 512x512); "
              f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")  # fmt: skip
        print(f"first picture: {first}\n")
        print(f"| edit | save to new picture, s (min / median / max of {args.repeats}) "
              "| the watch's breakdown of the last, s |")  # fmt: skip
        print("| --- | --- | --- |")
        times: dict[str, list[float]] = {what: [] for what, _, _ in EDITS}
        last: dict[str, str] = {}
        current = {what: old for what, old, _ in EDITS}
        for i in range(args.repeats):  # the kinds in turn, so that the machine's noise is shared
            for what, _, new in EDITS:
                before = _picture(picture)
                text = text.replace(current[what], new(i))
                current[what] = new(i)
                t0 = time.perf_counter()
                script.write_text(text)
                while _picture(picture) == before:
                    if time.perf_counter() - t0 > 60:
                        raise SystemExit("no new picture within 60 s")
                    time.sleep(0.002)
                times[what].append(time.perf_counter() - t0)
                last[what] = next_build(30)
                time.sleep(0.3)
        for what, _, _ in EDITS:
            found = re.search(r"in [\d.]+ s \((.*)\); ran: (.*)", last[what])
            detail = f"{found.group(1)}; ran: {found.group(2)}" if found else last[what]
            t = times[what]
            print(f"| {what} | {min(t):.2f} / {statistics.median(t):.2f} / {max(t):.2f} "
                  f"| {detail} |")  # fmt: skip
    finally:
        proc.terminate()
        proc.wait(timeout=20)


if __name__ == "__main__":
    main()
