"""Falloffs (§3.1, Eq. 1-2) and vector-field primitives (§3.3)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hairc import ir
from hairc.ir import falloffs as fo
from hairc.runtime.fields import field_at, pack_field, primitive_field
from hairc.runtime.trace import falloff_factor, field_at_packed
from kinds import example_primitive

RNG_SEED = 20010101
UNIT = ir.ConstantFalloff()


def prim(
    kind: str,
    params: dict | None = None,
    strength: float = 1.0,
    falloff: ir.Falloff = UNIT,
    transform: ir.Mat4 = ir.IDENTITY,
    domain: tuple[str, ...] = ("all",),
    name: str = "p",
) -> ir.Primitive:
    return ir.PRIMITIVES[kind](
        name=name,
        strength=strength,
        falloff=falloff,
        transform=transform,
        domain=domain,
        **(params or {}),
    )


def rigid(angle: float, axis: tuple[float, float, float], t: tuple[float, float, float]) -> ir.Mat4:
    """A rotation about `axis` by `angle`, then a translation, as a row-major 16-tuple."""
    a = np.asarray(axis, dtype=np.float64)
    a /= np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    r = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = t
    return tuple(float(v) for v in m.reshape(16))


# one example of every registered kind (a kind registered tomorrow is tested tomorrow)
ALL_KINDS = [
    example_primitive(cls, np.random.default_rng(k)) for k, cls in enumerate(ir.PRIMITIVES)
]


# ---------------------------------------------------------------- falloffs
def test_inverse_power_matches_eq1_and_stays_finite_at_the_singularity():
    """GIVEN Eq. (1) with s0=2, r0=0.01, e=2
    WHEN it is evaluated beyond r0 and at/inside r0
    THEN beyond r0 it equals s0/(r-r0)^e; at and inside r0 it is large and finite (clamped)."""
    f = ir.InversePowerFalloff(s0=2.0, r0=0.01, e=2.0)
    r = np.linspace(0.02, 1.0, 50)
    np.testing.assert_allclose(fo.evaluate_falloff(f, r), 2.0 / (r - 0.01) ** 2, rtol=1e-12)
    inside = fo.evaluate_falloff(f, np.array([0.0, 0.005, 0.01]))
    assert np.all(np.isfinite(inside))
    assert np.all(inside >= 2.0 / 0.01**2)
    big = fo.evaluate_falloff(ir.InversePowerFalloff(s0=1.0, r0=0.5, e=40.0), np.array([0.5]))
    assert np.isfinite(big[0]) and big[0] == fo.IP_MAX_VALUE


def test_smooth_falloff_matches_eq2_and_is_continuous_at_r0_and_r1():
    """GIVEN Eq. (2) with s0=3, s1=0.5, r0=0.1, r1=0.3
    WHEN evaluated inside the band and on either side of r0 and r1
    THEN it equals the cosine blend, s0 before r0, s1 after r1, with no jump at r0 or r1."""
    f = ir.SmoothFalloff(s0=3.0, s1=0.5, r0=0.1, r1=0.3)
    r = np.linspace(0.11, 0.29, 19)
    expected = 1.75 + 1.25 * np.cos((r - 0.1) / 0.2 * np.pi)
    np.testing.assert_allclose(fo.evaluate_falloff(f, r), expected, rtol=1e-12)
    eps = 1e-9
    v = fo.evaluate_falloff(f, np.array([0.1 - eps, 0.1 + eps, 0.3 - eps, 0.3 + eps, 0.0, 9.0]))
    assert abs(v[0] - v[1]) < 1e-6 and abs(v[0] - 3.0) < 1e-12
    assert abs(v[2] - v[3]) < 1e-6 and abs(v[3] - 0.5) < 1e-12
    assert v[4] == 3.0 and v[5] == 0.5


def test_exponential_product_and_support_radius():
    """GIVEN exponential, product and constant falloffs
    WHEN evaluated and asked for their support radius
    THEN values follow s0 exp(-r/scale) and the product of factors; the support radius is r1
    for Eq. (2) with s1 == 0, the smallest such radius in a product, inf otherwise, 0 for zero."""
    e = ir.ExponentialFalloff(s0=2.0, scale=0.05)
    r = np.linspace(0.0, 0.5, 11)
    np.testing.assert_allclose(fo.evaluate_falloff(e, r), 2.0 * np.exp(-r / 0.05), rtol=1e-12)
    sd = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.02, r1=0.08)
    ip = ir.InversePowerFalloff(s0=1.0, r0=0.0, e=1.0)
    prod = ir.ProductFalloff(factors=(ip, sd, ir.ProductFalloff(factors=(e,))))
    rr = np.linspace(0.01, 0.2, 40)
    expect = fo.evaluate_falloff(ip, rr) * fo.evaluate_falloff(sd, rr) * fo.evaluate_falloff(e, rr)
    np.testing.assert_allclose(fo.evaluate_falloff(prod, rr), expect, rtol=1e-12)
    assert np.all(fo.evaluate_falloff(prod, np.array([0.08, 0.1, 5.0])) == 0.0)
    assert fo.support_radius(sd) == 0.08
    assert fo.support_radius(prod) == 0.08
    tight = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.01, r1=0.03)
    assert fo.support_radius(ir.ProductFalloff(factors=(sd, tight))) == 0.03
    assert math.isinf(fo.support_radius(ip))
    assert math.isinf(fo.support_radius(ir.SmoothFalloff(s0=1.0, s1=0.2, r0=0.0, r1=0.1)))
    assert fo.support_radius(ir.ConstantFalloff(value=0.0)) == 0.0


def test_numba_falloff_equals_numpy_falloff():
    """GIVEN a product of every falloff kind
    WHEN the kernels' scalar `falloff_factor` (multiplied out) and numpy's `evaluate_falloff`
    are compared
    THEN they agree to rounding at sampled radii, including inside Eq. (1)'s singularity."""
    f = ir.ProductFalloff(
        factors=(
            ir.ConstantFalloff(value=1.5),
            ir.InversePowerFalloff(s0=0.3, r0=0.02, e=1.5),
            ir.SmoothFalloff(s0=1.0, s1=0.1, r0=0.05, r1=0.2),
            ir.ExponentialFalloff(s0=1.0, scale=0.3),
        )
    )
    recs = fo.factor_records(f)
    r = np.linspace(0.0, 0.5, 101)
    scalar = np.array([math.prod(falloff_factor(c, *p, x) for c, p in recs) for x in r])
    np.testing.assert_allclose(scalar, fo.evaluate_falloff(f, r), rtol=1e-12)


