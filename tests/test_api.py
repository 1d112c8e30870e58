"""The Python API (`import hairc`, docs/API.md): typed, the same way in as the command line,
errors raised with their diagnostics, and `import hairc` light. Also the command line's
progress and `--verbose` (progress.py)."""

from __future__ import annotations

import contextlib
import io
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hairc
from hairc import ir
from hairc.cli import main

DOCS = Path(__file__).resolve().parents[1] / "docs"
SMALL = {"render.size": (64, 64), "render.supersample": 1}


def test_the_docs_examples_run(tmp_path, monkeypatch) -> None:
    """GIVEN every ```python block of docs/API.md WHEN run one after the other in a fresh
    folder THEN none fails and they write the files they name."""
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / "API.md").read_text(), re.S)
    assert len(blocks) >= 5
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        for block in blocks:
            exec(compile(block, "API.md", "exec"), scope)
    for name in ("bob.data", "bob.npz", "bob.png", "bob-left.png", "item2.npz"):
        assert (tmp_path / name).stat().st_size > 0


def test_import_hairc_stays_light() -> None:
    """GIVEN a fresh interpreter WHEN `import hairc` THEN neither numpy, the compiler nor the
    runtime is loaded; the first use of hairc.compile loads the API."""
    code = (
        "import sys, hairc; heavy = [m for m in ('numpy', 'hairc.api', 'hairc.compiler', "
        "'hairc.runtime', 'lark') if m in sys.modules]; print(heavy); "
        "hairc.compile; print('hairc.api' in sys.modules)"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(hairc.__file__).parents[1])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.stdout.split("\n")[:2] == ["[]", "True"], out.stderr


def test_compile_takes_paths_stdlib_text_and_ir(tmp_path) -> None:
    """GIVEN one style as stdlib:NAME, as a file, as text and as saved IR WHEN compiled with
    the same settings THEN the IRs are equal; set= as a mapping or as PATH=VALUE texts, and
    seed=/hairs= as --seed/--hairs, give the same IR."""
    from hairc.compiler.resolve import stdlib_text

    a = hairc.compile("stdlib:buzz_cut", hairs=300, seed=4, set={"pliability": 0.5})
    b = hairc.compile("stdlib:buzz_cut", set=["pliability=0.5", "hairs=300", "seed=4"])
    assert ir.to_json(a) == ir.to_json(b)
    assert (a.hairs, a.seed, a.pliability) == (300, 4, 0.5)
    saved = tmp_path / "a.ir.json"
    saved.write_text(ir.to_json(a))
    assert hairc.compile(saved) == a
    script = tmp_path / "buzz.hair"
    script.write_text(stdlib_text("buzz_cut"))
    from_file = hairc.compile(script, hairs=300, seed=4, set={"pliability": 0.5})
    from_text = hairc.compile(script.read_text(), hairs=300, seed=4, set={"pliability": 0.5})
    assert from_file.primitives == a.primitives and from_text.primitives == a.primitives
    with pytest.raises(ValueError, match="compiled IR"):
        hairc.compile(saved, hairs=3)


