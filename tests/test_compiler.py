"""Compiler properties beyond the goldens: determinism, draw streams, limits, the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from hairc import ir
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.compiler.resolve import MAX_IMPORTS, MAX_SOURCE_BYTES, stdlib_names
from hairc.ir import to_json


def _style(text: str, **kw) -> ir.Style:
    result = compile_target("t.hair", text=text, **kw)
    assert result.ok, result.diagnostics
    assert result.style is not None
    return result.style


def _codes(text: str, **kw) -> list[str]:
    return [d.code for d in compile_target("t.hair", text=text, **kw).diagnostics]


def test_ir_is_deterministic_and_seeded() -> None:
    """GIVEN a script with random draws WHEN compiled twice THEN the IR text is identical;
    WHEN the seed changes THEN the draws change."""
    text = "style s { seed = 5 \n repeat 4 { field r = point_charge(strength: uniform(-1, 1)) } }"
    a = to_json(_style(text))
    assert a == to_json(_style(text))
    b = to_json(_style(text, settings=["seed=6"]))
    assert a != b


def test_draws_do_not_reshuffle_when_a_statement_is_added() -> None:
    """GIVEN a style with a random primitive WHEN another random primitive is added before it
    THEN the first primitive's drawn strength is unchanged (independent streams)."""
    one = _style("style s { field a = point_charge(strength: uniform(0, 1)) }")
    two = _style(
        "style s { field z = comb(length: uniform(1cm, 2cm))\n"
        " field a = point_charge(strength: uniform(0, 1)) }"
    )
    s1 = next(p for p in one.primitives if p.name == "a").strength
    s2 = next(p for p in two.primitives if p.name == "a").strength
    assert s1 == s2
    assert 0 <= s1 < 1


def test_draws_follow_their_distribution() -> None:
    """GIVEN 2000 draws of normal(10cm, 1cm) and uniform(0, 1) WHEN compiled THEN their means
    and spreads match the distributions (a real check that draws are random, not constant)."""
    s = _style(
        "style s { repeat 2000 { field n = comb(length: normal(10cm, 1cm) + 10cm)\n"
        " field u = point_charge(strength: uniform(0, 1)) } }"
    )
    lengths = [p.length for p in s.primitives if p.name.startswith("n.")]
    strengths = [p.strength for p in s.primitives if p.name.startswith("u.")]
    mean = sum(lengths) / len(lengths)
    std = math.sqrt(sum((x - mean) ** 2 for x in lengths) / len(lengths))
    assert abs(mean - 0.2) < 0.0015 and abs(std - 0.01) < 0.0015
    assert abs(sum(strengths) / 2000 - 0.5) < 0.03 and min(strengths) >= 0 and max(strengths) < 1


def test_units_are_si_in_the_ir() -> None:
    """GIVEN lengths and angles in mixed units WHEN lowered THEN the IR holds metres and
    radians, and unit algebra composes (1/2cm is 50 per metre)."""
    s = _style(
        "style s { step = 2mm \n length = 1m - 25cm \n curl = helix(magnitude: 5mm, period: 2cm)\n"
        " field c = linear_current(length: 10cm, twist: 90deg) }"
    )
    assert s.step == ir.FixedStep(0.002)
    assert s.length == ir.FixedLength(0.75)
    assert math.isclose(s.curl.x.P0, 50.0) and math.isclose(s.curl.x.A, 0.005)
    assert math.isclose(s.curl.y.phi0, -math.pi / 2)
    assert math.isclose(s.primitives[0].twist, math.pi / 2)


def test_transforms_are_rigid_matrices() -> None:
    """GIVEN rotate, euler and look_at WHEN lowered THEN each matrix is rigid (orthonormal
    rotation part) and look_at's local +z points from the position to the target."""
    s = _style(
        "style s { field a = comb(length: 1cm, transform: rotate(axis: (1, 1, 0), angle: 33deg))\n"
        " field b = comb(length: 1cm, transform: euler(x: 10deg, y: 20deg, z: 30deg))\n"
        " field c = comb(length: 1cm,"
        " transform: look_at(position: (0, 1m, 0), target: (1m, 1m, 0))) }"
    )
    for p in s.primitives:
        m = p.transform
        rot = [[m[4 * r + c] for c in range(3)] for r in range(3)]
        for i in range(3):
            for j in range(3):
                dot = sum(rot[k][i] * rot[k][j] for k in range(3))
                assert math.isclose(dot, 1.0 if i == j else 0.0, abs_tol=1e-12)
    c = s.primitives[2].transform
    assert (c[2], c[6], c[10]) == pytest.approx((1.0, 0.0, 0.0))
    assert (c[3], c[7], c[11]) == pytest.approx((0.0, 1.0, 0.0))