# ---------------------------------------------------------------- primitives
def test_point_charge_points_away_from_its_centre_with_the_falloff_magnitude():
    """GIVEN a point charge moved to c = (0.1, 0.2, -0.3) and rotated, with Eq. (1) falloff
    WHEN its field is evaluated at random points
    THEN each vector lies along p - c (outwards for strength > 0, inwards for < 0) with
    magnitude strength * IP(|p - c|)."""
    rng = np.random.default_rng(RNG_SEED)
    c = np.array([0.1, 0.2, -0.3])
    f = ir.InversePowerFalloff(s0=0.01, r0=0.0, e=2.0)
    for strength in (2.0, -0.5):
        p = prim("point_charge", strength=strength, falloff=f, transform=rigid(0.7, (1, 2, 3), c))
        pts = c + rng.normal(size=(200, 3)) * 0.1
        v = primitive_field(p, pts, np.zeros(3))
        d = pts - c
        r = np.linalg.norm(d, axis=1)
        np.testing.assert_allclose(v, d / r[:, None] * (strength * 0.01 / r**2)[:, None], rtol=1e-9)


def test_ellipsoid_orientation_is_the_eq3_normal_and_r_its_parameter():
    """GIVEN an ellipsoidal charge a=1, b=2, c=0.5 with falloff SD (s1 = 0, r1 = 0.3)
    WHEN the field is evaluated
    THEN the direction is the gradient of x^2/a^2 + y^2/b^2 + z^2/c^2 (the normal of the
    Eq. (3) ellipsoid through the point, checked by finite differences) and the magnitude is
    SD(r) with r from Eq. (3)."""
    rng = np.random.default_rng(RNG_SEED)
    sd = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.05, r1=0.3)
    p = prim("ellipsoid_charge", {"a": 1.0, "b": 2.0, "c": 0.5}, falloff=sd)
    pts = rng.normal(size=(100, 3)) * 0.1
    v = primitive_field(p, pts, np.zeros(3))

    def g(q: np.ndarray) -> np.ndarray:
        return q[:, 0] ** 2 + q[:, 1] ** 2 / 4.0 + q[:, 2] ** 2 / 0.25

    h = 1e-6
    grad = np.stack(
        [(g(pts + h * e) - g(pts - h * e)) / (2 * h) for e in np.eye(3)], axis=1
    )  # numerical normal of the level set
    normal = grad / np.linalg.norm(grad, axis=1, keepdims=True)
    r = np.sqrt(g(pts))
    mag = fo.evaluate_falloff(sd, r)
    np.testing.assert_allclose(v, normal * mag[:, None], atol=1e-7)
    live = mag > 0
    assert live.sum() > 20 and (~live).sum() > 5


