"""The stage cache (runtime/stage_cache.py) that `hairc watch` and `hairc view` grow through:
an edit re-runs only the stages whose IR inputs it changed, and what the cache gives is the
same bytes as a build without it."""

from __future__ import annotations

import numpy as np
import pytest

from hairc.compiler.pipeline import compile_target
from hairc.runtime.pipeline import grow, render_groom
from hairc.runtime.stage_cache import STAGES, StageCache

BASE = ["hairs=400", "render.size=(96, 96)", "render.supersample=1"]
GROW = [s for s in STAGES if s != "render"]


def _style(*settings: str):
    result = compile_target("stdlib:default", settings=[*BASE, *settings])
    assert result.style is not None, result.diagnostics
    return result.style


def _same_strands(a, b) -> None:
    for name in ("points", "offsets", "region", "root_normal", "root_map"):
        x, y = getattr(a.strands, name), getattr(b.strands, name)
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name


@pytest.fixture(scope="module")
def cache_and_first():
    cache = StageCache()
    style = _style()
    groom = grow(style, cache=cache)
    render_groom(groom, cache)
    return cache, style, groom


def _runs(cache: StageCache, style) -> tuple[dict[str, int], object, np.ndarray]:
    before = dict(cache.runs)
    groom = grow(style, cache=cache)
    image = render_groom(groom, cache)
    ran = {s: cache.runs[s] - before.get(s, 0) for s in STAGES}
    return {s: n for s, n in ran.items() if n}, groom, image


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (["render.hair_colour=#a02020"], {"render"}),
        (["render.camera=front"], {"render"}),
        (["curl.x.A=2mm"], {"offset+cluster", "render"}),
        (["cluster.strength=10%"], {"offset+cluster", "render"}),
        (["fields.gravity.strength=0.9"], {"trace", "offset+cluster", "render"}),
        (["seed=8"], {"scalp", "trace", "offset+cluster", "render", "shearing", "sweeps"}),
    ],
)
def test_an_edit_reruns_only_the_stages_that_read_what_it_changed(cache_and_first, edit, expected):
    """GIVEN a style grown and rendered through a cache
    WHEN one setting changes (a render setting, a curl, a field, the seed) and it is built again
    THEN exactly the stages whose IR inputs changed run, and the strands and the picture are the
    bytes of a build without the cache."""
    cache, _, _ = cache_and_first
    style = _style(*edit)
    ran, groom, image = _runs(cache, style)
    assert set(ran) == expected
    assert all(n == 1 for n in ran.values())
    fresh = grow(style)
    _same_strands(groom, fresh)
    assert image.tobytes() == render_groom(fresh).tobytes()


def test_the_same_style_again_runs_nothing():
    """GIVEN a style built through a cache
    WHEN the same style (compiled again: a new object, the same IR) is built again
    THEN no stage runs and the groom is the first one's."""
    cache = StageCache()
    ran, groom, _ = _runs(cache, _style())
    assert set(ran) == set(STAGES)
    ran, again, _ = _runs(cache, _style())
    assert ran == {}
    _same_strands(again, groom)


def test_a_changed_mesh_file_reruns_the_head(tmp_path):
    """GIVEN a style on a head mesh read from a file, built through a cache
    WHEN the file's bytes change (the script does not)
    THEN the head and everything after it run again; when they do not, nothing does."""
    from hairc.runtime.head import builtin_head

    mesh = builtin_head()
    obj = tmp_path / "head.obj"

    def write(scale: float) -> None:
        lines = [f"v {x * scale:.6f} {y * scale:.6f} {z * scale:.6f}" for x, y, z in mesh.vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
        obj.write_text("\n".join(lines) + "\n")

    write(1.0)
    script = tmp_path / "s.hair"
    script.write_text(
        'style s {\n    hairs = 200\n    head = mesh("head.obj")\n    length = 3cm\n'
        "    render {\n        size = (64, 64)\n    }\n}\n"
    )
    style = compile_target(str(script)).style
    assert style is not None
    cache = StageCache()
    grow(style, cache=cache)
    assert cache.runs["head"] == 1
    grow(style, cache=cache)
    assert cache.runs["head"] == 1 and cache.runs["trace"] == 1
    write(1.02)
    grown = grow(style, cache=cache)
    assert cache.runs["head"] == 2 and cache.runs["trace"] == 2
    _same_strands(grown, grow(style))


def test_an_output_whose_file_changed_while_it_was_read_is_not_kept(tmp_path):
    """GIVEN a stage whose key holds a file's digest
    WHEN the file changes while the stage runs (the author saved the mesh again)
    THEN its output is returned but not stored under the old digest, so the next build runs
    the stage again rather than reuse what it read half-way."""
    path = tmp_path / "mesh.obj"
    path.write_text("v 0 0 0\n")
    cache = StageCache()
    files = {str(path): cache.file_digest(str(path))}

    def stage() -> str:
        path.write_text("v 1 1 1\nv 2 2 2\n")
        return "read"

    assert cache.run("head", "k", stage, files) == "read"
    assert cache.run("head", "k", lambda: "again", files) == "again"
    assert cache.runs["head"] == 2 and cache.hits["head"] == 0


def test_the_outputs_kept_stay_within_the_memory_budget():
    """GIVEN a cache with a budget of 3 MB
    WHEN stages store outputs of 1 MB each, two per stage
    THEN the oldest outputs that are not their stage's latest are dropped until the rest fit,
    and each stage's latest stays."""
    cache = StageCache(per_stage=2, budget=3 * 1024**2)
    mb = lambda: np.zeros(1024**2, dtype=np.uint8)  # noqa: E731
    for key in ("a", "b"):
        cache.run("head", key, mb, {})
        cache.run("trace", key, mb, {})
    kept = {n: list(store) for n, store in cache._store.items() if store}
    assert kept == {"head": ["b"], "trace": ["a", "b"]}
    cache.run("render", "x", lambda: (mb(), mb()), {})  # 2 MB more: only latests are left
    kept = {n: list(store) for n, store in cache._store.items() if store}
    assert kept == {"head": ["b"], "trace": ["b"], "render": ["x"]}
