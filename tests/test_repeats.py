"""A repeat's body evaluated over all its iterations at once (compiler/repeats.py) gives what
the evaluation iteration by iteration (evaluate.py's closures) gives: the same settings tree,
spans and every float's bits included, the same IR and the same diagnostics, or it gives the
repeat back to that evaluation with nothing changed."""

from __future__ import annotations

import glob
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hairc.compiler import evaluate
from hairc.compiler.pipeline import compile_target
from hairc.ir import to_json

ROOT = Path(__file__).resolve().parents[1]


@contextmanager
def _watched(batch: bool):
    """While compiling: repeats batched or not, and what the evaluator made and the batch did."""
    seen: dict[str, list] = {"trees": [], "runs": []}
    evaluate_style, run = evaluate.Evaluator.evaluate_style, evaluate.RepeatBatch.run

    def watched_style(self, *args, **kwargs):
        tree, seed = evaluate_style(self, *args, **kwargs)
        seen["trees"].append(repr(tree))  # repr: every float's digits, -0.0 and spans
        return tree, seed

    def watched_run(self, *args, **kwargs):
        done = run(self, *args, **kwargs)
        seen["runs"].append(done)
        return done

    saved = evaluate.BATCH_REPEATS
    evaluate.BATCH_REPEATS = batch
    evaluate.Evaluator.evaluate_style = watched_style  # type: ignore[method-assign]
    evaluate.RepeatBatch.run = watched_run  # type: ignore[method-assign]
    try:
        yield seen
    finally:
        evaluate.BATCH_REPEATS = saved
        evaluate.Evaluator.evaluate_style = evaluate_style  # type: ignore[method-assign]
        evaluate.RepeatBatch.run = run  # type: ignore[method-assign]


def _compiled(target: str, batch: bool, text: str | None = None) -> tuple[tuple, list[bool]]:
    with _watched(batch) as seen:
        result = compile_target(target, text=text, all_styles=True)
    made = (
        seen["trees"],
        [to_json(s) for s in result.styles],
        [(str(d.span), d.code, d.message, d.hint, d.notes) for d in result.diagnostics],
    )
    return made, seen["runs"]


def _same_both_ways(target: str, text: str | None = None) -> list[bool]:
    batched, runs = _compiled(target, True, text)
    per_iteration, unused = _compiled(target, False, text)
    assert unused == []
    assert batched == per_iteration
    return runs


def test_the_rollers_are_batched_and_the_same_bit_for_bit():
    """GIVEN Fig. 6(d)'s 273 rollers (nested repeats, four draws an iteration, trigonometry,
    vector arithmetic, look_at frames) WHEN compiled with repeats batched and iteration by
    iteration THEN the batch ran the repeat and the settings trees, IR and diagnostics are
    identical."""
    assert _same_both_ways("stdlib:rollers") == [True]


SCRIPTS_WITH_REPEATS = sorted(
    p
    for pattern in ("tests/golden/*.hair", "examples/**/*.hair", "src/hairc/stdlib_*/**/*.hair")
    for p in glob.glob(str(ROOT / pattern), recursive=True)
    if "repeat" in Path(p).read_text(encoding="utf-8")
)


@pytest.mark.parametrize("path", SCRIPTS_WITH_REPEATS, ids=lambda p: Path(p).name)
def test_every_script_with_a_repeat_compiles_the_same_both_ways(path):
    """GIVEN each script of the repository that has a repeat (goldens with their errors, the
    paper's examples, the standard components) WHEN compiled both ways THEN the same."""
    _same_both_ways(path)


def test_every_stdlib_style_compiles_the_same_both_ways():
    """GIVEN every standard style, those whose repeats are inside the components they use
    (the ringlets' 234 rollers) among them WHEN compiled both ways THEN the same, and the
    ringlets' repeat ran batched inside its component."""
    from hairc.compiler.resolve import stdlib_names

    runs = {name: _same_both_ways(f"stdlib:{name}") for name in stdlib_names()}
    assert runs["ringlets"] == [True]


