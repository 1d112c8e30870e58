"""Vector tracing (§3.2), pliability (§3.4) and collision with the spherical depth map."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import pytest

from conftest import PONYTAIL_SIDE, third_party
from hairc import ir
from hairc.runtime.fields import field_at
from hairc.runtime.sweeps import load_sweep_curves, pack_sweep
from hairc.runtime.trace import trace_strands
from kinds import example_primitive

RNG_SEED = 314


STEP_2MM = ir.FixedStep(0.002)
NO_COLLISION = ir.Collision(enabled=False)
STRAIGHT = ir.StraightSweep()
UNIT = ir.ConstantFalloff()


def make_style(
    primitives: list[ir.Primitive] | tuple[()] = (),
    step: ir.Step = STEP_2MM,
    pliability: float = 1.0,
    regions: tuple[str, ...] = ("all",),
    max_steps: int = 100_000,
    collision: ir.Collision = NO_COLLISION,
    sweep: ir.Sweep = STRAIGHT,
) -> ir.Style:
    """A complete ir.Style for tracing tests (the render settings are placeholders)."""
    camera = ir.Camera(eye=(0, 0, 1), target=(0, 0, 0), up=(0, 1, 0), fov=0.6, preset="front")
    render = ir.Render(
        width=16, height=16, supersample=1, camera=camera, lights=(), ambient=0.2,
        background=(0, 0, 0), transparent=False, hair_colour=(0.3, 0.2, 0.1),
        hair_colour_variation=0.0, root_width=1e-4, tip_width=2e-5, specular=0.2,
        shininess=20.0, head_colour=(0.8, 0.7, 0.6), scalp_colour=(0.8, 0.7, 0.6),
        shadows=False, shadow_resolution=64,
        coverage_hairs=0, tinted_specular=0.0, tinted_shift=0.0,
    )  # fmt: skip
    return ir.Style(
        name="test", source="test", seed=0, hairs=1, head=ir.BuiltinHead(),
        regions=tuple(ir.Region(name=n, contour=(), share=None, length=None) for n in regions),
        length=ir.FixedLength(0.1), step=step, max_steps=max_steps,
        primitives=tuple(primitives), pliability=pliability, sweep=sweep, collision=collision,
        curl=None, cluster=None, render=render,
    )  # fmt: skip


def prim(
    kind: str,
    params: dict | None = None,
    strength: float = 1.0,
    falloff: ir.Falloff = UNIT,
    at: tuple[float, float, float] = (0.0, 0.0, 0.0),
    domain: tuple[str, ...] = ("all",),
) -> ir.Primitive:
    tr = list(ir.IDENTITY)
    tr[3], tr[7], tr[11] = at
    return ir.PRIMITIVES[kind](
        name=kind, strength=strength, falloff=falloff, transform=tuple(tr), domain=domain,
        **(params or {}),
    )  # fmt: skip


@dataclass
class SphereDepth:
    """Test double for collision.SphericalDepthMap: a sphere of `radius` about `centre`."""

    centre: np.ndarray
    depth: np.ndarray

    @staticmethod
    def make(radius: float, res: int = 32, centre=(0.0, 0.0, 0.0)) -> SphereDepth:
        return SphereDepth(np.asarray(centre, float), np.full((res, 2 * res), radius, np.float32))


def end_arc(strands) -> np.ndarray:
    return strands.arc_length()[strands.offsets[1:] - 1].astype(np.float64)


def random_roots(n: int, radius: float = 0.1, seed: int = RNG_SEED):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    v[:, 1] = np.abs(v[:, 1])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * radius, v, rng


# ---------------------------------------------------------------- field lines
def test_point_charge_field_lines_are_radial():
    """GIVEN a lone point charge at c, pliability 1 and root normals unrelated to the charge
    WHEN strands are traced
    THEN every vertex stays on the ray from c through the root (field lines are radial) and
    moves outwards by the arc length."""
    c = np.array([0.01, -0.02, 0.03])
    roots, _, rng = random_roots(200)
    normals = rng.normal(size=(200, 3))
    lengths = rng.uniform(0.02, 0.2, 200)
    style = make_style([prim("point_charge", at=tuple(c))])
    res = trace_strands(roots, normals, lengths, np.zeros(200, int), style, np.zeros(3))
    s = res.strands
    ray = (roots - c) / np.linalg.norm(roots - c, axis=1, keepdims=True)
    rel = s.points.astype(np.float64) - c
    owner = np.repeat(np.arange(200), s.counts)
    off_ray = np.linalg.norm(np.cross(rel, ray[owner]), axis=1)
    assert off_ray.max() < 1e-6
    along = np.sum(rel * ray[owner], axis=1) - np.linalg.norm(roots - c, axis=1)[owner]
    np.testing.assert_allclose(along, s.arc_length(), atol=2e-6)


def test_linear_current_field_lines_are_circles_about_it():
    """GIVEN a long linear current on the z axis (twist 0), pliability 1, step h = 0.25 mm
    WHEN strands are traced from roots at distances 3..6 cm for one turn or more
    THEN each strand stays in its plane z = z0 (perpendicular to the axis) and keeps its
    distance to the axis: Euler steps along the circle's tangent give exactly
    r_n^2 = r_0^2 + n h^2, so r grows by under 3% over the turn (the Euler drift)."""
    n = 40
    rng = np.random.default_rng(RNG_SEED)
    r0 = rng.uniform(0.03, 0.06, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    z0 = rng.uniform(-0.1, 0.1, n)
    roots = np.stack([r0 * np.cos(phi), r0 * np.sin(phi), z0], axis=1)
    h = 0.00025
    style = make_style([prim("linear_current", {"length": 1.0, "twist": 0.0})], ir.FixedStep(h))
    lengths = 2 * np.pi * r0 + 0.01
    s = trace_strands(roots, roots, lengths, np.zeros(n, int), style, np.zeros(3)).strands
    owner = np.repeat(np.arange(n), s.counts)
    p = s.points.astype(np.float64)
    assert np.abs(p[:, 2] - z0[owner]).max() < 1e-7
    k = (np.arange(len(p)) - s.offsets[owner]).astype(np.float64)
    last = s.offsets[1:] - 1
    steps = s.counts - 1
    h_last = lengths - (steps - 1) * h  # the shortened last step
    sum_h2 = k * h * h
    sum_h2[last] = (steps - 1) * h * h + h_last**2
    r2 = p[:, 0] ** 2 + p[:, 1] ** 2
    np.testing.assert_allclose(r2, r0[owner] ** 2 + sum_h2, rtol=1e-5)
    assert np.max(np.sqrt(r2) / r0[owner] - 1.0) < 0.03
    turned = np.arctan2(p[s.offsets[1:] - 1, 1], p[s.offsets[1:] - 1, 0]) - phi
    assert np.all(np.abs(np.sin(turned)) < 0.3)  # back near the start after one turn


def test_traced_strands_match_a_numpy_euler_reference_with_locality_and_domains():
    """GIVEN 40 compact-support primitives of mixed kinds in two regions' domains, plus one
    global uniform field, pliability 0.6 and fixed steps
    WHEN strands are traced with the numba kernel (region lists + support grid)
    THEN every vertex equals a plain numpy Euler integration that evaluates every primitive
    whose domain holds the strand's region at every step."""
    rng = np.random.default_rng(RNG_SEED)
    kinds = list(ir.PRIMITIVES)  # every registered kind, with parameters drawn from its specs
    prims = []
    for i in range(40):
        sd = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.005, r1=float(rng.uniform(0.01, 0.04)))
        at = [*ir.IDENTITY]
        at[3], at[7], at[11] = rng.uniform(-0.15, 0.15, 3)
        prims.append(
            example_primitive(kinds[i % len(kinds)], rng, size=0.04, name=f"p{i}",
                              strength=float(rng.uniform(-2, 2)), falloff=sd, transform=tuple(at),
                              domain=(("a",), ("b",), ("a", "b"))[i % 3])
        )  # fmt: skip
    prims.append(prim("uniform_field", {"direction": (0.0, -1.0, 0.0)}, strength=0.5))
    prims[-1] = dataclasses.replace(prims[-1], domain=("a", "b"))
    style = make_style(prims, ir.FixedStep(0.003), pliability=0.6, regions=("a", "b"))
    n = 120
    roots, normals, _ = random_roots(n, radius=0.08)
    lengths = rng.uniform(0.01, 0.15, n)
    regions = rng.integers(0, 2, n)
    s = trace_strands(roots, normals, lengths, regions, style, np.zeros(3)).strands

    h = 0.003
    steps = np.ceil(lengths / h - 1e-9).astype(int)
    p = roots.copy()
    ref = [[r] for r in roots]
    for k in range(steps.max()):
        live = np.nonzero(steps > k)[0]
        f = field_at(prims, p[live], np.zeros(3), regions[live], ("a", "b"))
        d = 0.6 * f + 0.4 * normals[live]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        hk = np.where(k == steps[live] - 1, lengths[live] - (steps[live] - 1) * h, h)
        p[live] += hk[:, None] * d
        for i in live:
            ref[i].append(p[i].copy())
    expect = np.concatenate([np.array(r) for r in ref])
    np.testing.assert_array_equal(s.counts, steps + 1)
    np.testing.assert_allclose(s.points, expect, atol=2e-6)
    assert np.abs(expect - np.repeat(roots, steps + 1, axis=0)).max() > 0.01  # fields acted