def test_a_compile_error_carries_its_diagnostics() -> None:
    """GIVEN a script with an error, and a --set the style does not take WHEN compiled THEN
    CompileError carries the diagnostics, their codes and their text (file:line:col and a
    caret), says whether a setting was at fault, and pickles whole; nothing is printed."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(hairc.CompileError) as caught:
        hairc.compile("style s {\n    hairs = 5\n    lenght = 3cm\n}\n")
    exc = caught.value
    assert exc.codes == ("E0501",) and exc.diagnostics[0].span.line == 3
    assert exc.text.startswith("<string>:3:5: error: unknown setting") and "^" in exc.text
    assert not exc.wrong_setting and err.getvalue() == ""
    with pytest.raises(hairc.CompileError) as caught:
        hairc.compile("stdlib:buzz_cut", set={"pliabilty": 0.5})
    assert caught.value.wrong_setting
    again = pickle.loads(pickle.dumps(caught.value))
    assert again.text == caught.value.text and again.codes == caught.value.codes


def test_grow_gives_the_groom_as_arrays() -> None:
    """GIVEN a compiled style WHEN grown THEN the arrays have their documented shapes and
    types, every strand its points, roots its first points, and positive lengths."""
    groom = hairc.grow(hairc.compile("stdlib:bob", hairs=400, seed=2))
    n, v = groom.count, groom.points.shape[0]
    assert n == 400 and groom.points.dtype == np.float32 and groom.points.shape == (v, 3)
    assert groom.offsets.dtype == np.int64 and groom.offsets[0] == 0 and groom.offsets[-1] == v
    assert np.all(np.diff(groom.offsets) >= 2)
    assert np.array_equal(groom.roots, groom.points[groom.offsets[:-1]])
    assert groom.region.shape == (n,) and groom.root_normal.shape == (n, 3)
    assert groom.root_map.shape == (n, 2)
    assert set(groom.region.tolist()) <= set(range(len(groom.region_names)))
    lengths = groom.lengths()
    seg = np.linalg.norm(np.diff(groom.strand(5).astype(np.float64), axis=0), axis=1).sum()
    assert lengths.shape == (n,) and np.all(lengths > 0) and lengths[5] == pytest.approx(seg)
    assert {"head", "scalp", "trace"} <= set(groom.timings)


def test_the_api_writes_the_commands_bytes(tmp_path) -> None:
    """GIVEN a style WHEN exported and rendered through the API, and built and rendered by
    `hairc build` / `hairc render` with the same settings THEN the files are byte-identical;
    a render for another camera from the grown groom equals `hairc render --set
    render.camera=left`; a style that differs beyond its render settings is refused."""
    sets = {"render.size": (64, 64), "render.supersample": 1}
    argv = ["--set", "render.size=(64,64)", "--set", "render.supersample=1", "--hairs", "300"]
    style = hairc.compile("stdlib:chin_bob", hairs=300, set=sets)
    groom = hairc.grow(style)
    for ext in ("npz", "data", "glb"):
        hairc.export(groom, tmp_path / f"api.{ext}")
        assert main(["build", "stdlib:chin_bob", *argv, "-o", str(tmp_path / f"cli.{ext}")]) == 0
        assert (tmp_path / f"api.{ext}").read_bytes() == (tmp_path / f"cli.{ext}").read_bytes()
    left = hairc.compile("stdlib:chin_bob", hairs=300, set={**sets, "render.camera": "left"})
    image = hairc.render(groom, tmp_path / "api.png", style=left)
    assert image.shape == (64, 64, 4) and image.dtype == np.float32
    cmd = ["render", "stdlib:chin_bob", *argv, "--set", "render.camera=left"]
    assert main([*cmd, "-o", str(tmp_path / "cli.png")]) == 0
    assert (tmp_path / "api.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    other = hairc.compile("stdlib:chin_bob", hairs=301, set=sets)
    with pytest.raises(ValueError, match="beyond its render settings"):
        hairc.render(groom, style=other)


def test_npz_round_trip(tmp_path) -> None:
    """GIVEN a groom WHEN exported as .npz twice THEN the bytes are the same and np.load
    gives back its arrays."""
    groom = hairc.grow(hairc.compile("stdlib:buzz_cut", hairs=200, seed=1))
    hairc.export(groom, tmp_path / "a.npz")
    hairc.export(groom, tmp_path / "b.npz", "npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    data = np.load(tmp_path / "a.npz", allow_pickle=False)
    for name in ("points", "offsets", "region", "root_normal", "root_map"):
        assert np.array_equal(data[name], getattr(groom, name)), name
    assert np.array_equal(data["roots"], groom.roots)
    assert np.allclose(data["length"], groom.lengths(), rtol=1e-6)
    assert tuple(data["region_names"]) == groom.region_names


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_piped_commands_show_no_progress_and_verbose_shows_the_stages(tmp_path) -> None:
    """GIVEN build and render with standard error not a terminal WHEN run THEN they print
    nothing; WITH --verbose they print each stage with its seconds, and nothing else; the
    render's own stages (shadows, raster, ... and the picture's write) indented under it,
    within its seconds."""
    argv = ["stdlib:buzz_cut", "--hairs", "200", "--set", "render.size=(32,32)"]
    assert _cli(["build", *argv, "-o", str(tmp_path / "a.npz")]) == (0, "", "")
    assert _cli(["render", *argv, "-q", "-o", str(tmp_path / "a.png")]) == (0, "", "")
    for command, last, out in (("build", "write", "b.npz"), ("render", "render", "b.png")):
        code, stdout, stderr = _cli([command, *argv, "--verbose", "-o", str(tmp_path / out)])
        assert code == 0 and stdout == ""
        stages = re.findall(r"^  (\S+) +(\d+\.\d{3}) s$", stderr, re.M)
        names = [name for name, _ in stages]
        assert names[:3] == ["compile+imports", "head", "scalp"] and names[-2:] == [last, "total"]
        assert {"collision", "shearing", "sweeps", "trace", "offset+cluster"} <= set(names)
        parts = re.findall(r"^    (\S.*?) +(\d+\.\d{3}) s$", stderr, re.M)
        if command == "build":
            assert parts == []
            continue
        # the renderer's own stages, under the render and within its seconds
        assert [name for name, _ in parts] == ["head", "attributes", "projection", "shadows",
                                               "shading", "binning", "raster",
                                               "composite + filter", "write"]  # fmt: skip
        lines = stderr.splitlines()
        at = lines.index(next(line for line in lines if line.startswith("  render ")))
        assert all(line.startswith("    ") for line in lines[at + 1 : at + 1 + len(parts)])
        assert sum(float(t) for _, t in parts) <= float(dict(stages)["render"]) + 0.01
    code, _, stderr = _cli(["build", *argv, "-q", "-v", "-o", str(tmp_path / "c.npz")])
    assert code == 2 and "not allowed with" in stderr


def test_a_terminal_gets_a_progress_bar(tmp_path, monkeypatch) -> None:
    """GIVEN standard error is a terminal WHEN `hairc build` runs THEN a bar over the stages
    is drawn there (and cleared), and the file is the same as without it."""

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    argv = ["build", "stdlib:buzz_cut", "--hairs", "200"]
    assert main([*argv, "-o", str(tmp_path / "tty.npz")]) == 0
    assert "build:" in tty.getvalue() and "/8" in tty.getvalue()
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert main([*argv, "-o", str(tmp_path / "pipe.npz")]) == 0
    assert (tmp_path / "tty.npz").read_bytes() == (tmp_path / "pipe.npz").read_bytes()