def test_an_error_at_one_iteration_is_reported_as_iteration_by_iteration_reports_it():
    """GIVEN a repeat whose fifth iteration divides by zero and whose body reads a module let
    that is an error WHEN compiled THEN the batch gave the repeat back and the diagnostics are
    those of the evaluation iteration by iteration, each once."""
    text = """let broken = 1cm + 1deg
style s {
    seed = 1
    repeat 8 as i {
        let w = broken
        field f = point_charge(strength: 1 / (i - 4))
    }
}
"""
    batched, runs = _compiled("s.hair", True, text)
    assert runs == [False]
    per_iteration, _ = _compiled("s.hair", False, text)
    assert batched == per_iteration
    codes = [d[1] for d in batched[2]]
    assert len(codes) == len(set(codes)) == 2, batched[2]


def test_a_nested_count_that_varies_is_given_back():
    """GIVEN a nested repeat whose count is the outer index WHEN compiled THEN the batch gave it
    back (its iterations are not a grid) and the result is the same."""
    text = """style s {
    seed = 3
    repeat 4 as i { repeat i as j { field f = point_charge(strength: uniform(j, j + i + 1)) } }
}
"""
    assert _same_both_ways("s.hair", text)[0] is False


def test_an_expression_the_batch_does_not_know_is_given_back(monkeypatch):
    """GIVEN a batch that does not know one kind of expression (as a kind added to the language
    later would be) WHEN a repeat body holds one THEN the repeat is given back and compiles as
    iteration by iteration."""
    from hairc.compiler import ast, repeats

    monkeypatch.delitem(repeats._VALUE, ast.Unary)
    text = "style s { repeat 3 as i { field f = point_charge(strength: -i) } }"
    assert _same_both_ways("s.hair", text) == [False]


@pytest.mark.parametrize(("outer", "batched"), [(50, True), (100, False)])
def test_the_primitive_limit_is_checked_as_iteration_by_iteration(outer, batched):
    """GIVEN nested repeats of 60 fields each: 50 of them (3,000 primitives) and 100 (6,000,
    where the per-iteration evaluation's check at a nested repeat, the fields so far and all
    that repeat makes, goes over the 10,000 limit at the 67th) WHEN compiled THEN batched the
    first, given back the second (whose nested repeats are then batched one by one until the
    limit stops the style), and the same both ways."""
    text = f"style s {{ repeat {outer} {{ repeat 60 {{ field f = point_charge() }} }} }}"
    assert _same_both_ways("s.hair", text)[0] is batched


# ---------------------------------------------------------------- generated repeat bodies
# plain numbers, mostly well formed (a batch that runs to its end), and now and then anything
# (mismatched units, draws of a wrong range, divisions by zero: a batch given back)
PLAIN_ATOMS = ["i", "j", "x", "0", "1", "2.5", "-3", "50%", "uniform(0, 1)", "normal(0, 2)",
               "sin(30deg * i)", "cos(i * 1rad + 1rad)", "(i - 2)"]  # fmt: skip
PLAIN = st.recursive(
    st.sampled_from(PLAIN_ATOMS),
    lambda inner: st.one_of(
        st.builds(lambda a, o, b: f"({a} {o} {b})", inner, st.sampled_from("+-*/"), inner),
        st.builds(lambda a: f"-{a}", inner),
        st.builds(lambda f, a: f"{f}({a})", st.sampled_from(["sin", "cos", "abs", "+"]), inner),
        st.builds(lambda a: f"sqrt(abs({a}))", inner),
        st.builds(lambda f, a, b: f"{f}({a}, {b})", st.sampled_from(["min", "max"]), inner, inner),
        st.builds(lambda a: f"uniform({a}, 5)", inner),
        st.builds(lambda a: f"normal({a}, 1)", inner),
    ),
    max_leaves=5,
)
ANY_ATOMS = ["1cm", "2mm", "30deg", "0.5rad", "true", "(1, 2, 3)", "v", "uniform(1cm, 2cm)",
             "normal(1mm, 0.1mm)", "y"]  # fmt: skip