def test_line_charge_and_comb_use_the_distance_to_the_segment():
    """GIVEN a line charge and a comb of length 0.2 along local z
    WHEN evaluated beside the segment and beyond its ends
    THEN the line charge points from the nearest segment point (radial beside it, from the
    end cap beyond it) and the comb points along +z; both use the distance to the segment."""
    sd = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.0, r1=0.1)
    line = prim("line_charge", {"length": 0.2}, falloff=sd)
    comb = prim("comb", {"length": 0.2}, falloff=sd)
    pts = np.array([[0.03, 0.04, 0.05], [0.0, 0.03, 0.14], [0.0, 0.0, -0.15], [0.2, 0, 0]])
    near = np.array([[0, 0, 0.05], [0, 0, 0.1], [0, 0, -0.1], [0, 0, 0]])
    d = pts - near
    r = np.linalg.norm(d, axis=1)
    mag = fo.evaluate_falloff(sd, r)
    np.testing.assert_allclose(
        primitive_field(line, pts, np.zeros(3)), d / r[:, None] * mag[:, None], atol=1e-12
    )
    np.testing.assert_allclose(
        primitive_field(comb, pts, np.zeros(3)), np.outer(mag, [0, 0, 1]), atol=1e-12
    )


def test_linear_current_circulates_about_its_axis_and_twist_tilts_along_it():
    """GIVEN a linear current on a rotated, translated axis
    WHEN evaluated at random points, with twist 0 and twist 0.4
    THEN with twist 0 the field is perpendicular to both the axis and the radial offset
    (tangent to circles about the axis, right-handed for strength > 0); with twist 0.4 its
    component along the axis is sin(0.4) of its magnitude."""
    rng = np.random.default_rng(RNG_SEED)
    tr = rigid(1.1, (0.3, 1.0, -0.2), (0.05, 0.1, 0.0))
    m = np.asarray(tr).reshape(4, 4)
    axis, origin = m[:3, 2], m[:3, 3]
    pts = origin + rng.normal(size=(300, 3)) * 0.05
    rel = pts - origin
    radial = rel - np.outer(rel @ axis, axis)
    for twist in (0.0, 0.4):
        p = prim("linear_current", {"length": 0.3, "twist": twist}, transform=tr)
        v = primitive_field(p, pts, np.zeros(3))
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, rtol=1e-12)
        np.testing.assert_allclose(v @ axis, math.sin(twist), atol=1e-12)
        np.testing.assert_allclose(np.sum(v * radial, axis=1), 0.0, atol=1e-12)
        handed = np.sum(np.cross(radial, v) * axis, axis=1)
        assert np.all(handed > 0)