def test_every_default_is_explicit() -> None:
    """GIVEN the empty style WHEN lowered THEN every IR field has a value (the default scalp
    region, lights, a camera), and primitives' domains list every region."""
    s = _style("style s { field g = point_charge() }")
    assert [r.name for r in s.regions] == ["scalp"]
    assert s.render.lights and s.render.camera.preset == "three_quarter"
    assert s.primitives[0].domain == ("scalp",)
    data = json.loads(to_json(s))
    assert data["version"] == ir.IR_VERSION


def test_canonical_json_is_sorted_and_fixed() -> None:
    """GIVEN an IR WHEN printed THEN keys are sorted at every level and floats use the fixed
    12-significant-digit format."""
    text = to_json(_style("style s { length = 1cm / 3 }"))

    def check(node):
        if isinstance(node, dict):
            assert list(node) == sorted(node)
            for v in node.values():
                check(v)
        elif isinstance(node, list):
            for v in node:
                check(v)

    check(json.loads(text))
    assert '"length": 0.00333333333333' in text


def test_import_limit(tmp_path: Path) -> None:
    """GIVEN a chain of more modules than the import limit WHEN compiled THEN E0207 names the
    limit (no hang, no recursion error)."""
    n = MAX_IMPORTS + 5
    for i in range(n):
        (tmp_path / f"m{i}.hair").write_text(f'import "m{i + 1}.hair"\n' if i + 1 < n else "")
    (tmp_path / "main.hair").write_text('import "m0.hair"\nstyle s {}\n')
    codes = [d.code for d in compile_target(str(tmp_path / "main.hair")).diagnostics]
    assert "E0207" in codes