# ---------------------------------------------------------------- steps and lengths
def test_arc_length_equals_target_for_fixed_and_adaptive_steps():
    """GIVEN roots with random lengths (including ones shorter than a step) in a curling field
    WHEN traced with fixed steps, with adaptive steps, and with collision against a sphere
    THEN the polyline arc length equals the target to float32 rounding without collision and
    within one step with it."""
    roots, normals, rng = random_roots(300)
    lengths = np.concatenate([rng.uniform(0.0005, 0.3, 297), [0.002, 0.0021, 0.0019]])
    prims = [
        prim("linear_current", {"length": 0.3, "twist": 0.3}, strength=2.0, at=(0, 0.12, 0)),
        prim("uniform_field", {"direction": (0.0, -1.0, 0.0)}, strength=0.5),
    ]
    for step in (ir.FixedStep(0.002), ir.AdaptiveStep(0.05, 0.0005, 0.01)):
        s = trace_strands(
            roots, normals, lengths, np.zeros(300, int), make_style(prims, step), np.zeros(3)
        ).strands
        np.testing.assert_allclose(end_arc(s), lengths, rtol=2e-6, atol=1e-7)
        coll = make_style(prims, step, collision=ir.Collision(True, 32, 0.0005))
        sc = trace_strands(
            roots, normals, lengths, np.zeros(300, int), coll, np.zeros(3),
            depth_map=SphereDepth.make(0.1),
        ).strands  # fmt: skip
        h = step.size if isinstance(step, ir.FixedStep) else step.max_size
        err = np.abs(end_arc(sc) - lengths)
        assert err.max() <= h
        assert np.mean(err <= 2e-6 * lengths + 1e-7) > 0.98  # pushed vertices slide, keeping h


