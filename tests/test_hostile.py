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


def test_a_nul_character_in_a_path_is_a_diagnostic(tmp_path):
    """GIVEN an import, a mesh and a sweep whose path strings hold a NUL character (found by
    the fuzz campaign: os.stat raised ValueError) WHEN checked and compiled to IR THEN each
    is a positioned diagnostic that names the NUL, exit 1."""
    bodies = [
        'import "modules/a\0b.hair"\nstyle s {}\n',
        'style s { head = mesh("he\0ad.obj") }\n',
        'style s { sweep = curves("c\0.data") }\n',
    ]
    for k, body in enumerate(bodies):
        target = script(tmp_path, body, f"n{k}.hair")
        for command in ("check", "ir"):
            code, _, err = run(command, target)
            assert code == 1 and "NUL character" in err and f"n{k}.hair:" in err, err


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


# ---------------------------------------------------------------- 1. no command loses data
def test_no_command_writes_over_its_own_inputs(tmp_path):
    """GIVEN a script importing a module and naming a sweep WHEN build, ir, render or viz is
    pointed at the script, the import or the sweep, or at another script THEN it refuses with
    exit 2 before any work, and every file keeps its bytes."""
    (tmp_path / "lib.hair").write_text("let long = 20cm\n")
    run("build", "stdlib:bob", "--hairs", "20", "-o", str(tmp_path / "guide.hair"))
    main_script = script(
        tmp_path,
        'import "lib.hair"\nstyle s {\n hairs = 20\n length = lib.long\n'
        ' sweep = curves("guide.hair")\n}\n',
    )
    other = script(tmp_path, "style o { hairs = 5 }\n", "other.hair")
    before = {p: p.read_bytes() for p in tmp_path.iterdir()}
    for target in (main_script, str(tmp_path / "lib.hair"), str(tmp_path / "guide.hair"), other):
        for command in ("build", "ir", "render", "viz"):
            argv = [command, main_script, "-o", target]
            if command == "viz":
                argv.insert(1, "lengths")
            code, _, err = run(*argv)
            assert code == 2 and "refusing to write" in err, (argv, err)
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == before
    out = tmp_path / "fresh.hair"  # a new .hair output is cyHair, and may be rewritten
    assert run("build", main_script, "-o", str(out))[0] == 0
    assert out.read_bytes()[:4] == b"HAIR"
    assert run("build", main_script, "-o", str(out))[0] == 0


def test_standard_output_takes_text_only(tmp_path):
    code, text, _ = run("ir", "stdlib:bob", "-o", "-")
    assert code == 0 and text.startswith("{")
    for command in (["build"], ["render"], ["viz", "field"]):
        code, _, err = run(*command, "stdlib:bob", "-o", "-")
        assert code == 2 and "binary" in err


# ---------------------------------------------------------------- 8. the exit-code contract
def _commands(file: str, out: Path) -> dict[str, list[str]]:
    return {
        "check": ["check", file],
        "ir": ["ir", file],
        "fmt": ["fmt", "--check", file],
        "build": ["build", file, "-o", str(out / "x.glb")],
        "render": ["render", file, "-o", str(out / "x.png")],
        "viz": ["viz", "lengths", file, "-o", str(out / "v.png")],
    }


@pytest.mark.parametrize("command", ["check", "ir", "fmt", "build", "render", "viz"])
def test_the_exit_code_contract_holds_in_every_command(tmp_path, command):
    """GIVEN each command WHEN given a missing file, a script with an error, wrong command-line
    values, or an output folder that does not exist THEN the exit codes are the README's: 1 for
    the script and its files, 2 for the command line, 3 for the runtime's outputs."""
    bad = script(tmp_path, "style s { hairs = 10cm }\n", "bad.hair")
    assert run(*_commands(str(tmp_path / "missing.hair"), tmp_path)[command])[0] == 1
    assert run(*_commands(bad, tmp_path)[command])[0] == 1
    argv = _commands("stdlib:bob", tmp_path)[command]
    assert run(*argv, "--bogus")[0] == 2
    if command != "fmt":
        for wrong in (["--seed", "-1"], ["--hairs", "0"], ["--set", "garbage"],
                      ["--set", "hairs=abc"], ["--set", "fields.nosuch.strength=2"]):  # fmt: skip
            code, _, err = run(*argv, *wrong)
            assert code == 2, (argv, wrong, err)
    if command in ("build", "render", "viz"):
        nowhere = [a.replace(str(tmp_path), str(tmp_path / "no" / "such")) for a in argv]
        code, _, err = run(*nowhere)
        assert code == 3 and "does not exist" in err
    if command == "build":
        assert run(*argv, "--format", "bogus")[0] == 2
    if command == "render":
        code, _, err = run("render", "stdlib:bob", "-o", str(tmp_path / "x.jpg"))
        assert code == 3 and ".jpg" in err  # refused before any work


# ---------------------------------------------------------------- 12. promises the docs make
def test_a_module_of_lets_passes_check(tmp_path):
    path = script(tmp_path, "let parting = 12deg\nlet long = 30cm\n", "lib.hair")
    assert run("check", path)[0] == 0
    code, _, err = run("ir", path)
    assert code == 1 and "declares no style" in err


def test_check_reads_the_files_a_script_names(tmp_path):
    """GIVEN scripts naming a mesh with no scalp, an empty strand file and a truncated one
    WHEN checked THEN check fails (exit 1) at the string that names the file, as build would."""
    (tmp_path / "box.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    (tmp_path / "empty.data").write_bytes(b"\0\0\0\0")
    (tmp_path / "cut.data").write_bytes(b"\x05\0\0\0\x03\0\0\0")
    cases = {
        'head = mesh("box.obj")': "no scalp",
        'sweep = curves("empty.data")': "no strand",
        'sweep = curves("cut.data")': "USC",
    }
    for line, words in cases.items():
        path = script(tmp_path, f"style s {{\n    {line}\n}}\n", "probe.hair")
        code, _, err = run("check", path)
        assert code == 1 and words in err and "probe.hair:2:" in err, err


def test_a_set_into_a_missing_field_or_a_wrong_index_says_so():
    """GIVEN --set paths into a field the style lacks, an index into a field that is one
    primitive, and a list field without an index WHEN checked THEN each names what is wrong
    (not a constructor's arguments), exit 2."""
    cases = {
        ("stdlib:bob", "fields.nosuch.strength=1"): "has no field 'nosuch'",
        ("stdlib:bob", "fields.gravit.strength=1"): "did you mean 'gravity'",
        ("stdlib:bob", "fields.gravity.3.strength=1"): "one primitive, not a list",
        ("stdlib:rollers", "fields.roller.strength=1"): "a list of 273 primitives",
        ("stdlib:rollers", "fields.roller.300.strength=1"): "has 273 items",
        ("stdlib:bob", "regions.nowhere.share=50%"): "has no region 'nowhere'",
    }
    for (target, setting), words in cases.items():
        code, _, err = run("check", target, "--set", setting)
        assert code == 2 and words in err and "()" not in err.splitlines()[0], err


def test_fmt_checks_the_standard_library_and_never_rewrites_it():
    assert run("fmt", "--check", "stdlib:default")[0] == 0


def test_a_wrong_picture_name_fails_before_the_hair_grows(tmp_path):
    start = time.perf_counter()
    code, _, err = run("render", "stdlib:rollers", "-o", str(tmp_path / "out.jpg"))
    assert code == 3 and ".jpg" in err
    assert time.perf_counter() - start < 2.0  # growing 273 rollers' hair takes far longer
