"""Before and after, as a user runs it: every stdlib style's `hairc build` process with two
versions of hairc, taken alternately (this machine's speed drifts by up to 2x from one hour,
or one process, to the next: only runs minutes apart compare).

    git worktree add /tmp/before REV                        # the code to compare against
    .venv/bin/python bench/compare.py /tmp/before [--rounds 2] [--hairs 50000] [--pause 3]
                                      [--render] [STYLE ...]

For each round and each style it runs

    hairc build stdlib:STYLE --hairs 50000 -o OUT.hair

once with the worktree's `src` first on PYTHONPATH ("before") and once with this checkout's
("after"), each a fresh process (os.wait4: its own wall time and peak RSS), and checks that
the two wrote the same bytes. One warm-up build of each version first (a worktree has kernels
of its own to compile: the cache keys them on their files' paths). Prints a Markdown table: the
runs of each version, the faster run of each, and the change; a last row sums the faster runs.
A run that compiled a kernel anew (far slower than the other) shows in the runs column.
With `--render` each run is `hairc render stdlib:STYLE --hairs 50000 -o OUT.png` instead
(the build, the style's picture and the PNG): the renderer's changes as a user meets them.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
import tempfile
from pathlib import Path

from styles import PAUSE_HELP, _process  # one `hairc build` process, timed (bench/styles.py)

HERE = Path(__file__).resolve().parents[1] / "src"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="a checkout (git worktree) of the old code")
    parser.add_argument("styles", nargs="*")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--hairs", type=int, default=50_000)
    parser.add_argument("--pause", type=float, default=0.0, help=PAUSE_HELP)
    parser.add_argument("--render", action="store_true", help="time `hairc render` instead")
    opts = parser.parse_intermixed_args(argv)
    verb, suffix = ("render", ".png") if opts.render else ("build", ".hair")
    before = (opts.before / "src").resolve()
    if not (before / "hairc" / "__init__.py").is_file():
        parser.error(f"{opts.before} holds no src/hairc")
    from hairc.compiler.resolve import stdlib_names

    styles = opts.styles or stdlib_names()
    versions = {"before": before, "after": HERE}
    runs: dict[tuple[str, str], list[tuple[float, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        outs = {name: Path(tmp) / f"{name}{suffix}" for name in versions}
        for name, src in versions.items():  # warm each version's kernels
            _process(styles[0], 1000, outs[name], src, verb=verb)
        for _ in range(opts.rounds):
            for style in styles:
                for name, src in versions.items():
                    runs.setdefault((style, name), []).append(
                        _process(style, opts.hairs, outs[name], src, opts.pause, verb=verb)
                    )
                if not filecmp.cmp(outs["before"], outs["after"], shallow=False):
                    print(f"note: {style}: the two versions wrote different files")
    print(f"# hairc {verb} stdlib:STYLE --hairs {opts.hairs}, whole process, {opts.rounds} "
          f"rounds alternating, {opts.pause:g} s pause before each; "
          f"before: {opts.before}")  # fmt: skip
    print("| style | before, runs | after, runs | before, faster | after, faster | change "
          "| peak RSS before / after |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    total = {"before": 0.0, "after": 0.0}
    for style in styles:
        best = {name: min(w for w, _ in runs[(style, name)]) for name in versions}
        rss = {name: max(r for _, r in runs[(style, name)]) for name in versions}
        for name in versions:
            total[name] += best[name]
        cells = [" / ".join(f"{w:.2f}" for w, _ in runs[(style, name)]) for name in versions]
        print(f"| {style} | {cells[0]} s | {cells[1]} s | {best['before']:.2f} s | "
              f"{best['after']:.2f} s | {100 * (best['after'] / best['before'] - 1):+.0f} % | "
              f"{rss['before']:.0f} / {rss['after']:.0f} MiB |")  # fmt: skip
    print(f"| sum | | | {total['before']:.1f} s | {total['after']:.1f} s | "
          f"{100 * (total['after'] / total['before'] - 1):+.0f} % | |")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
