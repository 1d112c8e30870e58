"""The IR as the contract: its JSON round trip, its validating reader, its version, the import
rule between compiler and runtime, and builds from a saved IR."""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import io
import json
import os
from pathlib import Path

import pytest

from golden_runner import GOLDEN
from hairc import codes, ir
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.compiler.resolve import stdlib_names

SRC = Path(__file__).resolve().parents[1] / "src" / "hairc"
OK_CASES = sorted(GOLDEN.glob("ok_*.hair"))


def _compiled(target: str, cwd: Path | None = None) -> ir.Style:
    with contextlib.chdir(cwd or Path.cwd()):
        result = compile_target(target)
    assert result.style is not None, result.diagnostics
    return result.style


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------- the shape and its version
def test_the_ir_version_names_its_shape() -> None:
    """GIVEN the IR's dataclasses and registries WHEN their shape is fingerprinted THEN the core
    is the shape that IR_VERSION names and every kind has its recorded digest: a change of shape
    cannot land without a new version, and a new kind is recorded (additive, same version)."""
    core, kinds = ir.shape_fingerprint()
    assert core == ir.IR_SHAPE, (
        f"the IR's shape changed (fingerprint {core}): raise IR_VERSION in src/hairc/ir/version.py "
        f"and set IR_SHAPE = {core!r}"
    )
    new = {k: v for k, v in kinds.items() if k not in ir.IR_KINDS}
    assert not new, f"new kinds: add to IR_KINDS in src/hairc/ir/version.py: {new}"
    changed = sorted(k for k, v in ir.IR_KINDS.items() if kinds.get(k) != v)
    assert not changed, (
        f"kinds changed or removed: {changed}: raise IR_VERSION and record the new digests "
        f"{ {k: kinds.get(k) for k in changed} }"
    )