def test_arc_current_circulates_about_its_nearest_wire_point():
    """GIVEN an arc current of radius 0.05 sweeping 4 rad in the local xy plane
    WHEN evaluated at random points
    THEN the field is perpendicular to the offset from the nearest arc point and to the wire's
    tangent there (twist 0), and the points beyond the arc use its nearest end point."""
    rng = np.random.default_rng(RNG_SEED)
    p = prim("arc_current", {"radius": 0.05, "sweep": 4.0, "twist": 0.0})
    pts = rng.normal(size=(300, 3)) * 0.05
    v = primitive_field(p, pts, np.zeros(3))
    t = np.linspace(0.0, 4.0, 40001)
    arc = 0.05 * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=1)
    k = np.argmin(((pts[:, None, :] - arc[None, ::50, :]) ** 2).sum(-1), axis=1) * 50
    lo, hi = np.maximum(k - 50, 0), np.minimum(k + 50, len(t) - 1)
    best = np.array(
        [lo[i] + np.argmin(((arc[lo[i] : hi[i] + 1] - pts[i]) ** 2).sum(-1)) for i in range(300)]
    )  # brute-force nearest arc point
    q = arc[best]
    tangent = np.stack([-np.sin(t[best]), np.cos(t[best]), np.zeros(300)], axis=1)
    off = pts - q
    assert np.max(np.abs(np.sum(v * off, axis=1)) / np.linalg.norm(off, axis=1)) < 1e-3
    assert np.max(np.abs(np.sum(v * tangent, axis=1))) < 1e-3
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, rtol=1e-9)


def test_wave_is_radial_from_the_centroid_with_an_angular_sinusoid_inside_its_pyramid():
    """GIVEN a wave primitive whose axis is world -z (rotated pi about y) and a scalp centroid
    WHEN evaluated inside and outside the pyramid
    THEN outside it is 0; inside it points along p - centroid with signed magnitude
    sin(2 pi theta_y / period + phase), theta_y the local angle atan2(y, z)."""
    rng = np.random.default_rng(RNG_SEED)
    centroid = np.array([0.0, 0.05, 0.01])
    tr = rigid(math.pi, (0, 1, 0), (5.0, 5.0, 5.0))  # translation is ignored (apex = centroid)
    p = prim(
        "volume_wave", {"width_x": 0.5, "width_y": 0.4, "period": 0.25, "phase": 0.3}, transform=tr
    )
    pts = centroid + rng.normal(size=(2000, 3)) * 0.1
    v = primitive_field(p, pts, centroid)
    d = pts - centroid
    local = d * np.array([-1.0, 1.0, -1.0])  # the inverse of the rotation by pi about y
    ty = np.arctan2(local[:, 1], local[:, 2])
    inside = (
        (local[:, 2] > 0)
        & (np.abs(np.arctan2(local[:, 0], local[:, 2])) <= 0.5)
        & (np.abs(ty) <= 0.4)
    )
    assert 50 < inside.sum() < 1900
    assert np.all(v[~inside] == 0.0)
    expect = (
        d / np.linalg.norm(d, axis=1, keepdims=True) * np.sin(2 * np.pi * ty / 0.25 + 0.3)[:, None]
    )
    np.testing.assert_allclose(v[inside], expect[inside], atol=1e-12)


def test_superposition_is_the_sum_of_the_primitive_vectors():
    """GIVEN every primitive kind with random rigid transforms
    WHEN the superimposed field is evaluated
    THEN it equals the sum of the single-primitive fields (§3), in numpy and in the packed
    numba form the tracer uses."""
    rng = np.random.default_rng(RNG_SEED)
    prims = [
        dataclasses.replace(
            p,
            name=f"p{i}",
            strength=float(rng.uniform(0.5, 2.0)),
            falloff=ir.ExponentialFalloff(s0=1.0, scale=0.2),
            transform=rigid(
                float(rng.uniform(0, 3)),
                tuple(rng.normal(size=3)),
                tuple(rng.normal(size=3) * 0.05),
            ),
            domain=("all",),
        )  # fmt: skip
        for i, p in enumerate(ALL_KINDS)
    ]
    centroid = np.array([0.0, 0.02, 0.0])
    pts = rng.normal(size=(500, 3)) * 0.1
    total = field_at(prims, pts, centroid)
    parts = sum(primitive_field(p, pts, centroid) for p in prims)
    np.testing.assert_allclose(total, parts, atol=1e-14)
    packed = pack_field(prims, centroid, ["all"])
    np.testing.assert_allclose(field_at_packed(packed, pts), total, atol=1e-12)
    assert np.all(np.linalg.norm(total, axis=1) > 0)