ANYTHING = st.recursive(
    st.one_of(st.sampled_from(ANY_ATOMS), PLAIN),
    lambda inner: st.one_of(
        st.builds(lambda a, o, b: f"({a} {o} {b})", inner, st.sampled_from("+-*/"), inner),
        st.builds(lambda a: f"-{a}", inner),
        st.builds(lambda f, a: f"{f}({a})", st.sampled_from(["sin", "sqrt", "abs", "norm"]), inner),
        st.builds(
            lambda f, a, b: f"{f}({a}, {b})", st.sampled_from(["max", "uniform"]), inner, inner
        ),
        st.builds(lambda a, b: f"normal(mean: {a}, std: {b})", inner, inner),
        st.builds(lambda a, b, c: f"({a}, {b}, {c})", inner, inner, inner),
    ),
    max_leaves=5,
)
NUMBERS = st.one_of(PLAIN, PLAIN, PLAIN, PLAIN, PLAIN, PLAIN, ANYTHING)
VECTORS = st.one_of(
    st.builds(lambda a, b, c: f"({a}, {b}, {c}) * 1cm", PLAIN, PLAIN, PLAIN),
    st.builds(lambda a, b: f"v + ({a}, 0, {b}) * 1mm", PLAIN, PLAIN),
    st.builds(lambda a: f"-v / ({a})", PLAIN),
    st.builds(lambda a: f"({a}) * (v - (0, 1cm, 0))", PLAIN),
    st.just("v"),
    ANYTHING,
)


@st.composite
def _field(draw) -> str:
    kind = draw(st.sampled_from(["charge", "current", "falloff"]))
    strength = draw(NUMBERS)
    if kind == "charge":
        return f"point_charge(strength: {strength}, transform: translate({draw(VECTORS)}))"
    if kind == "current":
        return (
            f"linear_current(length: ({draw(PLAIN)}) * 1mm + 3cm, strength: {strength}, "
            f"transform: look_at(position: {draw(VECTORS)}, target: {draw(VECTORS)}))"
        )
    outer = f"2cm + abs({strength}) * 1mm"
    return f"point_charge(strength: {strength}, falloff: smooth(r0: 1cm, r1: {outer}))"


@st.composite
def _body(draw, depth: int) -> str:
    lines = [f"let v = {draw(VECTORS)}"] if draw(st.booleans()) else []
    for _ in range(draw(st.integers(1, 4))):
        what = draw(st.sampled_from(["let", "field", "repeat"] if depth < 2 else ["let", "field"]))
        if what == "let":
            lines.append(f"let {draw(st.sampled_from(['x', 'y']))} = {draw(NUMBERS)}")
        elif what == "field":
            lines.append(f"field {draw(st.sampled_from(['a', 'b']))} = {draw(_field())}")
        else:
            count = draw(
                st.sampled_from(["2", "3", "0", "1 + 1", "floor(x)", "i", "uniform(1, 2)"])
            )
            lines.append(f"repeat {count} as j {{\n{draw(_body(depth + 1))}\n}}")
    return "\n".join(lines)


@st.composite
def _scripts(draw) -> str:
    seed = draw(st.sampled_from(["seed = 7", "seed = 8", "seed = 9", ""]))
    outer = draw(st.integers(0, 6)) if draw(st.booleans()) else draw(st.integers(1, 6))
    return (
        f"style s {{\n{seed}\nlet x = 2\nlet j = 0.5\nlet v = (1cm, 2cm, 3cm)\n"
        f"repeat {outer} as i {{\n{draw(_body(1))}\n}}\n}}\n"
    )


@settings(max_examples=150, deadline=None)
@given(_scripts())
def test_generated_repeats_compile_the_same_both_ways(text):
    """GIVEN generated repeat bodies (lets, fields, nested repeats; arithmetic of numbers,
    lengths, angles and vectors, mismatched units, divisions by zero, draws, named-argument
    calls, transforms, falloffs) WHEN compiled both ways THEN the same trees, IR and
    diagnostics."""
    _same_both_ways("gen.hair", text)
