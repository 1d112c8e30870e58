"""`hairc diff OLD NEW`: what changed in the groom in IR terms, from the command line as a user
runs it, with real git repositories for `git:REV:PATH` and for `git diff`'s driver."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hairc.author.irdiff import Side, diff_styles, group
from hairc.compiler.pipeline import compile_target

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(REPO / "src"))
HAIRC = [sys.executable, "-m", "hairc.cli"]

SHARED = "let pull = 1.5\nlet len = 12cm\n"
STYLE = """\
import "parts/shared.hair" as shared
style mine {
    hairs = 300
    length = shared.len
    region fringe { contour = [(0deg, 20deg), (60deg, 60deg), (300deg, 60deg)] }
    region back { contour = [(120deg, 20deg), (180deg, 100deg), (240deg, 20deg)] }
    field pull = gather(radius: 1cm, strength: shared.pull, transform: translate((0, 5cm, -11cm)))
    repeat 3 as i { field roller = linear_current(length: 3cm, strength: 1 + i) }
    curl = helix(magnitude: 5mm, period: 2cm, phase: 0deg)
}
"""


def hairc(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*HAIRC, *args], cwd=cwd, capture_output=True, text=True, env=ENV)


def _changes(out: str) -> list[str]:
    """The change lines of `hairc diff`'s output (without the two header lines)."""
    return [ln for ln in out.splitlines() if not ln.startswith(("--- ", "+++ "))]


def _write(folder: Path, style: str = STYLE, shared: str = SHARED) -> None:
    (folder / "parts").mkdir(exist_ok=True)
    (folder / "parts" / "shared.hair").write_text(shared)
    (folder / "style.hair").write_text(style)