def test_adaptive_steps_are_long_on_straight_parts_and_short_on_curved_ones():
    """GIVEN region "straight" with only a uniform field and region "curly" around a roller of
    radius 2 cm (linear current), adaptive steps with tolerance 0.05 rad in [0.5 mm, 10 mm]
    WHEN 0.2 m strands are traced in both
    THEN straight strands take 20 steps of max_size; curly ones take many more, and no step
    turns the direction by more than the tolerance unless it is at min_size."""
    uniform = prim("uniform_field", {"direction": (0, 0, 1)}, domain=("straight",))
    roller = prim("linear_current", {"length": 1.0, "twist": 0.0}, domain=("curly",))
    style = make_style(
        [uniform, roller], ir.AdaptiveStep(0.05, 0.0005, 0.01), regions=("straight", "curly")
    )
    roots = np.array([[0.02, 0.0, z] for z in np.linspace(-0.05, 0.05, 10)] * 2)
    normals = np.tile([0.0, 1.0, 0.0], (20, 1))
    regions = np.repeat([0, 1], 10)
    s = trace_strands(roots, normals, np.full(20, 0.2), regions, style, np.zeros(3)).strands
    counts = s.counts - 1
    assert np.all(counts[:10] == 20)
    assert np.all(counts[10:] > 150)  # turning 1/(2 cm) per metre at 0.05 rad per step
    for i in range(10, 20):
        seg = np.diff(s.strand(i).astype(np.float64), axis=0)
        size = np.linalg.norm(seg, axis=1)
        u = seg / size[:, None]
        turn = np.arccos(np.clip(np.sum(u[1:] * u[:-1], axis=1), -1, 1))
        assert np.all((turn <= 0.05 * 1.01) | (size[:-1] <= 0.0005 * 1.01))