def test_the_fingerprint_sees_a_new_kind_and_a_changed_field(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """GIVEN a registry with one more kind, then a core type with one more field WHEN
    fingerprinted THEN the first adds a kind digest and keeps the core; the second changes the
    core (the version test can fail)."""
    core, kinds = ir.shape_fingerprint()

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Extra(ir.Primitive):
        kind = "extra_for_test"
        code = 999

    monkeypatch.setitem(ir.PRIMITIVES._by_kind, "extra_for_test", Extra)
    core2, kinds2 = ir.shape_fingerprint()
    assert core2 == core and set(kinds2) - set(kinds) == {"primitive:extra_for_test"}

    @dataclasses.dataclass(frozen=True)
    class Collision2(ir.Collision):
        extra: float = 0.0

    from hairc.ir import codec

    original = codec._hints
    hints = {**original(ir.Style), "collision": Collision2}
    monkeypatch.setattr(codec, "_hints", lambda cls: hints if cls is ir.Style else original(cls))
    assert ir.shape_fingerprint()[0] != core


# ---------------------------------------------------------------- round trips
@pytest.mark.parametrize("case", OK_CASES, ids=[c.stem for c in OK_CASES])
def test_golden_ir_reads_back_equal(case: Path) -> None:
    """GIVEN a golden style compiled WHEN its canonical JSON is read back THEN the dataclasses
    are equal and print the same text."""
    style = _compiled(case.name, GOLDEN)
    text = ir.to_json(style)
    again = ir.from_json(text, "x.ir.json")
    assert again == style
    assert ir.to_json(again) == text


@pytest.mark.parametrize("name", stdlib_names())
def test_stdlib_ir_reads_back_equal(name: str) -> None:
    style = _compiled(f"stdlib:{name}")
    assert ir.from_json(ir.to_json(style)) == style


# ---------------------------------------------------------------- the reader refuses
def _reject(text: str) -> ir.IRError:
    with pytest.raises(ir.IRError) as caught:
        ir.from_json(text, "bad.ir.json")
    return caught.value


def _minimal() -> dict:
    return json.loads(ir.to_json(_compiled("ok_primitives.hair", GOLDEN)))


def _text(data: dict) -> str:
    return json.dumps(data, indent=2, sort_keys=True)


def test_malformed_json_is_not_ir() -> None:
    """GIVEN JSON with a syntax error on line 3 WHEN read THEN E0701 points at line 3."""
    err = _reject('{\n  "version": 2,\n  "name": oops\n}\n')
    assert err.diagnostic.code == codes.NOT_IR_JSON
    assert err.diagnostic.span.line == 3
    assert _reject("[1, 2]").diagnostic.code == codes.NOT_IR_JSON
    assert _reject('{"version": NaN}').diagnostic.code == codes.NOT_IR_JSON
    assert _reject("[" * 100_000 + "]" * 100_000).diagnostic.code == codes.NOT_IR_JSON


def test_another_version_is_refused() -> None:
    data = _minimal()
    data["version"] = 1
    err = _reject(_text(data))
    assert err.diagnostic.code == codes.IR_VERSION_MISMATCH
    assert "version 1" in err.diagnostic.message and err.diagnostic.hint


def test_an_unknown_kind_is_refused_where_it_is() -> None:
    """GIVEN an IR whose third primitive has a kind no registry entry has WHEN read THEN E0703
    names the path and the known kinds, and its span is the line of that kind."""
    data = _minimal()
    data["primitives"][2]["kind"] = "magnet"
    text = _text(data)
    err = _reject(text)
    d = err.diagnostic
    assert d.code == codes.INVALID_IR
    assert "primitives[2].kind" in d.message and "line_charge" in d.message
    assert '"magnet"' in text.splitlines()[d.span.line - 1]


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: d.update(hairs=10**9), "hairs: 1000000000 is outside"),
        (lambda d: d.update(hairs=2.5), "hairs: expected a whole number"),
        (lambda d: d.update(pliability="high"), "pliability: expected a number"),
        (lambda d: d.update(colour=1), "unknown field 'colour'"),
        (lambda d: d.pop("seed"), "lacks 'seed'"),
        (lambda d: d.update(integrator="rk4"), "'rk4' is not one of euler, midpoint"),
        (lambda d: d["primitives"][0].update(direction=[0, 0]), "expected 3 items"),
        (lambda d: d["primitives"][0].update(direction=[0, 0, 0]), "zero vector"),
        (lambda d: d["primitives"][2].update(length=-1.0), "length: -1 is outside"),
        (lambda d: d["primitives"][1].update(domain=["nowhere"]), "no region 'nowhere'"),
        (lambda d: d["render"].update(width=0), "render.width: 0 is outside"),
        (lambda d: d["head"].update(transform=[1.0] * 15), "expected 16 numbers"),
        (lambda d: d["regions"][0].update(contour=d["regions"][0]["contour"][:2]), "3 points"),
        (lambda d: d["render"]["camera"].update(eye=[0.0, -0.03, 0.0]), "eye and target"),
        (
            lambda d: d.update(
                step={"kind": "adaptive", "tolerance": 0.1, "min_size": 0.01, "max_size": 0.001}
            ),
            "min_size must not exceed",
        ),  # fmt: skip
    ],
)
def test_invalid_values_are_refused(edit, words: str) -> None:
    """GIVEN an IR with one value of the wrong type, range or name WHEN read THEN E0703 says
    which and where."""
    data = _minimal()
    edit(data)
    err = _reject(_text(data))
    assert err.diagnostic.code == codes.INVALID_IR
    assert words in err.diagnostic.message, err.diagnostic.message