@pytest.mark.parametrize("template", ALL_KINDS, ids=lambda p: p.kind)
def test_packed_kernel_matches_numpy_reference_per_kind(template):
    """GIVEN one primitive of a kind with a rigid transform and a product falloff
    WHEN the numba kernel and the numpy reference evaluate it at random points
    THEN they agree to rounding."""
    rng = np.random.default_rng(RNG_SEED)
    falloff = ir.ProductFalloff(
        factors=(
            ir.InversePowerFalloff(s0=0.02, r0=0.0, e=1.0),
            ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.05, r1=0.15),
        )
    )
    p = dataclasses.replace(
        template, name="x", strength=-1.3, falloff=falloff,
        transform=rigid(0.9, (1, -1, 2), (0.01, 0.02, 0.03)), domain=("all",),
    )  # fmt: skip
    centroid = np.array([0.0, 0.01, 0.0])
    pts = rng.normal(size=(400, 3)) * 0.08
    ref = primitive_field(p, pts, centroid)
    got = field_at_packed(pack_field([p], centroid, ["all"]), pts)
    np.testing.assert_allclose(got, ref, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_domain_excludes_strands_of_other_regions():
    """GIVEN a point charge whose domain is region "top" only
    WHEN the field is evaluated for points of regions "top" and "side"
    THEN "side" points feel nothing and "top" points feel the full charge."""
    p = prim("point_charge", domain=("top",))
    pts = np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    v = field_at(
        [p], pts, np.zeros(3), strand_regions=np.array([0, 1]), region_names=("top", "side")
    )
    np.testing.assert_allclose(v[0], [1.0, 0.0, 0.0])
    assert np.all(v[1] == 0.0)
    packed = pack_field([p], np.zeros(3), ("top", "side"))
    vp = field_at_packed(packed, pts, np.array([0, 1]))
    np.testing.assert_array_equal(vp, v)


def test_mutually_exclusive_rollers_by_domain_cost_one_primitive_per_strand():
    """GIVEN 273 linear currents with unbounded falloffs, each with its own region as domain
    (Fig. 6(d))
    WHEN packed
    THEN each region's list of unbounded primitives holds exactly its own roller and the support
    grid is empty: a step of any strand evaluates one primitive (O(N) tracing)."""
    m = 273
    names = [f"r{i}" for i in range(m)]
    prims = [
        prim("linear_current", {"length": 0.02, "twist": 0.0}, domain=(names[i],), name=f"c{i}")
        for i in range(m)
    ]
    packed = pack_field(prims, np.zeros(3), names)
    np.testing.assert_array_equal(np.diff(packed.global_offsets), 1)
    np.testing.assert_array_equal(packed.global_index, np.arange(m))
    assert len(packed.grid.index) == 0


def test_support_grid_lists_every_primitive_that_can_act_at_a_point():
    """GIVEN 273 point charges with compact Eq. (2) supports (r1 = 8 mm) spread over a
    hemisphere, and one with an unbounded falloff
    WHEN packed and probed at 20,000 random points
    THEN every bounded charge whose support contains a point is listed in the point's grid
    cell, cells list few charges (mutually exclusive supports stay cheap), the unbounded charge
    is in the global list, and the charges left out contribute exactly 0 at the point."""
    rng = np.random.default_rng(RNG_SEED)
    v = rng.normal(size=(273, 3))
    v[:, 1] = np.abs(v[:, 1])
    v = 0.115 * v / np.linalg.norm(v, axis=1, keepdims=True)
    sd = ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.002, r1=0.008)
    prims = [
        prim("point_charge", falloff=sd, transform=rigid(0.0, (0, 0, 1), tuple(c)), name=f"q{i}")
        for i, c in enumerate(v)
    ]
    prims.append(prim("point_charge", strength=0.1, name="far"))
    packed = pack_field(prims, np.zeros(3), ["all"])
    assert packed.global_index.tolist() == [273]
    pts = rng.normal(size=(20000, 3))
    pts = 0.115 * pts / np.linalg.norm(pts, axis=1, keepdims=True)
    pts += rng.normal(size=pts.shape) * 0.01
    cells = packed.grid.cell_of(pts)
    dist = np.linalg.norm(pts[:, None, :] - v[None, :, :], axis=2)
    inside = dist < 0.008
    g = packed.grid
    for i in np.nonzero(inside.any(axis=1))[0][:2000]:
        listed = set(g.index[g.start[cells[i]] : g.start[cells[i] + 1]].tolist())
        assert set(np.nonzero(inside[i])[0].tolist()) <= listed
    sizes = np.diff(g.start)
    assert sizes[sizes > 0].mean() < 4
    sample = rng.choice(len(pts), 300, replace=False)
    listed = np.zeros((300, 273), dtype=bool)
    for k, i in enumerate(sample):
        if cells[i] >= 0:
            listed[k, g.index[g.start[cells[i]] : g.start[cells[i] + 1]]] = True
    for j in range(273):
        vec = primitive_field(prims[j], pts[sample], np.zeros(3))
        assert np.all(vec[~listed[:, j]] == 0.0)


