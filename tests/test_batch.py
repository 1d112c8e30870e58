"""`hairc batch` on a real Dask LocalCluster of worker processes: deterministic whatever the
workers, resumable, nothing lost or doubled when a worker is killed (docs/BATCH.md)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from hairc.batch.item import sha256_file  # noqa: E402
from hairc.batch.manifest import JOURNAL, MANIFEST, FolderError  # noqa: E402
from hairc.batch.runner import local_cluster, run_batch  # noqa: E402
from hairc.batch.spec import read_spec  # noqa: E402
from hairc.cli import main  # noqa: E402

# 20 small items: two hair counts, a drawn pliability, and an ambient light that a normal
# distribution sometimes puts outside 0..1 (those items fail with the compiler's E0503)
SPEC = """\
// the tests' dataset
style = stdlib:buzz_cut
count = 20
seed = 11
set render.supersample = 1
hairs ~ choice(150, 250)
pliability ~ uniform(0.2, 0.9)
render.ambient ~ normal(0.6, 0.35)
strands = usc, npz
thumbnail = 32
"""


def _spec(tmp: Path, text: str = SPEC, name: str = "ds.batch"):
    path = tmp / name
    path.write_text(text, encoding="utf-8")
    spec, diags, _ = read_spec(str(path))
    assert spec is not None, diags
    return spec


@pytest.fixture(scope="module")
def client():
    with local_cluster(2) as cluster, distributed.Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def built(tmp_path_factory, client):
    """The spec built once on the 2-worker cluster: (spec, folder, outcome)."""
    tmp = tmp_path_factory.mktemp("batch")
    spec = _spec(tmp)
    out = tmp / "ds"
    outcome = run_batch(spec, out, client=client)
    return spec, out, outcome


def _rows(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / MANIFEST).read_text().splitlines()]


def _files(folder: Path) -> dict[str, bytes]:
    """Every item file of the dataset (not the manifest, card or record) by its path."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.parent != folder
    }


def _stable(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ("timings", "host")}


def test_a_batch_on_two_workers(built) -> None:
    """GIVEN a 20-item spec WHEN built on a LocalCluster of 2 worker processes THEN the
    manifest has one row per item in index order; each built item's files exist with the
    sha256 and size its row records and hold the strands it drew; the items whose drawn
    ambient light is out of range failed with the compiler's diagnostic; no temporary file
    is left, and the card describes the dataset."""
    spec, out, outcome = built
    rows = _rows(out)
    assert [r["index"] for r in rows] == list(range(20))
    assert outcome.built + outcome.failed == 20 and outcome.kept == 0
    done = [r for r in rows if r["status"] == "done"]
    bad = [r for r in rows if r["status"] == "failed"]
    assert done and bad, "the spec's normal(0.6, 0.35) should put some ambient outside 0..1"
    for r in done:
        assert set(r["outputs"]) == {"usc", "npz", "thumbnail"}
        for o in r["outputs"].values():
            path = out / o["path"]
            assert sha256_file(path) == o["sha256"] and path.stat().st_size == o["bytes"]
        assert r["values"]["hairs"] in ("150", "250")
        assert 0.2 <= r["numbers"]["pliability"] <= 0.9
        assert 0.0 <= r["numbers"]["render.ambient"] <= 1.0
        assert r["stats"]["strands"] == int(r["values"]["hairs"])
        assert r["stats"]["length_m"]["min"] <= r["stats"]["length_m"]["max"]
        assert len(r["ir_hash"]) == 64
    for r in bad:
        ambient = r["numbers"]["render.ambient"]
        assert not 0.0 <= ambient <= 1.0
        assert r["error"]["code"] == "E0503" and r["error"]["kind"] == "style"
        assert "render.ambient" in r["error"]["message"] and "<--set" in r["error"]["message"]
        assert not r["outputs"]
    names = [p.name for p in out.rglob("*")]
    assert not [n for n in names if n.startswith(".")], names
    card = (out / "README.md").read_text()
    assert "20 hairstyles" in card and "normal(0.6, 0.35)" in card and SPEC.strip() in card
    assert len({r["seed"] for r in rows}) == 20


