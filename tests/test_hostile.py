"""Hostile input, class by class (issue 9): each class gets a clear diagnostic and a stable exit
code, fast, never a traceback, a hang or a lost file."""

from __future__ import annotations

import contextlib
import io
import json
import os
import time
from pathlib import Path

import pytest

from hairc.cli import main
from hairc.compiler.parse import MAX_NESTING


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    assert "Traceback" not in err.getvalue()
    return code, out.getvalue(), err.getvalue()


def script(tmp_path: Path, text: str, name: str = "s.hair") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


# ---------------------------------------------------------------- 2. deep nesting
DEEP = {
    "brackets": lambda n: "style s { length = " + "(" * n + "1cm" + ")" * n + " }",
    "signs": lambda n: "style s { length = " + "-" * n + "1cm }",
    "operators": lambda n: "style s { length = 1cm" + " + 1mm" * n + " }",
    "blocks": lambda n: "style s {" + " render {" * n + "}" * n + " }",
}


@pytest.mark.parametrize("kind", DEEP)
@pytest.mark.parametrize("command", [["check"], ["ir"], ["fmt", "--check"]])
def test_nesting_beyond_the_limit_is_an_error_in_every_pass(tmp_path, kind, command):
    """GIVEN brackets, signs, operators or blocks nested far past the limit (3000 levels), and
    just within it WHEN checked, compiled or formatted THEN past the limit it is E0109 with
    exit 1, within it no pass fails for the depth."""
    code, _, err = run(*command, script(tmp_path, DEEP[kind](3000)))
    assert code == 1 and "[E0109]" in err
    code, _, err = run(*command, script(tmp_path, DEEP[kind](MAX_NESTING - 4)))
    assert "[E0109]" not in err
    if kind != "blocks":  # nested render blocks hold unknown settings: a plain error
        assert code in (0, 1) and "error" not in err


def test_nesting_in_a_set_value_is_an_error(tmp_path):
    code, _, err = run("check", "stdlib:bob", "--set", "pliability=" + "(" * 500 + "1" + ")" * 500)
    assert "[E0109]" in err and code in (1, 2)


# ---------------------------------------------------------------- 3. huge numbers
@pytest.mark.parametrize(
    "body, word",
    [
        ("length = 1e308m", "max_steps"),
        ("length = 50cm\n step = 1e-300mm", "max_steps"),
        ("field c = comb(length: 1e300m * 1e300)", "too large"),
        ("field d = point_charge(transform: look_at(position: (-1.7e308m, 0, 0), "
         "target: (1.7e308m, 0, 0)))", "too far apart"),
        ("hairs = 1e400", "too large"),
    ],
)  # fmt: skip
def test_huge_numbers_get_a_budget_or_range_error(tmp_path, body, word):
    """GIVEN lengths, steps and transforms that overflow the budget arithmetic WHEN checked
    THEN each is a positioned error (E0506, E0307, E0108) naming it, exit 1."""
    code, _, err = run("check", script(tmp_path, f"style s {{\n {body}\n}}\n"))
    assert code == 1 and word in err, err


def test_a_huge_length_in_an_ir_file_is_a_budget_error(tmp_path):
    """GIVEN a saved IR whose length is 1e300 m (valid JSON, finite) WHEN built THEN the
    runtime's step budget names it (exit 3), with no overflow."""
    code, text, _ = run("ir", "stdlib:bob", "--hairs", "50")
    data = json.loads(text)
    data["length"] = {"kind": "fixed", "length": 1e300}
    for region in data["regions"]:
        region["length"] = None
    path = tmp_path / "huge.ir.json"
    path.write_text(json.dumps(data))
    code, _, err = run("build", str(path), "-o", str(tmp_path / "x.glb"))
    assert code == 3 and "max_steps" in err and "[E9002]" in err


