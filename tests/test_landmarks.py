"""Landmarks and portability: `head.NAME`, landmark points in contours, and the fit of the
reference head onto the head a style grows on (a moved, turned and scaled built-in head; the
Ruby head of ../shared/testdata)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import third_party
from hairc import ir
from hairc.compiler.pipeline import compile_target
from hairc.compiler.resolve import stdlib_names
from hairc.errors import InputError
from hairc.runtime import landmarks
from hairc.runtime.collision import build_ray_grid, outermost_hits
from hairc.runtime.head import builtin_head, load_head
from hairc.runtime.pipeline import grow, render_groom
from hairc.runtime.scalp import scalp_frame
from meshes import vertices_inside

RUBY = ("heads", "tressfx_ruby_head.obj")
RUBY_SCALE = "3mm"  # a file unit: the Ruby head at about the built-in head's size


def _turn(degrees: float, scale: float, shift: tuple[float, float, float]) -> np.ndarray:
    a = math.radians(degrees)
    m = np.eye(4)
    m[:3, :3] = scale * np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0],
                                  [-math.sin(a), 0, math.cos(a)]])  # fmt: skip
    m[:3, 3] = shift
    return m


def _style(name: str, hairs: int, head: str | None = None) -> ir.Style:
    settings = [f"hairs={hairs}"] + ([f"head={head}"] if head else [])
    result = compile_target(f"stdlib:{name}", settings=settings)
    assert result.style is not None, [d.message for d in result.diagnostics]
    return result.style


def test_the_reference_landmarks_are_the_built_in_heads() -> None:
    """GIVEN the built-in head WHEN its scalp centroid and the landmarks are measured as they
    are defined (the outermost hit of the ray from the centroid at each map place) THEN they
    are the table's to 0.05 mm, and each lies on the head where its name says."""
    mesh = builtin_head()
    centroid = scalp_frame(mesh).centroid
    np.testing.assert_allclose(centroid, ir.REFERENCE_CENTROID, atol=5e-5)
    found = landmarks.measure(mesh, centroid)
    assert set(found) == set(ir.LANDMARKS)
    for name, point in found.items():
        np.testing.assert_allclose(point, ir.REFERENCE[name], atol=5e-5, err_msg=name)
    ref = ir.REFERENCE
    assert ref["crown"][1] == max(p[1] for p in ref.values())  # the top
    assert ref["forehead"][2] > 0 > ref["back"][2] and ref["nape"][1] < ref["back"][1]
    assert ref["left_ear"][0] > 0.08 and ref["right_ear"][0] < -0.08  # +X is the left


def test_head_landmarks_in_expressions_and_contours(tmp_path) -> None:
    """GIVEN a style that places a field at head.back and draws a region through four
    landmarks WHEN compiled THEN the field sits at the table's point (plus the offset) and the
    contour's points are the landmarks' map places (to 0.01 deg: the table holds 10 um); a
    misspelt landmark is E0201."""
    path = tmp_path / "s.hair"
    path.write_text(
        "style s {\n    hairs = 10\n"
        "    region top { contour = [head.forehead, head.left_temple, head.back, "
        "head.right_temple] }\n"
        "    field f = point_charge(transform: translate(head.back + (0, 1cm, 0)))\n}\n"
    )
    style = compile_target(str(path)).style
    assert style is not None
    np.testing.assert_allclose(style.primitives[0].transform[3::4][:3],
                               np.add(ir.REFERENCE["back"], (0, 0.01, 0)), atol=1e-12)  # fmt: skip
    places = [(math.degrees(p.azimuth), math.degrees(p.polar)) for p in style.regions[0].contour]
    names = ("forehead", "left_temple", "back", "right_temple")
    np.testing.assert_allclose(places, [ir.LANDMARKS[n][:2] for n in names], atol=0.01)
    path.write_text("style s { field f = point_charge(transform: translate(head.crwn)) }\n")
    result = compile_target(str(path))
    assert [str(d.code) for d in result.diagnostics] == ["E0201"]
    assert "crown" in (result.diagnostics[0].hint or "")


@pytest.mark.parametrize("name", stdlib_names())
def test_the_groom_follows_a_moved_turned_and_scaled_head(name: str) -> None:
    """GIVEN a stdlib style WHEN grown on the built-in head, and on it turned 25 deg, scaled by
    1.15 and moved (its transform) THEN the second groom is the first under that transform:
    the same strands, the same vertices to 20 um (float32 vertices; ringlets wind 300 turns)."""
    style = _style(name, 150)
    plain = grow(style).strands
    m = _turn(25.0, 1.15, (0.05, -0.03, 0.02))
    head = dataclasses.replace(style.head, transform=tuple(float(x) for x in m.reshape(-1)))
    moved = grow(dataclasses.replace(style, head=head)).strands
    assert moved.count == plain.count
    np.testing.assert_array_equal(moved.offsets, plain.offsets)
    np.testing.assert_allclose(moved.points, landmarks.apply(m, plain.points), atol=2e-5)


def test_the_picture_follows_a_turned_head() -> None:
    """GIVEN a style rendered on the built-in head and on the head turned 40 deg and moved
    WHEN both are rendered THEN the camera and the lights have followed the head: the two
    pictures match (mean difference under 1 %, coverage IoU over 0.98)."""
    style = _style("bob", 2000)
    style = dataclasses.replace(
        style, render=dataclasses.replace(style.render, width=96, height=96)
    )
    a = render_groom(grow(style))
    m = _turn(40.0, 1.0, (0.1, 0.2, -0.05))
    head = dataclasses.replace(style.head, transform=tuple(float(x) for x in m.reshape(-1)))
    b = render_groom(grow(dataclasses.replace(style, head=head)))
    assert float(np.abs(a - b).mean()) < 0.01
    hair_a, hair_b = a[..., 3] > 0.5, b[..., 3] > 0.5
    assert (hair_a & hair_b).sum() / (hair_a | hair_b).sum() > 0.98