def test_one_worker_gives_the_same_files(built, tmp_path, capsys) -> None:
    """GIVEN the same spec WHEN `hairc batch --workers 1` builds it (the command, its output
    piped) THEN every file is byte-identical to the 2-worker build's and the rows are equal
    but for timings and hosts; stderr has no progress and stdout one summary line."""
    spec, out, _ = built
    path = tmp_path / "ds.batch"
    path.write_text(SPEC)
    code = main(["batch", str(path), "-o", str(tmp_path / "one"), "--workers", "1"])
    captured = capsys.readouterr()
    assert code == 1  # some items failed, as the spec's normal distribution makes them
    assert captured.err == ""
    assert captured.out.count("\n") == 1 and "20 items" in captured.out
    assert _files(tmp_path / "one") == _files(out)
    assert [_stable(r) for r in _rows(tmp_path / "one")] == [_stable(r) for r in _rows(out)]


def test_an_item_is_the_single_build_it_prints(built, tmp_path, capsys) -> None:
    """GIVEN a built item WHEN `hairc batch SPEC --item K --print` prints its commands and
    they are run THEN each writes a file byte-identical to the batch's."""
    spec, out, _ = built
    k = next(r["index"] for r in _rows(out) if r["status"] == "done")
    code = main(["batch", str(out.parent / "ds.batch"), "-o", str(tmp_path), "--item", str(k),
                 "--print"])  # fmt: skip
    printed = capsys.readouterr().out.splitlines()
    assert code == 0 and len(printed) == 3
    import shlex

    for line in printed:
        argv = shlex.split(line)
        assert argv[0] == "hairc" and argv[1] in ("build", "render")
        written = Path(argv[-1])
        written.parent.mkdir(exist_ok=True)
        assert main(argv[1:]) == 0
        assert written.read_bytes() == (out / written.relative_to(tmp_path)).read_bytes()


def test_a_killed_worker_loses_and_doubles_nothing(built, client, tmp_path) -> None:
    """GIVEN the 2-worker cluster WHEN one worker process is killed (SIGKILL) while items run
    THEN the batch still ends with every item exactly once (one row each, in the manifest and
    as they came), files byte-identical to the undisturbed build's, and no partial file."""
    spec, out, _ = built
    pids = client.run(os.getpid)
    seen: list[int] = []
    killed: list[int] = []

    def on_row(row: dict) -> None:
        seen.append(row["index"])
        if len(seen) == 3 and not killed:
            busy = [w for w, keys in client.processing().items() if keys and w in pids]
            assert busy, "a worker should be running an item"
            os.kill(pids[busy[0]], signal.SIGKILL)  # mid-item: its items are lost with it
            killed.append(pids[busy[0]])

    outcome = run_batch(spec, tmp_path / "ds", client=client, on_row=on_row)
    assert killed
    assert killed[0] not in client.run(os.getpid).values()  # the nanny started a new one
    assert sorted(seen) == list(range(20))  # each item ended once
    assert [r["index"] for r in _rows(tmp_path / "ds")] == list(range(20))
    assert outcome.built + outcome.failed == 20
    assert _files(tmp_path / "ds") == _files(out)
    assert not (tmp_path / "ds" / JOURNAL).exists()


def test_a_resumed_run_recomputes_nothing_but_what_is_broken(built, client, tmp_path) -> None:
    """GIVEN a finished dataset WHEN the same spec runs again THEN no item is computed and no
    file is touched; WHEN one file is corrupted and another deleted THEN a rerun builds
    exactly those two items again, to the same bytes."""
    import shutil

    spec, out, _ = built
    copy = tmp_path / "ds"
    shutil.copytree(out, copy)
    before = {p: p.stat().st_mtime_ns for p in copy.rglob("*") if p.parent != copy}
    ran: list[int] = []
    outcome = run_batch(spec, copy, client=client, on_row=lambda r: ran.append(r["index"]))
    assert ran == [] and outcome.kept == 20
    assert {p: p.stat().st_mtime_ns for p in copy.rglob("*") if p.parent != copy} == before
    done = [r for r in _rows(copy) if r["status"] == "done"]
    a, b = done[0], done[-1]
    broken = copy / a["outputs"]["usc"]["path"]
    data = bytearray(broken.read_bytes())
    data[-1] ^= 0xFF
    broken.write_bytes(bytes(data))
    (copy / b["outputs"]["thumbnail"]["path"]).unlink()
    outcome = run_batch(spec, copy, client=client, on_row=lambda r: ran.append(r["index"]))
    assert sorted(ran) == sorted([a["index"], b["index"]]) and outcome.kept == 18
    assert _files(copy) == _files(out)


