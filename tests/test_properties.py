"""Property tests: whatever a user types, check/ir/fmt answer with exit 0 or 1 and a
diagnostic, never a traceback; fmt is idempotent and IR-preserving on generated scripts."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from golden_runner import cases
from hairc.cli import main
from hairc.compiler.fmt import format_source
from hairc.compiler.pipeline import compile_target
from hairc.ir import to_json

TOKENS = [
    "style", "s", "{", "}", "(", ")", "[", "]", ",", ":", "=", ".", "+", "-", "*", "/",
    "let", "import", "region", "field", "repeat", "as", "extends", "hairs", "length", "step",
    "render", "camera", "front", "seed", "1", "0", "2.5cm", "30deg", "50%", "1e9m", "#ff00aa",
    '"x.obj"', "point_charge", "uniform_field", "strength", "falloff", "smooth", "r0", "r1",
    "helix", "magnitude", "period", "curl", "cluster", "bsp", "cut", "normal", "uniform",
    "normal", "sqrt", "min", "\n", "//c\n", "/*", "*/", "#", '"', "@", "10furlong", "none",
]  # fmt: skip

VALID = [p for p in cases() if p.stem.startswith("ok_")]


def _run(argv: list[str], text: str, tmp: Path) -> tuple[int, str]:
    f = tmp / "fuzz.hair"
    f.write_text(text, encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*argv, str(f)])
    return code, err.getvalue()


def _never_crashes(text: str, tmp: Path) -> None:
    for argv in (["check"], ["ir"], ["fmt", "--check"]):
        code, err = _run(argv, text, tmp)
        assert code in (0, 1), (argv, code, err)
        assert "Traceback" not in err
        if code == 1 and argv != ["fmt", "--check"]:
            assert "error:" in err


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_random_token_sequences_never_crash(tmp_path: Path, tokens: list[str]) -> None:
    """GIVEN any sequence of language tokens WHEN check, ir and fmt run on it THEN each exits 0
    or 1, never with a traceback, and a failure carries a diagnostic."""
    _never_crashes(" ".join(tokens), tmp_path)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.sampled_from(VALID),
    st.integers(min_value=0, max_value=10_000),
    st.sampled_from(["delete", "insert", "replace", "duplicate"]),
    st.sampled_from(TOKENS + list("{}()[],:=.+-*/#\"'\\ \n0123456789abcxyz")),
)
def test_mutated_valid_scripts_never_crash(
    tmp_path: Path, case: Path, where: int, how: str, token: str
) -> None:
    """GIVEN a valid golden script with one random edit WHEN check, ir and fmt run THEN each
    exits 0 or 1 and never prints a traceback."""
    text = case.read_text(encoding="utf-8")
    i = where % (len(text) + 1)
    j = min(len(text), i + 1 + where % 7)
    if how == "delete":
        text = text[:i] + text[j:]
    elif how == "insert":
        text = text[:i] + token + text[i:]
    elif how == "replace":
        text = text[:i] + token + text[j:]
    else:
        text = text[:i] + text[i:j] + text[i:]
    _never_crashes(text, tmp_path)


NUMBERS = st.sampled_from(["1", "2.5", "0.1", "3", "7"])
LENGTHS = st.builds(lambda n, u: n + u, NUMBERS, st.sampled_from(["mm", "cm"]))
LEN_EXPR = st.recursive(
    LENGTHS,
    lambda inner: st.one_of(
        st.builds(lambda a, b: f"{a} + {b}", inner, inner),
        st.builds(lambda a, n: f"({a}) * {n}", inner, NUMBERS),
        st.builds(lambda a: f"max({a}, 1cm)", inner),
    ),
    max_leaves=6,
)


@st.composite
def scripts(draw) -> str:
    lines = ["style gen {", "  step = 5mm", "  max_steps = 20000"]
    lines.append(f"  hairs = {draw(st.integers(1, 5000))}")
    lines.append(f"  length = {draw(LEN_EXPR)}  // a comment")
    if draw(st.booleans()):
        lines.append(f"  pliability = {draw(st.floats(0, 1)):.3f}")
    for k in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(["point_charge()", "comb(length: 2cm)",
                                     "uniform_field(direction: (0, -1, 0))"]))  # fmt: skip
        lines.append(f"  field f{k} = {kind}")
    if draw(st.booleans()):
        lines.append("  render { camera = " + draw(st.sampled_from(["front", "back"])) + " }")
    if draw(st.booleans()):
        lines.append(
            f"  repeat {draw(st.integers(0, 4))} as i"
            " { field r = point_charge(strength: i * 0.5) }"
        )
    lines.append("}")
    return "\n".join(lines) + "\n"


@settings(max_examples=80, deadline=None)
@given(scripts())
def test_fmt_is_idempotent_and_ir_preserving_on_generated_scripts(text: str) -> None:
    """GIVEN a generated valid script WHEN formatted THEN formatting again changes nothing and
    the IR is the same before and after."""
    before = compile_target("gen.hair", text=text)
    assert before.ok, before.diagnostics
    once, _ = format_source(text)
    assert once is not None
    assert format_source(once)[0] == once
    after = compile_target("gen.hair", text=once)
    assert to_json(after.style) == to_json(before.style)