def test_a_uniform_field_with_constant_falloffs_is_packed_as_its_own_vector():
    """GIVEN uniform fields whose falloffs are constant factors (rotated, a product of two
    constants, a zero direction) beside a uniform field with a smooth falloff and a point charge
    WHEN the tracer's `constant_vectors` packs them
    THEN exactly the constant ones are marked, each with the very vector the kernel's
    `_primitive_at` gives at any point, bit for bit (the tracer adds it instead)."""
    from hairc.runtime.trace import constant_vectors

    one = fo.ConstantFalloff(value=1.0)
    still = rigid(0.0, (0, 1, 0), (0.0, 0.0, 0.0))

    def uniform(direction, strength=1.0, falloff=one, transform=still):
        return ir.PRIMITIVES["uniform_field"](
            name="u", direction=direction, strength=strength, falloff=falloff,
            transform=transform, domain=("all",),
        )  # fmt: skip

    prims = [
        uniform((0.3, -1.0, 0.2), 0.7, transform=rigid(0.9, (1, -1, 2), (0.01, 0.02, 0.03))),
        uniform((0.0, -1.0, 0.0), -1.3, ir.ProductFalloff(
            factors=(fo.ConstantFalloff(value=0.3), fo.ConstantFalloff(value=1.7)))),
        uniform((0.0, 0.0, 0.0)),
        uniform((1.0, 0.0, 0.0), falloff=ir.SmoothFalloff(s0=1.0, s1=0.0, r0=0.05, r1=0.15)),
        ir.PRIMITIVES["point_charge"](name="e", strength=1.0, falloff=one, transform=still,
                                      domain=("all",)),
    ]  # fmt: skip
    pts = np.random.default_rng(RNG_SEED).normal(size=(300, 3)) * 0.1
    constant, vectors = constant_vectors(pack_field(prims, np.zeros(3), ["all"]))
    assert constant.tolist() == [True, True, True, False, False]
    for m in range(3):
        alone = field_at_packed(pack_field([prims[m]], np.zeros(3), ["all"]), pts)
        assert np.array_equal(alone, np.broadcast_to(vectors[m], alone.shape))
    assert np.abs(vectors[0]).max() > 0.1 and np.array_equal(vectors[2], np.zeros(3))