def test_a_changed_spec_is_refused_unless_forced(built, tmp_path) -> None:
    """GIVEN a dataset folder WHEN a spec with another distribution targets it THEN the run
    is refused with E0805 (exit 2) before anything is written; a folder with other files is
    refused too."""
    spec, out, _ = built
    other = tmp_path / "other.batch"
    other.write_text(SPEC.replace("uniform(0.2, 0.9)", "uniform(0.3, 0.9)"))
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["batch", str(other), "-o", str(out), "--workers", "1"]) == 2
    assert "[E0805]" in err.getvalue() and "--force" in err.getvalue()
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine")
    with pytest.raises(FolderError):
        run_batch(_spec(tmp_path), stranger)


def test_draws_depend_on_the_seed_index_and_path_only(tmp_path) -> None:
    """GIVEN a spec WHEN its count is raised, or a drawn setting is added THEN item k's other
    values and seed are as they were; another base seed changes them."""
    a = _spec(tmp_path, SPEC, "a.batch")
    b = _spec(tmp_path, SPEC.replace("count = 20", "count = 500")
              + "curl.x.A ~ uniform(1mm, 3mm)\n", "b.batch")  # fmt: skip
    c = _spec(tmp_path, SPEC.replace("seed = 11", "seed = 12"), "c.batch")
    for k in (0, 7, 19):
        ia, ib, ic = a.item(k), b.item(k), c.item(k)
        assert ia.seed == ib.seed != ic.seed
        assert {p: v for p, v in ib.values.items() if p != "curl.x.A"} == ia.values
        assert ia.values != ic.values
    assert a.identity() == _spec(tmp_path, SPEC.replace("count = 20", "count = 5")).identity()


def test_progress_is_drawn_only_on_a_terminal(tmp_path, monkeypatch) -> None:
    """GIVEN the batch's progress WHEN standard error is a terminal THEN a bar is drawn there
    with the items done, failed and per second; WHEN it is not, or --quiet, nothing."""
    from hairc import progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    monkeypatch.setattr("sys.stderr", tty)
    assert progress.wanted(quiet=False) and not progress.wanted(quiet=True)
    with progress.Items(10, 2, show=True) as bar:
        bar.item(True)
        bar.item(False)
    assert "failed" in tty.getvalue() and "items/s" in tty.getvalue()
    monkeypatch.setattr("sys.stderr", io.StringIO())
    assert not progress.wanted(quiet=False)


def test_an_existing_scheduler_builds_the_same_items(built, client, tmp_path) -> None:
    """GIVEN the cluster's scheduler address WHEN a spec of the first 4 items (the same spec
    with a smaller count) runs on it THEN its files are those items' files of the full build,
    and its identity is the full spec's (a count is no change)."""
    spec, out, _ = built
    small = _spec(tmp_path, SPEC.replace("count = 20", "count = 4"))
    assert small.identity() == spec.identity()
    run_batch(small, tmp_path / "ds", scheduler=client.scheduler.address)
    mine = _files(tmp_path / "ds")
    assert mine and mine == {k: v for k, v in _files(out).items() if int(Path(k).stem) < 4}


def test_an_interrupted_run_resumes_from_its_journal(built, client, tmp_path) -> None:
    """GIVEN a run interrupted (Ctrl-C) after 5 rows WHEN it stops THEN the manifest holds
    those rows; WHEN run again THEN only the other 15 items are built, to the same bytes."""
    spec, out, _ = built
    first: list[int] = []

    def stop_after_five(row: dict) -> None:
        first.append(row["index"])
        if len(first) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_batch(spec, tmp_path / "ds", client=client, on_row=stop_after_five)
    assert sorted(r["index"] for r in _rows(tmp_path / "ds")) == sorted(first)
    again: list[int] = []
    run_batch(spec, tmp_path / "ds", client=client, on_row=lambda r: again.append(r["index"]))
    assert sorted(first + again) == list(range(20))
    assert _files(tmp_path / "ds") == _files(out)