def test_fit_false_grows_the_style_as_written() -> None:
    """GIVEN the built-in head turned, with fit: false WHEN grown THEN nothing is fitted: the
    strands are those of the untransformed style's fields on the turned head (they differ from
    the followed groom), and the groom records no fit."""
    style = _style("bob", 100)
    m = _turn(25.0, 1.0, (0.0, 0.0, 0.0))
    head = ir.BuiltinHead(transform=tuple(float(x) for x in m.reshape(-1)), fit=False)
    groom = grow(dataclasses.replace(style, head=head))
    assert groom.fit is None
    followed = grow(dataclasses.replace(style, head=dataclasses.replace(head, fit=True)))
    assert followed.fit is not None
    n = min(groom.strands.points.shape[0], followed.strands.points.shape[0])
    assert np.abs(groom.strands.points[:n] - followed.strands.points[:n]).max() > 1e-3


def test_a_mesh_fit_recovers_a_known_transform(tmp_path) -> None:
    """GIVEN the built-in head written to an OBJ file and loaded as a mesh (Y up, facing +Z, as
    a mesh head must be) scaled by 1.2 and moved, then stretched unevenly WHEN its landmarks
    are measured and the reference fitted onto it THEN the fit is that transform to 0.5 mm
    over the scalp (to 15 mm stretched by 25 %: the scalp centroid does not follow a stretch,
    and the refits that measure along the fitted rays converge on it slowly); landmarks given
    in the script replace the measured ones (the stretch's own give it exactly), and a
    mirrored set is refused with a hint."""
    mesh = builtin_head()
    obj = tmp_path / "head.obj"
    lines = [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    obj.write_text("\n".join(lines) + "\n")
    probe = mesh.vertices[np.unique(mesh.faces[mesh.scalp])]  # where the hair grows
    for axes, tolerance in (((1.2, 1.2, 1.2), 5e-4), ((1.1, 1.25, 0.95), 1.5e-2)):
        m = np.diag([*axes, 1.0])
        m[:3, 3] = (0.02, 0.3, -0.01)
        head = ir.MeshHead(path=str(obj), transform=tuple(float(x) for x in m.reshape(-1)))
        world = dataclasses.replace(load_head(head), scalp=mesh.scalp)
        centroid = scalp_frame(world).centroid
        fitted = landmarks.fit(head, world, centroid)
        assert fitted is not None
        error = np.linalg.norm(landmarks.apply(fitted, probe) - landmarks.apply(m, probe), axis=1)
        assert error.max() < tolerance, axes
    exact = {n: landmarks.apply(m, np.array([p]))[0] for n, p in ir.REFERENCE.items()}
    given = tuple(ir.Landmark(n, tuple(float(x) for x in p)) for n, p in exact.items())
    again = landmarks.fit(dataclasses.replace(head, landmarks=given), world, centroid)
    np.testing.assert_allclose(again, m, atol=1e-9)  # given landmarks: the stretch exactly
    measured = landmarks.measure(world, centroid)
    mirrored = tuple(ir.Landmark(n, (-p[0], p[1], p[2])) for n, p in measured.items())
    with pytest.raises(InputError) as caught:  # the left temple on the right: a mirror image
        landmarks.fit(dataclasses.replace(head, landmarks=mirrored), world, centroid)
    assert "fit: false" in (caught.value.hint or "")


@pytest.mark.parametrize("name", stdlib_names())
def test_stdlib_styles_grow_on_the_ruby_head(name: str) -> None:
    """GIVEN a stdlib style and the Ruby head (a real scanned head of another shape, in its own
    units) WHEN grown there without edits but the head THEN the fit is close to a similarity
    (its axes within 25 % of each other), every root lies on the Ruby head, no vertex is inside
    it, and the hair reaches as far below the scalp centroid, in the reference head's size, as
    on the built-in head (within 4 cm)."""
    ruby = third_party(*RUBY)
    on_ruby = grow(_style(name, 300, f'mesh("{ruby}", scale: {RUBY_SCALE})'))
    at_home = grow(_style(name, 300))
    assert on_ruby.fit is not None
    stretch = np.linalg.svd(on_ruby.fit[:3, :3], compute_uv=False)
    assert stretch.max() / stretch.min() < 1.25
    assert on_ruby.strands.count == at_home.strands.count and vertices_inside(on_ruby) == 0
    roots = on_ruby.strands.points[on_ruby.strands.offsets[:-1]].astype(np.float64)
    d = roots - on_ruby.centroid
    r = np.linalg.norm(d, axis=1)
    grid = build_ray_grid(on_ruby.head, on_ruby.centroid, 256)
    surface, face = outermost_hits(grid, d / r[:, None])
    assert np.all(face >= 0) and np.abs(r - surface).max() < 2e-3

    def drop(groom) -> float:  # in the reference head's size: the fit's mean stretch
        size = 1.0 if groom.fit is None else np.linalg.svd(groom.fit[:3, :3], compute_uv=False)
        low = np.percentile(groom.strands.points[:, 1], 5)
        return float((groom.centroid[1] - low) / np.mean(size))

    assert drop(on_ruby) == pytest.approx(drop(at_home), abs=0.04)