def test_max_steps_stops_long_strands_and_nonpositive_lengths_are_dropped():
    """GIVEN lengths 0.1, 0 and -1 and 0.004 m, 1 mm steps and max_steps 50
    WHEN traced
    THEN the zero/negative strands are dropped (kept = [0, 3]); the 0.1 m strand stops after
    50 steps (51 points, 5 cm); the short one has 4 steps."""
    roots = np.zeros((4, 3))
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    style = make_style([], ir.FixedStep(0.001), max_steps=50)
    res = trace_strands(
        roots, normals, np.array([0.1, 0.0, -1.0, 0.004]), np.zeros(4, int), style, np.zeros(3),
        root_map=np.arange(8, dtype=float).reshape(4, 2),
    )  # fmt: skip
    np.testing.assert_array_equal(res.kept, [0, 3])
    np.testing.assert_array_equal(res.strands.counts, [51, 5])
    np.testing.assert_allclose(end_arc(res.strands), [0.05, 0.004], rtol=1e-6)
    np.testing.assert_array_equal(res.strands.root_map, [[0, 1], [6, 7]])
    assert res.strands.points.dtype == np.float32 and res.strands.region.dtype == np.int16


# ---------------------------------------------------------------- pliability and locality
def test_pliability_zero_follows_the_straight_sweep_and_blends_in_between():
    """GIVEN a strong curling field
    WHEN traced with pliability 0, and with pliability 0.3
    THEN pliability 0 strands are straight lines root + s * normal; with 0.3 the first segment
    points along normalise(0.3 F + 0.7 n) at the root."""
    roots, normals, rng = random_roots(100)
    lengths = rng.uniform(0.05, 0.2, 100)
    prims = [prim("linear_current", {"length": 0.5, "twist": 0.0}, strength=5.0)]
    s = trace_strands(
        roots, normals, lengths, np.zeros(100, int), make_style(prims, pliability=0.0), np.zeros(3)
    ).strands
    owner = np.repeat(np.arange(100), s.counts)
    straight = roots[owner] + normals[owner] * s.arc_length()[:, None].astype(np.float64)
    np.testing.assert_allclose(s.points, straight, atol=2e-6)
    s3 = trace_strands(
        roots, normals, lengths, np.zeros(100, int), make_style(prims, pliability=0.3), np.zeros(3)
    ).strands
    f = field_at(prims, roots, np.zeros(3))
    d = 0.3 * f + 0.7 * normals
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    first = s3.points[s3.offsets[:-1] + 1].astype(np.float64) - roots
    np.testing.assert_allclose(first / 0.002, d, atol=2e-3)


def test_a_domain_excluding_a_strand_leaves_it_untouched():
    """GIVEN a strong point charge whose domain is region "front" only
    WHEN strands of regions "front" and "back" are traced with pliability 0.5
    THEN "back" strands are byte-identical to strands traced with no primitive at all, while
    "front" strands differ."""
    roots, normals, rng = random_roots(60)
    regions = np.repeat([0, 1], 30)
    lengths = rng.uniform(0.05, 0.15, 60)
    charge = prim("point_charge", strength=3.0, at=(0.0, 0.2, 0.0), domain=("front",))
    with_prim = make_style([charge], pliability=0.5, regions=("front", "back"))
    without = make_style([], pliability=0.5, regions=("front", "back"))
    a = trace_strands(roots, normals, lengths, regions, with_prim, np.zeros(3)).strands
    b = trace_strands(roots, normals, lengths, regions, without, np.zeros(3)).strands
    back = slice(a.offsets[30], None)
    assert a.points[back].tobytes() == b.points[back].tobytes()
    assert np.abs(a.points[: a.offsets[30]] - b.points[: b.offsets[30]]).max() > 0.01