# ---------------------------------------------------------------- 4. files that are no files
def test_devices_pipes_and_directories_are_refused_before_reading(tmp_path):
    """GIVEN an import of /dev/zero, a directory as the mesh, a FIFO as the sweep, and a
    directory or a FIFO as the script WHEN checked THEN each is refused at once (no read
    without bound, no blocking) with what it is, exit 1."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    (tmp_path / "adir").mkdir()
    cases = [
        (script(tmp_path, 'import "/dev/zero"\nstyle s {}\n', "a.hair"), "not a regular file"),
        (script(tmp_path, 'style s { head = mesh("adir") }\n', "b.hair"), "is a directory"),
        (script(tmp_path, 'style s { sweep = curves("pipe", format: tfx) }\n', "c.hair"),
         "not a regular file"),
        (str(tmp_path / "adir"), "is a directory"),
        (str(fifo), "not a regular file"),
    ]  # fmt: skip
    for target, words in cases:
        start = time.perf_counter()
        code, _, err = run("check", target)
        assert code == 1 and words in err, err
        assert time.perf_counter() - start < 5


def test_a_cyhair_file_is_named_as_such_not_read_as_a_script(tmp_path):
    out = tmp_path / "strands.hair"
    assert run("build", "stdlib:bob", "--hairs", "50", "-o", str(out), "--format", "cyhair")[0] == 0
    for command in (["check"], ["fmt", "--check"]):
        code, _, err = run(*command, str(out))
        assert code == 1 and "cyHair strand file" in err


# ---------------------------------------------------------------- 5. blow-ups before the limit
@pytest.mark.parametrize(
    "body",
    [
        "repeat 1000 { repeat 1000 { field f = point_charge() } }",
        "repeat 300 { repeat 300 { field f = point_charge() } }",
        "repeat 5000 { field a = point_charge()  field b = comb(length: 1cm)\n"
        "  field c = point_charge() }",
    ],
)
def test_every_repeat_limit_is_reached_at_once(tmp_path, body):
    """GIVEN nested repeats (their counts multiply) and repeats of many fields WHEN checked
    THEN the repeat or primitive limit (E0506) is reported before expanding, in well under a
    second."""
    path = script(tmp_path, f"style s {{ {body} }}\n")
    start = time.perf_counter()
    code, _, err = run("check", path)
    assert code == 1 and "[E0506]" in err
    assert time.perf_counter() - start < 0.5


# ---------------------------------------------------------------- 6. deep but acyclic lets
def test_a_long_chain_of_lets_compiles_and_a_cycle_is_named(tmp_path):
    """GIVEN 500 lets each defined by the one before WHEN compiled THEN the style has the
    summed length; a three-let cycle is still E0211, at the name that closes it."""
    lines = ["let a0 = 1cm", *[f"let a{i} = a{i - 1} + 1mm" for i in range(1, 500)]]
    code, text, _ = run("ir", script(tmp_path, "\n".join(lines) + "\nstyle s { length = a499 }\n"))
    assert code == 0
    assert abs(json.loads(text)["length"]["length"] - 0.509) < 1e-9
    cycle = "let a = b\nlet b = c + 1\nlet c = a * 2\nstyle s { hairs = a }\n"
    code, _, err = run("check", script(tmp_path, cycle, "cycle.hair"))
    assert code == 1 and "[E0211]" in err and "cycle.hair:3:9" in err


# ---------------------------------------------------------------- 10. error floods
def test_an_error_flood_is_linear_and_capped(tmp_path):
    """GIVEN 9,000 errors WHEN checked THEN the report shows 50 in full and counts the rest,
    in a few seconds, with its lines kept short."""
    body = "".join(f" field f{i} = nosuch{i % 7}()" for i in range(9000))
    start = time.perf_counter()
    code, _, err = run("check", script(tmp_path, f"style s {{{body} }}\n"))
    assert code == 1 and time.perf_counter() - start < 15
    assert err.count("[E0401]") == 50 and "and 8950 more errors" in err
    assert max(len(line) for line in err.splitlines()) < 200


# ---------------------------------------------------------------- 11. messages that mislead
def test_a_unit_apart_from_its_number_is_named_where_it_is(tmp_path):
    code, _, err = run(
        "check", script(tmp_path, "style s {\n    length = 10 cm\n    hairs = 5\n}\n")
    )
    assert code == 1 and "s.hair:2:17" in err and "10cm" in err


def test_a_byte_order_mark_is_no_part_of_the_script(tmp_path):
    path = tmp_path / "bom.hair"
    path.write_bytes(b"\xef\xbb\xbfstyle s { hairs = 5 }\n")
    assert run("check", str(path))[0] == 0


def test_full_width_digits_are_no_number(tmp_path):
    code, _, err = run("check", script(tmp_path, "style s { hairs = １０ }\n"))
    assert code == 1 and "[E0101]" in err
