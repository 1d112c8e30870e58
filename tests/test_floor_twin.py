"""bench/floor.py's floor twin: the style less its field and its collision, nothing else, so
that what it costs is what the style pays for everything but those two."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import floor  # noqa: E402
from hairc.compiler.pipeline import compile_target  # noqa: E402
from hairc.ir.codec import from_json, to_json  # noqa: E402
from hairc.runtime.head import load_head  # noqa: E402
from hairc.runtime.pipeline import grow  # noqa: E402
from hairc.runtime.scalp import sample_roots, scalp_frame  # noqa: E402
from hairc.runtime.shearing import strand_lengths  # noqa: E402
from hairc.runtime.streams import stage  # noqa: E402


def test_the_floor_twin_is_the_style_without_its_field_and_collision():
    """GIVEN stdlib:default at 300 hairs WHEN its floor twin is made and read back THEN it
    has no primitive and collision off, and every other setting as the style's; grown, it
    has the style's roots and lengths, and each strand the ceil(length / step) steps a fixed
    step takes (the style's own strands at most as many: a collision may end one early)."""
    style = compile_target("stdlib:default", settings=["hairs=300"]).style
    twin = from_json(to_json(floor.floor_twin(style)))
    assert style.primitives and twin.primitives == ()
    assert style.collision.enabled and not twin.collision.enabled
    restored = dataclasses.replace(
        twin, name=style.name, primitives=style.primitives, collision=style.collision
    )
    assert restored == style

    ours, theirs = grow(twin), grow(style)
    roots = ours.strands.points[ours.strands.offsets[:-1]]
    np.testing.assert_array_equal(roots, theirs.strands.points[theirs.strands.offsets[:-1]])
    # the lengths the pipeline cuts (its scalp and shearing stages, as `grow` runs them)
    head = load_head(style.head)
    frame = scalp_frame(head)
    rng = np.random.default_rng(stage(style.seed, "roots"))
    lengths = strand_lengths(
        sample_roots(head, frame, style.regions, style.hairs, rng), style.regions, style.length,
        frame,
    )  # fmt: skip
    assert lengths.shape == (300,) and np.all(lengths > 0.0)
    steps = np.array([max(math.ceil(x / style.step.size - 1e-9), 1) for x in lengths])
    np.testing.assert_array_equal(np.diff(ours.strands.offsets), steps + 1)
    assert np.all(np.diff(theirs.strands.offsets) <= steps + 1)