def test_identical_inputs_give_byte_identical_points_on_any_thread_count():
    """GIVEN the same roots and style
    WHEN traced twice with 2 threads and once with 1 (adaptive steps, collision on)
    THEN the points and offsets are byte-identical."""
    roots, normals, rng = random_roots(500)
    lengths = rng.uniform(0.01, 0.3, 500)
    prims = [
        prim("linear_current", {"length": 0.3, "twist": 0.3}, strength=2.0, at=(0, 0.12, 0)),
        prim("uniform_field", {"direction": (0.0, -1.0, 0.0)}, strength=0.5),
    ]
    style = make_style(prims, ir.AdaptiveStep(0.05, 0.0005, 0.01), pliability=0.7,
                       collision=ir.Collision(True, 32, 0.0005))  # fmt: skip
    depth = SphereDepth.make(0.1)

    def run():
        r = trace_strands(roots, normals, lengths, np.zeros(500, int), style, np.zeros(3), depth)
        return r.strands.points.tobytes(), r.strands.offsets.tobytes()

    first = run()
    assert run() == first
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        assert run() == first
    finally:
        numba.set_num_threads(old)


def test_collision_keeps_every_vertex_outside_the_head():
    """GIVEN a sphere head of radius 0.1 m (depth map) and a field pulling hair down into it
    WHEN strands rooted on the sphere are traced with collision margin 0.5 mm
    THEN every vertex after the root lies at least radius + margin from the centre (up to
    float32 rounding), and without collision many would be inside."""
    roots, normals, rng = random_roots(300)
    roots = roots * 1.005
    lengths = rng.uniform(0.05, 0.3, 300)
    prims = [prim("uniform_field", {"direction": (0.0, -1.0, 0.3)}, strength=1.0)]
    on = make_style(prims, pliability=0.8, collision=ir.Collision(True, 64, 0.0005))
    s = trace_strands(
        roots, normals, lengths, np.zeros(300, int), on, np.zeros(3), SphereDepth.make(0.1)
    ).strands
    not_root = np.ones(len(s.points), bool)
    not_root[s.offsets[:-1]] = False
    rad = np.linalg.norm(s.points[not_root].astype(np.float64), axis=1)
    assert rad.min() >= 0.1005 - 1e-6
    off = make_style(prims, pliability=0.8, collision=ir.Collision(False, 64, 0.0005))
    s_off = trace_strands(
        roots, normals, lengths, np.zeros(300, int), off, np.zeros(3), SphereDepth.make(0.1)
    ).strands
    assert np.mean(np.linalg.norm(s_off.points.astype(np.float64), axis=1) < 0.1) > 0.2


# ---------------------------------------------------------------- imported sweeps
def _wavy_tfx(folder: Path) -> Path:
    """A TressFX 3.0 file hairc writes itself: 60 strands of 40 vertices in centimetres,
    hanging down in gentle spirals of different sizes (smooth like real guide strands)."""
    from hairc.runtime.formats.tfx import write_tfx

    rng = np.random.default_rng(RNG_SEED)
    t = np.linspace(0.0, 1.0, 40)
    strands = []
    for _ in range(60):
        start = rng.uniform(-8.0, 8.0, 3) + [0.0, 100.0, 0.0]
        length, radius, turns = rng.uniform(12, 30), rng.uniform(0.3, 1.5), rng.uniform(0.3, 1.5)
        a = 2 * np.pi * turns * t + rng.uniform(0, 2 * np.pi)
        offset = np.stack([radius * np.cos(a), -length * t, radius * np.sin(a)], axis=1)
        strands.append(start + offset - offset[0])
    path = folder / "wavy.tfx"
    write_tfx(path, np.concatenate(strands), np.arange(61) * 40)
    return path


