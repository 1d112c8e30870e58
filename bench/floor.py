"""What bounds a style's build: the style against its floor twin, as processes.

    .venv/bin/python bench/floor.py [--hairs 50000] [--rounds 2] [--pause 0] [STYLE ...]

A style's floor twin is the style itself (its hairs, regions, lengths, step, sweeps, curl,
clustering and output) with no field primitive and no collision: every strand grows straight
along its root normal, so the tracer's loop runs with nothing to evaluate and nothing to push
out of the head. With a fixed step it has the style's own number of points (each strand
takes ceil(length / step) steps whatever the field does), so it pays everything the style
pays except its field and its collision with the head (the depth map, the pushes while
tracing and the push of the curled strands out of the head after the offsets): starting the
process, compiling, the head, the scalp's roots, the lengths, the tracer's loop itself, the
offsets and clustering, and writing the file. For each round and style it runs, one after the
other,

    hairc build stdlib:STYLE --hairs 50000 -o OUT.hair       # the style
    hairc build TWIN.ir.json -o OUT.hair                     # its floor twin
    hairc build stdlib:STYLE --hairs 1 -o OUT.hair           # the process's fixed costs

and prints a Markdown table of the faster run of each (the rounds alternate, as this
machine's speed drifts from one minute to the next), the points of each, and what the field
and the collision cost (the style less its twin). Where the twin itself takes longer than
the style's target (bench/styles.py: 2 s, 3 s for the rollers), no field model, however
cheap, brings the style to its target: only fewer points (a longer step, shorter or fewer
hairs) or a cheaper pipeline would.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

from styles import PAUSE_HELP, TARGET_S, _process  # one `hairc build` process, timed


def floor_twin(style: str, hairs: int) -> str:
    """The floor twin of stdlib:STYLE at `hairs` hairs, as canonical IR JSON."""
    from hairc.compiler.pipeline import compile_target
    from hairc.ir.codec import to_json

    compiled = compile_target(f"stdlib:{style}", settings=[f"hairs={hairs}"]).style
    assert compiled is not None, style
    twin = dataclasses.replace(
        compiled,
        name=f"{compiled.name}_floor",
        primitives=(),
        collision=dataclasses.replace(compiled.collision, enabled=False),
    )
    return to_json(twin)


def _points(path: Path) -> int:
    """The number of points of a cyHair file (its header)."""
    import struct

    with open(path, "rb") as f:
        header = f.read(12)
    return struct.unpack("<4sII", header)[2]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("styles", nargs="*")
    parser.add_argument("--hairs", type=int, default=50_000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--pause", type=float, default=0.0, help=PAUSE_HELP)
    opts = parser.parse_intermixed_args(argv)
    from hairc.compiler.resolve import stdlib_names

    styles = opts.styles or stdlib_names()
    print(f"# each a whole `hairc build` process, the faster of {opts.rounds} alternating runs, "
          f"{opts.hairs} hairs, {opts.pause:g} s pause before each")  # fmt: skip
    print(
        "| style | points | style's process | floor twin's points | floor twin's process | "
        "field + collision | fixed costs (1 hair) | target | the twin within it |"
    )
    print("|---" * 9 + "|")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "x.hair"
        _process(styles[0], 1000, out)  # warm the kernel cache and the file system
        for style in styles:
            twin = Path(tmp) / f"{style}_floor.ir.json"
            twin.write_text(floor_twin(style, opts.hairs), encoding="utf-8")
            runs: dict[str, list[float]] = {"style": [], "twin": [], "fixed": []}
            points = {}
            for _ in range(opts.rounds):
                runs["style"].append(_process(style, opts.hairs, out, pause=opts.pause)[0])
                points["style"] = _points(out)
                runs["twin"].append(_process(style, 0, out, pause=opts.pause, file=twin)[0])
                points["twin"] = _points(out)
                runs["fixed"].append(_process(style, 1, out, pause=opts.pause)[0])
            best = {k: min(v) for k, v in runs.items()}
            target = TARGET_S.get(style, 2.0)
            print(f"| {style} | {points['style'] / 1e6:.2f} M | {best['style']:.2f} s "
                  f"| {points['twin'] / 1e6:.2f} M | {best['twin']:.2f} s "
                  f"| {best['style'] - best['twin']:.2f} s | {best['fixed']:.2f} s "
                  f"| {target:g} s | {'yes' if best['twin'] <= target else 'no'} |",
                  flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