def test_the_diff_names_each_changed_value_with_both_values(tmp_path):
    """GIVEN a style and a copy with a roller's strength, the curl's magnitude and a region's
    contour changed
    WHEN `hairc diff` compares them
    THEN it prints exactly those changes, with both values in the units a person writes, the
    repeated primitive by its name (roller.1), and nothing else, also from the old side's
    compiled IR; identical styles print that nothing changed."""
    _write(tmp_path)
    new = tmp_path / "new.hair"
    new.write_text(
        STYLE.replace("5mm", "3mm").replace("(300deg, 60deg)", "(300deg, 65deg)")
        .replace("import", "let boost = 0.5\nimport", 1)
        .replace("strength: 1 + i)", "strength: 1 + i + boost * i * (2 - i))")
    )  # fmt: skip
    done = hairc("diff", "style.hair", "new.hair", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[:2] == [
        "--- style.hair (style mine)",
        "+++ new.hair (style mine)",
    ]
    assert _changes(done.stdout) == [
        "region fringe: contour changed",
        "field roller.1: strength 2 -> 2.5",
        "curl.x.A: 5 mm -> 3 mm",
        "curl.y.A: 5 mm -> 3 mm",
    ]
    # a compiled IR (in another folder) is a side too
    (tmp_path / "out").mkdir()
    assert hairc("ir", "style.hair", "-o", "out/style.ir.json", cwd=tmp_path).returncode == 0
    from_ir = hairc("diff", "out/style.ir.json", "new.hair", cwd=tmp_path)
    assert _changes(from_ir.stdout) == _changes(done.stdout)
    same = hairc("diff", "style.hair", "style.hair", cwd=tmp_path)
    assert _changes(same.stdout) == ["no change to the groom"]
    assert hairc("diff", "--exit-code", "style.hair", "new.hair", cwd=tmp_path).returncode == 1


def test_added_removed_and_units():
    """GIVEN two standard-library styles compiled, one with --set overrides
    WHEN their IR is compared
    THEN a length reads in cm or mm, an angle in deg, a colour as #rrggbb, a step as a length,
    and primitives that only one side has are added or removed with their kind."""
    old = compile_target("stdlib:bob").style
    new = compile_target(
        "stdlib:bob",
        settings=[
            "step=2mm",
            "render.hair_colour=#ff0000",
            "render.tinted_shift=10deg",
            "fields.gravity.strength=0.4",
        ],  # fmt: skip
    ).style
    assert old is not None and new is not None
    lines = group(diff_styles(Side(old, "/"), Side(new, "/")))
    assert "render.hair_colour: #3b2414 -> #ff0000" in lines or any(
        ln.startswith("render.hair_colour: #") and ln.endswith("-> #ff0000") for ln in lines
    )
    assert "render.tinted_shift: 8 deg -> 10 deg" in lines
    assert any(ln.startswith("step: ") and ln.endswith("-> 2 mm") for ln in lines)
    assert any(ln.startswith("field gravity: strength ") and ln.endswith("-> 0.4") for ln in lines)
    pixie = compile_target("stdlib:pixie").style
    lines = group(diff_styles(Side(old, "/"), Side(pixie, "/")))
    assert "field drape.gravity: added (uniform_field)" in lines
    assert "field gravity: removed (uniform_field)" in lines
    assert "region fringe: removed" in lines


_BSP = """\
style s {{
    length = bsp(split(normal: {normal}, offset: 0cm,
        above: cut(normal: (0, -1, 0.25), point: (0, {above}, 0)),
        below: {below}))
}}
"""
_CUT = "cut(normal: (0, -1, -0.2), point: (0, -20cm, 0))"


def _bsp_lines(**change: str) -> list[str]:
    sides = []
    for given in ({}, change):
        args = {"normal": "(0, 0, 1)", "above": "-14cm", "below": _CUT, **given}
        style = compile_target("<bsp>", text=_BSP.format(**args)).style
        assert style is not None
        sides.append(Side(style, "/"))
    return group(diff_styles(*sides))


def test_a_bsp_tree_is_compared_node_by_node():
    """GIVEN a BSP length (a split, a cut on either side) and copies with one cut's point
    moved, the split's normal turned, and one cut made a split of its own
    WHEN their IR is compared
    THEN each change names its node by its way down the tree and gives the plane's offset
    (the plane through the moved point: 0.14 m x cos(atan(0.25)) = 13.58 cm) or normal with
    both values, and a node of another kind is one change; the same tree is no change."""
    assert _bsp_lines(above="-12cm") == ["length.above: offset 13.58 cm -> 11.64 cm"]
    assert _bsp_lines(normal="(0, 0.2, 1)") == [
        "length.split: normal (0, 0, 1) -> (0, 0.1961, 0.9806)"
    ]
    deeper = f"split(normal: (1, 0, 0), offset: 0cm, above: {_CUT}, below: {_CUT})"
    assert _bsp_lines(below=deeper) == ["length.below: cut -> split"]
    assert _bsp_lines() == []


def test_errors_and_bad_arguments(tmp_path):
    """GIVEN a script with an error, a missing file and malformed arguments
    THEN diff reports the error at file:line:col (exit 1), the missing file (exit 1), and the
    command line (exit 2), never with a traceback."""
    _write(tmp_path)
    (tmp_path / "bad.hair").write_text("style x {\n    step = 2cm + 3deg\n}\n")
    done = hairc("diff", "style.hair", "bad.hair", cwd=tmp_path)
    assert done.returncode == 1
    assert "bad.hair:2:12: error: cannot add an angle to a length  [E0301]" in done.stderr
    assert hairc("diff", "style.hair", "nope.hair", cwd=tmp_path).returncode == 1
    assert hairc("diff", "style.hair", cwd=tmp_path).returncode == 2
    bad = hairc("diff", "git:HEAD", "style.hair", cwd=tmp_path)
    assert bad.returncode == 2 and "git:REV:PATH" in bad.stderr
    for d in (done, bad):
        assert "Traceback" not in d.stderr


def _git(*args: str, cwd: Path) -> str:
    done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True)
    return done.stdout