# ---------------------------------------------------------------- paths
def test_the_same_script_by_any_path_has_one_hash(tmp_path: Path) -> None:
    """GIVEN a script naming a mesh, reached as a.hair, ./a.hair and by its absolute path
    (from its folder and from another) WHEN compiled THEN the IRs are identical, and their
    paths are absolute."""
    mesh = GOLDEN / "modules" / "tiny.obj"
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tiny.obj").write_bytes(mesh.read_bytes())
    (tmp_path / "a.hair").write_text('style a {\n    head = mesh("meshes/tiny.obj")\n}\n')
    hashes = {
        ir.ir_hash(_compiled(target, cwd))
        for target, cwd in [
            ("a.hair", tmp_path),
            ("./a.hair", tmp_path),
            (str(tmp_path / "a.hair"), tmp_path),
            (str(tmp_path / "a.hair"), GOLDEN),
            ("../a.hair", tmp_path / "meshes"),
        ]
    }
    assert len(hashes) == 1
    style = _compiled("a.hair", tmp_path)
    assert style.source == str((tmp_path / "a.hair").resolve())
    assert style.head.path == str((tmp_path / "meshes" / "tiny.obj").resolve())


# ---------------------------------------------------------------- builds from a saved IR
@pytest.mark.parametrize("name", stdlib_names())
def test_building_from_ir_equals_building_from_source(name: str, tmp_path: Path) -> None:
    """GIVEN a stdlib style WHEN built and rendered from the script, and from its IR saved by
    `hairc ir -o` THEN the strand files and the pictures are byte-identical."""
    args = ["--hairs", "300", "--set", "render.size=(64, 64)", "--set", "render.shadows=false"]
    saved = tmp_path / f"{name}.ir.json"
    assert _run("ir", f"stdlib:{name}", *args, "-o", str(saved))[0] == 0
    for command, ext in (("build", "hair"), ("render", "png")):
        from_source = tmp_path / f"source.{ext}"
        from_ir = tmp_path / f"ir.{ext}"
        assert _run(command, f"stdlib:{name}", *args, "-o", str(from_source))[0] == 0
        assert _run(command, str(saved), "-o", str(from_ir))[0] == 0
        assert from_source.read_bytes() == from_ir.read_bytes(), command


def test_an_ir_file_takes_no_script_options(tmp_path: Path) -> None:
    """GIVEN a saved IR WHEN built with --hairs THEN it is a usage error (exit 2), and a broken
    IR file is exit 1 with its positioned diagnostic."""
    saved = tmp_path / "s.ir.json"
    assert _run("ir", "stdlib:bob", "-o", str(saved))[0] == 0
    code, _, err = _run("build", str(saved), "--hairs", "10", "-o", str(tmp_path / "x.hair"))
    assert code == 2 and "compiled IR" in err
    broken = tmp_path / "broken.ir.json"
    broken.write_text(saved.read_text().replace('"kind": "builtin"', '"kind": "plastic"'))
    code, _, err = _run("build", str(broken), "-o", str(tmp_path / "x.hair"))
    assert code == 1 and "broken.ir.json:" in err and "[E0703]" in err and "^" in err
    assert not (tmp_path / "x.hair").exists()


# ---------------------------------------------------------------- the import rule
def _imports(path: Path) -> set[str]:
    """Every module a source file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(SRC.parent).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names}
    return out


@pytest.mark.parametrize(
    "package, forbidden",
    [
        ("runtime", ("hairc.compiler",)),
        ("compiler", ("hairc.runtime",)),
        ("ir", ("hairc.compiler", "hairc.runtime")),
    ],
)
def test_the_import_rule(package: str, forbidden: tuple[str, ...]) -> None:
    """GIVEN every module of a package WHEN its imports are read THEN the runtime imports no
    compiler module, the compiler no runtime module, and the IR neither: they meet in the IR."""
    files = sorted((SRC / package).rglob("*.py"))
    assert files
    for path in files:
        bad = {m for m in _imports(path) if any(m == f or m.startswith(f + ".") for f in forbidden)}
        assert not bad, f"{path.relative_to(SRC)} imports {sorted(bad)}"


def test_the_import_rule_sees_a_violation(tmp_path: Path) -> None:
    """GIVEN a module that imports the compiler relatively WHEN its imports are read THEN the
    rule's reader finds it (the rule can fail)."""
    fake = SRC / "runtime" / "_probe_for_test.py"
    try:
        fake.write_text("from ..compiler import lower\n")
        assert "hairc.compiler.lower" in _imports(fake)
    finally:
        os.unlink(fake)