@pytest.mark.parametrize("source", ["hairc", "tressfx_ponytail"])
def test_imported_tressfx_sweep_with_pliability_zero_reproduces_the_curves(source, tmp_path):
    """GIVEN a TressFX file as the imported sweep (one hairc writes, and the TressFX ponytail's
    side.tfx, centimetres, z negated onto the Ruby head), matched to roots at the curves' own
    roots
    WHEN traced with pliability 0, 2 mm steps and each curve's own length
    THEN every traced strand follows its curve: each vertex lies within 2.5% of the curve's
    length of the polyline point at the same arc length (step and tangent-interpolation error),
    and ends within 3% of the curve's tip."""
    path = _wavy_tfx(tmp_path) if source == "hairc" else third_party(*PONYTAIL_SIDE)
    sweep = ir.CurveSweep(
        path=str(path), format="tfx",
        scale=0.01, flip=("z",), transform=ir.IDENTITY, match="nearest",
    )  # fmt: skip
    curves = load_sweep_curves(sweep)
    pick = np.arange(0, curves.count, 5)
    roots = curves.roots[pick]
    packed = pack_sweep(curves, roots, "nearest")
    np.testing.assert_array_equal(packed.strand_curve, pick)
    style = make_style([], ir.FixedStep(0.002), pliability=0.0, sweep=sweep)
    lengths = curves.lengths[pick]
    normals = np.tile([0.0, 1.0, 0.0], (len(pick), 1))  # ignored: the sweep gives T
    s = trace_strands(
        roots, normals, lengths, np.zeros(len(pick), int), style, np.zeros(3), sweep=packed
    ).strands
    arc = s.arc_length().astype(np.float64)
    worst = 0.0
    for j, c in enumerate(pick):
        a, b = curves.offsets[c], curves.offsets[c + 1]
        poly = curves.points[a:b]
        sa = arc[s.offsets[j] : s.offsets[j + 1]]
        ref = np.stack([np.interp(sa, curves.arc[a:b], poly[:, k]) for k in range(3)], axis=1)
        err = np.linalg.norm(s.strand(j).astype(np.float64) - ref, axis=1) / lengths[j]
        worst = max(worst, err.max())
        tip = np.linalg.norm(s.strand(j)[-1].astype(np.float64) - poly[-1]) / lengths[j]
        assert tip < 0.03
    assert worst < 0.025
    assert math.isclose(float(np.max(np.abs(end_arc(s) - lengths))), 0.0, abs_tol=1e-5)


