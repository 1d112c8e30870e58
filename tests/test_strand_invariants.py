"""What every groom hairc writes holds, whatever the fields and the head: finite points, no
zero-length segment, every strand at least one segment (issue 9), checked as properties over
random fields, steps and heads."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hairc import ir
from hairc.compiler.pipeline import compile_target
from hairc.runtime.pipeline import grow
from kinds import example_primitive

ZERO = 1e-8  # metres: a segment this short is a zero-length one (the tracer's floor is 1e-7)


def _base() -> ir.Style:
    style = compile_target("stdlib:bob", settings=["hairs=60"]).style
    assert style is not None
    return style


BASE = _base()


def _transform(rng: np.random.Generator, scale: float = 1.0) -> tuple[float, ...]:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0, 2 * math.pi)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    m = np.eye(4)
    m[:3, :3] = r * scale
    m[:3, 3] = rng.uniform(-0.05, 0.05, 3)
    return tuple(float(v) for v in m.reshape(16))


def _strand_faults(strands) -> tuple[int, int, int]:
    """(non-finite coordinates, segments shorter than the tracer's minimum, strands of one
    vertex)."""
    p = strands.points.astype(np.float64)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    inside = np.ones(len(seg), dtype=bool)
    inside[strands.offsets[1:-1] - 1] = False  # no segment between two strands
    short = int(np.sum(seg[inside] < ZERO))
    return int(np.sum(~np.isfinite(p))), short, int(np.sum(np.diff(strands.offsets) < 2))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31),
    adaptive=st.booleans(),
    pliability=st.floats(0.0, 1.0),
    curl=st.booleans(),
    head_scale=st.floats(0.8, 1.3),
)
def test_grown_strands_are_finite_and_have_no_zero_length_segment(
    seed, adaptive, pliability, curl, head_scale
):
    """GIVEN random primitives of every kind (strengths -5..5, some pressing hair onto the
    head, placed about it), fixed or adaptive steps, a head rotated, scaled and moved, with and
    without curl WHEN grown THEN every point is finite, no segment is shorter than the tracer's
    minimum, and every strand has a segment."""
    rng = np.random.default_rng(seed)
    names = [r.name for r in BASE.regions]
    prims = []
    for i in range(int(rng.integers(1, 6))):
        cls = list(ir.PRIMITIVES)[int(rng.integers(len(ir.PRIMITIVES)))]
        prims.append(
            example_primitive(
                cls, rng, size=0.05, name=f"p{i}", strength=float(rng.uniform(-5, 5)),
                transform=_transform(rng), domain=tuple(names),
            )
        )  # fmt: skip
    step = (
        ir.AdaptiveStep(tolerance=0.05, min_size=2.5e-4, max_size=4e-3)
        if adaptive
        else ir.FixedStep(size=1e-3)
    )
    style = dataclasses.replace(
        BASE,
        seed=seed,
        primitives=tuple(prims),
        step=step,
        pliability=pliability,
        head=ir.BuiltinHead(transform=_transform(rng, head_scale)),
        curl=BASE.curl if curl else None,
    )
    strands = grow(style).strands
    assert strands.count > 0
    assert _strand_faults(strands) == (0, 0, 0)


def test_hair_pulled_into_the_head_ends_instead_of_piling_up():
    """GIVEN a strong point charge at the head's centre that pulls every strand into the head,
    with adaptive steps WHEN grown THEN the strands that cannot move on end where they are
    pressed: no zero-length segment, no one-vertex strand, nothing non-finite."""
    pull = ir.PointCharge(
        name="in", strength=-3.0, falloff=ir.ConstantFalloff(), transform=ir.IDENTITY,
        domain=tuple(r.name for r in BASE.regions),
    )  # fmt: skip
    style = dataclasses.replace(
        BASE,
        hairs=2000,
        primitives=(pull,),
        curl=None,
        cluster=None,
        step=ir.AdaptiveStep(tolerance=math.radians(5), min_size=2.5e-4, max_size=4e-3),
    )
    strands = grow(style).strands
    assert strands.count > 1000
    assert _strand_faults(strands) == (0, 0, 0)