def test_source_size_limit_and_unreadable_files(tmp_path: Path) -> None:
    """GIVEN a script over the size limit, a missing file and a non-UTF-8 file WHEN checked
    THEN E0209 and E0202 are reported."""
    big = tmp_path / "big.hair"
    big.write_text("// x\n" * (MAX_SOURCE_BYTES // 5 + 10))
    assert [d.code for d in compile_target(str(big)).diagnostics] == ["E0209"]
    assert [d.code for d in compile_target(str(tmp_path / "none.hair")).diagnostics] == ["E0202"]
    binary = tmp_path / "bin.hair"
    binary.write_bytes(b"\xff\xfe\x00style")
    assert [d.code for d in compile_target(str(binary)).diagnostics] == ["E0202"]


def test_all_errors_are_reported_in_one_run() -> None:
    """GIVEN a script with errors in five different statements WHEN checked THEN all five are
    reported, in source order."""
    codes = _codes(
        "style s {\n hairs = 0\n step = 1deg\n field f = comb()\n pliability = 2\n"
        " render { camra = front }\n}"
    )
    assert codes == ["E0503", "E0304", "E0403", "E0503", "E0501"]


def test_step_budget_names_the_limit() -> None:
    """GIVEN a length that needs more steps than max_steps WHEN checked THEN E0506 names it."""
    result = compile_target("t.hair", text="style s { length = 5m \n step = 1mm }")
    assert [d.code for d in result.diagnostics] == ["E0506"]
    assert "max_steps" in result.diagnostics[0].message


def test_stdlib_styles_compile() -> None:
    """GIVEN the standard library WHEN each style is checked THEN it compiles with no error."""
    names = stdlib_names()
    assert len(names) >= 2
    for name in names:
        result = compile_target(f"stdlib:{name}")
        assert result.ok, (name, result.diagnostics)


def test_cli_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """GIVEN good and bad scripts and a bad command line WHEN hairc runs THEN it exits 0, 1
    and 2 as documented, and `ir -o` writes the file."""
    good = tmp_path / "good.hair"
    good.write_text("style g {}\n")
    bad = tmp_path / "bad.hair"
    bad.write_text("style b { hairs = -1 }\n")
    assert main(["check", str(good)]) == 0
    assert main(["check", str(good), str(bad)]) == 1
    assert main(["frobnicate"]) == 2
    assert main(["ir", str(good), "--hairs", "many"]) == 2
    out = tmp_path / "g.json"
    assert main(["ir", str(good), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["name"] == "g"
    assert main(["ir", str(good), "-o", str(tmp_path / "no" / "such" / "dir.json")]) == 3
    assert main(["styles"]) == 0
    assert "stdlib:default" in capsys.readouterr().out


def test_version_starts_fast() -> None:
    """GIVEN the installed CLI WHEN `hairc --version` runs in a fresh interpreter THEN it
    prints the version (start-up time is measured in bench/compile.py)."""
    out = subprocess.run(
        [sys.executable, "-m", "hairc.cli", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.startswith("hairc ")


def test_a_command_ending_the_process_at_once_flushes_its_output(capsys) -> None:
    """GIVEN a command whose process ends without the interpreter's teardown (cli._exit_now)
    WHEN it prints 160 KB into a pipe (the rollers' IR: block-buffered, the last of it
    still in the buffer at the end), and one fails THEN the pipe gets every byte the command
    prints in-process, and the exit codes are the commands' own."""
    from hairc.cli import main

    assert main(["ir", "stdlib:rollers"]) == 0
    expected = capsys.readouterr().out
    done = subprocess.run([sys.executable, "-m", "hairc.cli", "ir", "stdlib:rollers"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0 and len(expected) > 100_000
    assert done.stdout == expected
    failed = subprocess.run([sys.executable, "-m", "hairc.cli", "check", "no-such-file.hair"],
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert failed.returncode == 1 and "no-such-file.hair" in failed.stderr


def test_the_grammars_own_example_compiles(tmp_path: Path) -> None:
    """GIVEN the example in the header comment of grammar/hair.lark WHEN compiled THEN it has no
    errors (the comment cannot drift from the language)."""
    grammar = Path(__file__).resolve().parents[1] / "src" / "hairc" / "grammar" / "hair.lark"
    lines = grammar.read_text(encoding="utf-8").splitlines()
    example = [ln[5:] for ln in lines if ln.startswith("//   ")]
    assert len(example) > 5
    script = tmp_path / "example.hair"
    script.write_text("\n".join(example) + "\n", encoding="utf-8")
    result = compile_target(str(script))
    assert result.ok, result.diagnostics
    assert len(result.style.primitives) > 12


def test_a_file_parses_once_a_process_while_its_text_stays():
    """GIVEN a script parsed once WHEN it is parsed again with the same text THEN the same
    (immutable) module comes back without parsing; an edited text is parsed anew, and a syntax
    error is reported every time (errors are never kept)."""
    from hairc.compiler import parse as parse_module
    from hairc.diagnostics import Diagnostics

    text = "style s {\n    hairs = 100\n}\n"
    first = parse_module.parse(text, "cache-test.hair", Diagnostics())
    assert first is not None
    assert parse_module.parse(text, "cache-test.hair", Diagnostics()) is first
    edited = parse_module.parse(text.replace("100", "200"), "cache-test.hair", Diagnostics())
    assert edited is not None and edited is not first
    assert parse_module.parse(text, "other.hair", Diagnostics()) is not first  # spans name it
    for _ in range(2):
        diags = Diagnostics()
        assert parse_module.parse("style s {\n    hairs = \n}\n", "bad.hair", diags) is None
        assert [d.code for d in diags.items] == ["E0102"]
    for k in range(parse_module.PARSED_KEPT + 5):  # bounded: the least recently used go
        parse_module.parse(f"let v{k} = {k}\n", "many.hair", Diagnostics())
    assert len(parse_module._PARSED) <= parse_module.PARSED_KEPT
    assert parse_module.parse(text, "cache-test.hair", Diagnostics()) is not first  # gone
    big = "let v = 1\n" * (parse_module.PARSED_KEPT_CHARS // 80 + 1)  # over an eighth: not kept
    assert parse_module.parse(big, "big.hair", Diagnostics()) is not None
    assert ("big.hair", big) not in parse_module._PARSED
    kept = sum(len(t) for _, t in parse_module._PARSED)
    assert kept == parse_module._parsed_chars <= parse_module.PARSED_KEPT_CHARS


def test_a_standard_module_is_parsed_once_a_machine(tmp_path, monkeypatch):
    """GIVEN an empty cache folder
    WHEN the standard components are compiled into a style, then again in what is a new
    process to the parser (nothing kept in memory), then once more with the stored file torn
    THEN the second compile parses nothing (its modules come from the disk) and gives the
    same IR; the torn file is parsed anew and stored again; a user's script is never stored
    and no temporary file is left."""
    from hairc.compiler import parse as parse_module

    monkeypatch.setenv("HAIRC_CACHE_DIR", str(tmp_path))
    parse_module._PARSED.clear()
    parsed: list[str] = []
    real = parse_module._parse

    def counting(text, file, diags):
        parsed.append(file)
        return real(text, file, diags)

    monkeypatch.setattr(parse_module, "_parse", counting)
    script = tmp_path / "mine.hair"
    script.write_text("style s {\n    use scalp(front: 40deg)\n    use drape(weight: 0.5)\n}\n")
    first = compile_target(str(script))
    assert first.ok, first.diagnostics
    assert "stdlib:components" in parsed
    stored = sorted((tmp_path / "parsed").iterdir())
    assert [f.suffix for f in stored] == [".pickle"] * len(stored) and stored
    parse_module._PARSED.clear()
    parsed.clear()
    again = compile_target(str(script))
    assert len(parsed) == 1 and not parsed[0].startswith("stdlib:")  # the user's script
    assert to_json(again.style) == to_json(first.style)
    for f in stored:
        f.write_bytes(f.read_bytes()[:50])  # torn
    parse_module._PARSED.clear()
    parsed.clear()
    torn = compile_target(str(script))
    assert "stdlib:components" in parsed and to_json(torn.style) == to_json(first.style)
    assert sorted(f.stat().st_size for f in (tmp_path / "parsed").iterdir()) == sorted(
        f.stat().st_size for f in stored
    ) and all(f.stat().st_size > 50 for f in stored)
    parse_module._PARSED.clear()