def test_midpoint_integration_keeps_tight_curls_on_their_circle():
    """GIVEN a linear current (a perming roller) and roots 1 to 2 cm from it, with 1 mm steps
    WHEN traced once around with Euler steps and with the midpoint integrator
    THEN Euler's radius drifts outwards as r_n^2 = r_0^2 + n h^2 (over 1.5% here), while the
    midpoint strands stay on their circle to 0.1%, in their plane, and still end on their
    target arc length."""
    n = 30
    rng = np.random.default_rng(RNG_SEED)
    r0 = rng.uniform(0.01, 0.02, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    z0 = rng.uniform(-0.05, 0.05, n)
    roots = np.stack([r0 * np.cos(phi), r0 * np.sin(phi), z0], axis=1)
    lengths = 2 * np.pi * r0
    euler = make_style([prim("linear_current", {"length": 1.0, "twist": 0.0})], ir.FixedStep(1e-3))
    mid = dataclasses.replace(euler, integrator="midpoint")
    drift = {}
    for name, style in (("euler", euler), ("midpoint", mid)):
        s = trace_strands(roots, roots, lengths, np.zeros(n, int), style, np.zeros(3)).strands
        owner = np.repeat(np.arange(n), s.counts)
        p = s.points.astype(np.float64)
        assert np.abs(p[:, 2] - z0[owner]).max() < 1e-6
        drift[name] = np.max(np.abs(np.hypot(p[:, 0], p[:, 1]) / r0[owner] - 1.0))
        np.testing.assert_allclose(end_arc(s), lengths, atol=1e-6)
    assert drift["euler"] > 0.015
    assert drift["midpoint"] < 0.001


def test_gather_lines_close_on_their_tube_exponentially_and_never_turn_back():
    """GIVEN a gather (tube radius R = 1 cm, reach 3 cm) and roots behind the tie at distances
    rho0 from its axis, some outside the tube and some inside
    WHEN their field lines are traced (midpoint steps of 0.5 mm)
    THEN every line moves on along +z (never stops, never turns back), keeps its azimuth, and
    follows rho - R = (rho0 - R) exp(-(z - z0) / reach) outside the tube (the closed form of
    d rho / dz = -(rho - R) / reach), while a line inside the tube runs straight along z."""
    radius, reach = 0.01, 0.03
    gather = ir.PRIMITIVES["gather"](
        name="tie", strength=1.0, falloff=UNIT, transform=ir.IDENTITY, domain=("all",),
        radius=radius, reach=reach,
    )  # fmt: skip
    style = make_style([gather], ir.FixedStep(0.0005))
    style = dataclasses.replace(style, integrator="midpoint")
    rng = np.random.default_rng(RNG_SEED)
    n = 40
    rho0 = np.concatenate([rng.uniform(0.015, 0.08, n - 8), rng.uniform(0.0, 0.009, 8)])
    phi = rng.uniform(0, 2 * np.pi, n)
    z0 = rng.uniform(-0.1, -0.02, n)
    roots = np.stack([rho0 * np.cos(phi), rho0 * np.sin(phi), z0], axis=1)
    lengths = np.full(n, 0.25)
    normals = np.tile([0.0, 0.0, 1.0], (n, 1))
    s = trace_strands(roots, normals, lengths, np.zeros(n, int), style, np.zeros(3)).strands
    for j in range(n):
        p = s.strand(j).astype(np.float64)
        assert np.all(np.diff(p[:, 2]) > 0.0)  # on along +z at every step
        rho = np.hypot(p[:, 0], p[:, 1])
        azimuth = np.arctan2(p[:, 1], p[:, 0])
        if rho0[j] > 1e-4:
            assert np.allclose(np.angle(np.exp(1j * (azimuth - phi[j]))), 0.0, atol=1e-5)
        if rho0[j] > radius:
            expect = radius + (rho0[j] - radius) * np.exp(-(p[:, 2] - z0[j]) / reach)
            assert np.max(np.abs(rho - expect)) < 2e-4 * max(1.0, rho0[j] / radius)
            assert rho[-1] < radius + 0.05 * (rho0[j] - radius) + 1e-4  # gathered
        else:
            assert np.max(np.abs(rho - rho0[j])) < 1e-6  # inside the tube: straight on


# ---------------------------------------------------------------- exclusive primitives (§6)
def test_exclusive_primitives_each_steer_only_their_nearest_strands():
    """GIVEN five exclusive linear currents of one name at random places and orientations with
    overlapping (unbounded) influence, plus a uniform field every strand feels
    WHEN strands are traced from random roots
    THEN each strand is exactly the strand traced with only its nearest current (by the
    current's centre) and the uniform field: it feels one current and no other; and the
    owners are the nearest centres."""
    from hairc.runtime.fields import exclusive_owners, pack_field

    rng = np.random.default_rng(7)
    centres = rng.uniform(-0.1, 0.1, (5, 3))
    currents = []
    for c in centres:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        p = prim("linear_current", {"length": 0.03, "twist": 0.3}, at=tuple(c),
                 falloff=ir.InversePowerFalloff(s0=1e-4, r0=0.0, e=2.0))  # fmt: skip
        m = np.array(p.transform).reshape(4, 4)
        helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(helper, axis)
        x /= np.linalg.norm(x)
        m[:3, :3] = np.stack([x, np.cross(axis, x), axis], axis=1)
        currents.append(dataclasses.replace(p, name=f"roller.{len(currents)}", exclusive=True,
                                            transform=tuple(m.ravel())))  # fmt: skip
    gravity = prim("uniform_field", {"direction": (0.0, -1.0, 0.0)}, strength=0.3)
    roots, normals, _ = random_roots(60, radius=0.12, seed=3)
    lengths = np.full(60, 0.06)
    style = make_style([gravity, *currents])
    together = trace_strands(roots, normals, lengths, np.zeros(60, int), style, np.zeros(3))
    owners = exclusive_owners(pack_field(style.primitives, np.zeros(3), ["all"]), roots,
                              np.zeros(60, int))[:, 0]  # fmt: skip
    nearest = np.argmin(np.linalg.norm(roots[:, None] - centres[None], axis=2), axis=1) + 1
    np.testing.assert_array_equal(owners, nearest)
    assert len(set(owners)) >= 4
    for k, current in enumerate(currents, start=1):
        mine = np.flatnonzero(owners == k)
        alone = make_style([gravity, dataclasses.replace(current, exclusive=False)])
        res = trace_strands(roots[mine], normals[mine], lengths[mine], np.zeros(len(mine), int),
                            alone, np.zeros(3))  # fmt: skip
        for j, s in enumerate(mine):
            got = together.strands.points[
                together.strands.offsets[s] : together.strands.offsets[s + 1]
            ]
            want = res.strands.points[res.strands.offsets[j] : res.strands.offsets[j + 1]]
            np.testing.assert_array_equal(got, want)
    shared = make_style([gravity, *(dataclasses.replace(c, exclusive=False) for c in currents)])
    mixed = trace_strands(roots, normals, lengths, np.zeros(60, int), shared, np.zeros(3))
    assert not np.array_equal(mixed.strands.points, together.strands.points)