def test_a_spec_reads_every_entry(tmp_path) -> None:
    """GIVEN a spec with every kind of entry (a drawn style of stdlib and a relative path,
    quoted, comments, `//` inside a string, colours, units) WHEN read THEN each is what it
    says, and an item's --set texts are the fixed settings then the drawn ones in order."""
    from hairc.compiler.resolve import stdlib_text

    (tmp_path / "styles").mkdir()
    (tmp_path / "styles" / "mine.hair").write_text(stdlib_text("buzz_cut"))
    text = """\
// every entry
style ~ choice(stdlib:bob, "styles/mine.hair")   // two base styles
count = 7
seed = 3
set render.background = "//not a comment"
hairs ~ randint(100, 200)
curl.x.A ~ uniform(1mm, 6mm)
pliability ~ normal(0.6, 0.1)
render.hair_colour ~ choice(#2b1a10, #a0703c)
strands = usc, npz, glb
renders = front, left
thumbnail = 48
"""
    spec = _spec(tmp_path, text)
    assert spec.styles == ("stdlib:bob", str((tmp_path / "styles" / "mine.hair").resolve()))
    assert (spec.count, spec.seed, spec.thumbnail) == (7, 3, 48)
    assert [s.value for s in spec.settings] == ['"//not a comment"']
    assert [(d.path, d.kind, d.unit) for d in spec.draws] == [
        ("hairs", "randint", ""), ("curl.x.A", "uniform", "mm"),
        ("pliability", "normal", ""), ("render.hair_colour", "choice", ""),
    ]  # fmt: skip
    assert spec.strands == ("usc", "npz", "glb") and spec.renders == ("front", "left")
    item = spec.item(4)
    assert [s.split("=", 1)[0] for s in item.settings] == [
        "render.background", "hairs", "curl.x.A", "pliability", "render.hair_colour",
    ]  # fmt: skip
    assert 100 <= int(item.values["hairs"]) <= 200
    assert item.values["curl.x.A"].endswith("mm") and 1 <= float(item.values["curl.x.A"][:-2]) <= 6
    assert item.values["render.hair_colour"] in ("#2b1a10", "#a0703c")
    assert set(item.outputs()) == {"usc", "npz", "glb", "render:front", "render:left", "thumbnail"}


def test_a_specs_limits_are_named(tmp_path) -> None:
    """GIVEN specs past a limit (the set and drawn settings, the file's size) WHEN read THEN
    each is refused with E0804 naming the limit."""
    from hairc.batch import spec as specs

    many = "style = stdlib:bob\ncount = 1\n" + "".join(
        f"set regions.{k}.density = 1\n" for k in range(specs.MAX_SETTINGS + 1)
    )
    (tmp_path / "many.batch").write_text(many)
    (tmp_path / "big.batch").write_bytes(b"// " + b"x" * specs.MAX_SPEC_BYTES)
    spec, diags, _ = read_spec(str(tmp_path / "many.batch"))
    assert spec is None and [d.code for d in diags] == ["E0804"]
    assert f"more than {specs.MAX_SETTINGS}" in diags[0].message and "limit" in diags[0].message
    spec, diags, _ = read_spec(str(tmp_path / "big.batch"))
    assert spec is None and diags[0].code == "E0804" and "limit" in diags[0].message


def test_force_rebuilds_only_the_items_that_changed(built, client, tmp_path) -> None:
    """GIVEN a finished dataset WHEN a spec whose choice(150, 250) became choice(150, 350)
    runs into it with --force THEN exactly the items that drew the changed value are built
    again (the others' definitions are as they were), with no more items in flight than the
    client's window at any time."""
    import shutil

    from hairc.batch.runner import ITEMS_PER_WORKER

    spec, out, _ = built
    copy = tmp_path / "ds"
    shutil.copytree(out, copy)
    changed = _spec(tmp_path, SPEC.replace("choice(150, 250)", "choice(150, 350)"))
    with pytest.raises(FolderError):
        run_batch(changed, copy, client=client)
    ran: list[int] = []
    in_flight: list[int] = []

    def on_row(row: dict) -> None:
        ran.append(row["index"])
        in_flight.append(len(client.futures))

    run_batch(changed, copy, client=client, force=True, on_row=on_row)
    drew_250 = [r["index"] for r in _rows(out) if r["values"]["hairs"] == "250"]
    assert drew_250 and sorted(ran) == drew_250
    assert max(in_flight) <= ITEMS_PER_WORKER * 2
    assert all(r["values"]["hairs"] in ("150", "350") for r in _rows(copy))