@pytest.fixture
def repo(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("needs git")
    _git("init", "-q", cwd=tmp_path)
    _git("config", "user.email", "author@example.com", cwd=tmp_path)
    _git("config", "user.name", "Author", cwd=tmp_path)
    _git("config", "commit.gpgsign", "false", cwd=tmp_path)
    _write(tmp_path)
    _git("add", "style.hair", "parts/shared.hair", cwd=tmp_path)
    _git("commit", "-q", "-m", "a style", cwd=tmp_path)
    return tmp_path


def test_git_revisions_read_their_own_imports(repo):
    """GIVEN a committed style and the shared file it imports, both edited since
    WHEN `hairc diff git:HEAD:style.hair style.hair` runs
    THEN the old side reads the import as committed (the pull's strength moved with the
    shared file) and the style's own change shows; an unknown revision is exit 1."""
    _write(repo, STYLE.replace("5mm", "3mm"), SHARED.replace("1.5", "2.5"))
    done = hairc("diff", "git:HEAD:style.hair", "style.hair", cwd=repo)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == "--- git:HEAD:style.hair (style mine)"
    assert _changes(done.stdout) == [
        "field pull: strength 1.5 -> 2.5",
        "curl.x.A: 5 mm -> 3 mm",
        "curl.y.A: 5 mm -> 3 mm",
    ]
    # from a subfolder, ./ and ../ are relative to it, as in `git show`
    sub = hairc("diff", "git:HEAD:../style.hair", "../style.hair", cwd=repo / "parts")
    assert _changes(sub.stdout) == _changes(done.stdout)
    missing = hairc("diff", "git:HEAD~5:style.hair", "style.hair", cwd=repo)
    assert missing.returncode == 1 and "git:HEAD~5:style.hair" in missing.stderr


def test_git_diff_uses_hairc_diff_as_its_driver(repo):
    """GIVEN a repository whose .gitattributes sends *.hair to the `hair` diff driver and whose
    config makes that driver `hairc diff --git-external` (as the README says)
    WHEN the style and the shared module change and `git diff` runs
    THEN git prints the groom's changes for the style, and a text diff for the module (a file
    with no style), and exits 0."""
    (repo / ".gitattributes").write_text("*.hair diff=hair\n")
    command = " ".join([sys.executable, "-m", "hairc.cli", "diff", "--git-external"])
    _git("config", "diff.hair.command", command, cwd=repo)
    _write(repo, STYLE.replace("hairs = 300", "hairs = 400"), SHARED.replace("12cm", "10cm"))
    done = subprocess.run(
        ["git", "diff"], cwd=repo, capture_output=True, text=True, env=ENV, check=False
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout.splitlines()
    style_at = out.index("hairc diff a/style.hair b/style.hair")
    assert "hairs: 300 -> 400" in out[style_at:]
    module_at = out.index("hairc diff a/parts/shared.hair b/parts/shared.hair")
    assert "-let len = 12cm" in out[module_at:] and "+let len = 10cm" in out[module_at:]


def test_the_image_shows_both_and_their_difference(tmp_path):
    """GIVEN a style and a copy whose curl differs
    WHEN `hairc diff --image` renders them
    THEN the picture is old | new | difference, the first two panels differ where the hair
    moved, and the difference panel is bright where they differ and dark where they agree."""
    from hairc.runtime.image_io import read_image

    _write(tmp_path, STYLE.replace("hairs = 300", "hairs = 200"))
    (tmp_path / "new.hair").write_text(
        STYLE.replace("hairs = 300", "hairs = 200").replace("5mm", "12mm")
    )
    done = hairc("diff", "style.hair", "new.hair", "--image", "out.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    picture, _ = read_image(tmp_path / "out.png")
    h, width = picture.shape[:2]
    w = (width - 16) // 3
    assert width == 3 * w + 16 and h == w
    old, new, diff = picture[:, :w], picture[:, w + 8 : 2 * w + 8], picture[:, 2 * w + 16 :]
    below_labels = slice(40, None)
    moved = np.abs(old[..., :3] - new[..., :3]).max(axis=2)[below_labels] > 0.02
    assert moved.mean() > 0.005
    assert diff[below_labels][moved][..., 0].mean() > 0.1
    assert diff[below_labels][~moved][..., 0].mean() < 0.02
