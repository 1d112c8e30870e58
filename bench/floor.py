"""What bounds a style's build: the style against its floor twin, as processes.

    .venv/bin/python bench/floor.py [--hairs 50000] [--rounds 2] [--pause 0] [--split]
                                    [STYLE ...]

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
and the collision cost (the style less its twin). `--split` adds two more twins to each
round, the style with its field and no collision and the style with its collision and no
field, and what each costs over the floor twin (the two need not add up to the style's: a
strand the field lays onto the head is pushed and slid at every step, a straight one
seldom). Where the twin itself takes longer than the style's target (bench/styles.py: 2 s,
3 s for the rollers), no field model, however cheap, brings the style to its target: only
fewer points (a longer step, shorter or fewer hairs) or a cheaper pipeline would.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

from hairc import ir
from styles import PAUSE_HELP, TARGET_S, _process  # one `hairc build` process, timed


def floor_twin(style: ir.Style, field: bool = False, collision: bool = False) -> ir.Style:
    """The floor twin of a compiled style; with `field` it keeps the style's field (the twin
    with the field alone), with `collision` the style's collision (the twin with the
    collision alone: straight strands, as the sweep and the root normals have them, pushed out
    of the head)."""
    return dataclasses.replace(
        style,
        name=f"{style.name}_floor",
        primitives=style.primitives if field else (),
        collision=dataclasses.replace(
            style.collision, enabled=style.collision.enabled and collision
        ),
    )


def _points(path: Path) -> int:
    """The number of points of a cyHair file (its header)."""
    from hairc.runtime.formats.cyhair import HEADER

    with open(path, "rb") as f:
        return HEADER.unpack(f.read(HEADER.size))[2]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("styles", nargs="*")
    parser.add_argument("--hairs", type=int, default=50_000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--pause", type=float, default=0.0, help=PAUSE_HELP)
    parser.add_argument(
        "--split", action="store_true", help="also the twins with the field alone and the "
        "collision alone (what each costs over the floor)",
    )  # fmt: skip
    opts = parser.parse_intermixed_args(argv)
    from hairc.compiler.pipeline import compile_target
    from hairc.compiler.resolve import stdlib_names
    from hairc.ir.codec import to_json

    styles = opts.styles or stdlib_names()
    twins = {"twin": (False, False)}
    if opts.split:
        twins |= {"field alone": (True, False), "collision alone": (False, True)}
    print(f"# each a whole `hairc build` process, the faster of {opts.rounds} alternating runs, "
          f"{opts.hairs} hairs, {opts.pause:g} s pause before each")  # fmt: skip
    split = " | field alone | collision alone" if opts.split else ""
    print(
        "| style | points | style's process | floor twin's points | floor twin's process | "
        f"field + collision{split} | fixed costs (1 hair) | target | the twin within it |"
    )
    print("|---" * (9 + 2 * opts.split) + "|")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "x.hair"
        _process(styles[0], 1000, out)  # warm the kernel cache and the file system
        for style in styles:
            compiled = compile_target(f"stdlib:{style}", settings=[f"hairs={opts.hairs}"]).style
            assert compiled is not None, style
            files = {}
            for name, (field, collision) in twins.items():
                files[name] = Path(tmp) / f"{style}_{name.replace(' ', '_')}.ir.json"
                text = to_json(floor_twin(compiled, field, collision))
                files[name].write_text(text, encoding="utf-8")
            runs: dict[str, list[float]] = {}
            points = {}
            for _ in range(opts.rounds):
                runs.setdefault("style", []).append(
                    _process(style, opts.hairs, out, pause=opts.pause)[0]
                )
                points["style"] = _points(out)
                for name, file in files.items():
                    runs.setdefault(name, []).append(
                        _process(style, 0, out, pause=opts.pause, file=file)[0]
                    )
                    points[name] = _points(out)
                runs.setdefault("fixed", []).append(_process(style, 1, out, pause=opts.pause)[0])
            best = {k: min(v) for k, v in runs.items()}
            target = TARGET_S.get(style, 2.0)
            over = "".join(
                f" | {best[name] - best['twin']:.2f} s" for name in twins if name != "twin"
            )
            print(f"| {style} | {points['style'] / 1e6:.2f} M | {best['style']:.2f} s "
                  f"| {points['twin'] / 1e6:.2f} M | {best['twin']:.2f} s "
                  f"| {best['style'] - best['twin']:.2f} s{over} | {best['fixed']:.2f} s "
                  f"| {target:g} s | {'yes' if best['twin'] <= target else 'no'} |",
                  flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