def test_a_folder_in_use_is_refused(built, tmp_path) -> None:
    """GIVEN a dataset folder held by a run in progress (its lock) WHEN a second run targets
    it THEN it is refused with E0805 before touching anything; once the first ends, a run
    goes ahead (here: nothing to do)."""
    import shutil

    from hairc.batch.manifest import Folder

    spec, out, _ = built
    shutil.copytree(out, tmp_path / "ds")
    first = Folder(tmp_path / "ds")
    first.lock()
    with pytest.raises(FolderError, match="another hairc batch") as caught:
        run_batch(spec, tmp_path / "ds")
    assert caught.value.code == "E0805"
    first.unlock()
    assert run_batch(spec, tmp_path / "ds").kept == 20


def test_the_docs_specs_read_and_their_commands_are_real(tmp_path, monkeypatch, capsys) -> None:
    """GIVEN every ```batch block of the README and the docs WHEN read and pre-checked THEN
    none has an error; and docs/BATCH.md's `--item 17 --print` transcript is what the command
    prints for its spec."""
    import re

    from hairc.batch.spec import precheck

    root = Path(__file__).resolve().parents[1]
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    fence = re.compile(r"```batch\n(.*?)```", re.S)
    blocks = [(p.name, b) for p in pages for b in fence.findall(p.read_text())]
    assert len(blocks) >= 2
    for name, block in blocks:
        spec = _spec(tmp_path, block, "doc.batch")
        assert precheck(spec) == ([], ""), name
    page = (root / "docs" / "BATCH.md").read_text()
    shown = [ln for ln in page.splitlines() if ln.startswith(("hairc build", "hairc render"))]
    first = next(b for n, b in blocks if n == "BATCH.md")
    (tmp_path / "waves.batch").write_text(first)
    monkeypatch.chdir(tmp_path)
    assert main(["batch", "waves.batch", "-o", "waves/", "--item", "17", "--print"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == [ln for ln in shown if "/000017." in ln] and len(printed) == 3


def test_a_result_lost_after_it_finished_comes_round_again() -> None:
    """GIVEN futures as Dask's as_completed yields them, one of which finished on a worker
    that died before its result was read (its status "lost", then computed again elsewhere)
    WHEN the runner collects them THEN that item is waited for again and its row appended
    once, not taken for a cancelled batch; a really cancelled one stops the batch."""
    from collections import deque
    from types import SimpleNamespace

    from hairc.batch import runner
    from hairc.errors import OutputError

    class Future:
        def __init__(self, key: str, status: str) -> None:
            self.key, self.status = key, status

        def result(self) -> dict:
            return {"index": int(self.key), "status": "done", "timings": {}}

        def release(self) -> None:
            pass

    class Flying:
        def __init__(self, futures) -> None:
            self.queue = deque(futures)

        def __iter__(self):
            while self.queue:
                yield self.queue.popleft()

        def add(self, future: Future) -> None:
            if future.status == "lost":
                future.status = "finished"  # computed again elsewhere
            self.queue.append(future)

    class Rows(list):
        def append(self, row) -> None:  # the manifest: rows as they come
            super().append(row["index"])

    class Progress:
        def item(self, done: bool) -> None:
            pass

    item = SimpleNamespace(index=4)  # what the runner reads of an item here
    rows = Rows()
    flying = Flying([Future("1", "finished"), Future("2", "lost"), Future("3", "finished")])
    pending = {"1": item, "2": item, "3": item}
    runner._collect(flying, pending, lambda: None, rows, Progress(), {}, None)
    assert rows == [1, 3, 2] and not pending
    with pytest.raises(OutputError, match="cancelled"):
        runner._collect(Flying([Future("4", "cancelled")]), {"4": item}, lambda: None,
                        Rows(), Progress(), {}, None)  # fmt: skip
