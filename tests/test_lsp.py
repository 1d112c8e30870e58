"""`hairc lsp`: a real client exchange over stdio (JSON-RPC with Content-Length framing) with
the server run as `python -m hairc.cli lsp`, as an editor runs it."""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="hairc lsp needs pygls (pip install -e '.[test]')")

from hairc.compiler.fmt import format_source  # noqa: E402
from hairc.compiler.pipeline import compile_target  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TIMEOUT = 30.0


class Client:
    """A minimal LSP client: requests wait for their response; notifications are queued."""

    def __init__(self, cwd: Path):
        env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hairc.cli", "lsp"],
            cwd=cwd,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
        )
        self.next_id = 0
        self.responses: dict[int, queue.Queue] = {}
        self.notes: queue.Queue = queue.Queue()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        out = self.proc.stdout
        assert out is not None
        while True:
            headers = {}
            while True:
                line = out.readline()
                if not line:
                    return
                line = line.strip()
                if not line:
                    break
                key, _, value = line.decode("ascii").partition(":")
                headers[key.strip().lower()] = value.strip()
            body = json.loads(out.read(int(headers["content-length"])))
            if "id" in body and "method" not in body:
                self.responses.setdefault(body["id"], queue.Queue()).put(body)
            elif "method" in body and "id" in body:  # a request from the server: accept it
                self.send({"jsonrpc": "2.0", "id": body["id"], "result": None})
            else:
                self.notes.put(body)

    def send(self, message: dict) -> None:
        data = json.dumps(message).encode("utf-8")
        assert self.proc.stdin is not None
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(data) + data)
        self.proc.stdin.flush()

    def request(self, method: str, params: dict | None) -> dict:
        self.next_id += 1
        rid = self.next_id
        self.responses.setdefault(rid, queue.Queue())
        self.send({"jsonrpc": "2.0", "id": rid, "method": method, "params": params})
        reply = self.responses[rid].get(timeout=TIMEOUT)
        assert "error" not in reply, reply
        return reply["result"]

    def notify(self, method: str, params: dict) -> None:
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    def diagnostics(self, uri: str, version: int | None = None) -> list[dict]:
        while True:
            note = self.notes.get(timeout=TIMEOUT)
            p = note.get("params", {})
            is_ours = note.get("method") == "textDocument/publishDiagnostics" and p["uri"] == uri
            if is_ours and (version is None or p.get("version") == version):
                return p["diagnostics"]

    def close(self) -> int:
        self.request("shutdown", None)
        self.notify("exit", {})
        try:
            return self.proc.wait(timeout=TIMEOUT)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


COMMON = "let pull = 1.5\nlet len = 12cm\n"

BAD = """\
import "common.hair" as common
style mine {
    /* é𝔥 */ step = 2cm + 3deg
    hairs = 1000
}
"""

GOOD = """\
import "common.hair" as common
let reach = 3cm
style mine {
    hairs=1000
    length = common.len
    field pull = gather(radius: reach, strength: common.pull)
    use fringe(length: 9cm)
    let lift = 0.5
    repeat 2 as i { field up = uniform_field(direction: (0, 1, 0), strength: lift * i) }
    render { camera = front }
}
"""


def _pos(text: str, needle: str, after: int = 0) -> dict:
    """The LSP position (UTF-16 columns) of the `after`-th character of the first `needle`."""
    i = text.index(needle) + after
    line = text.count("\n", 0, i)
    before = text[text.rfind("\n", 0, i) + 1 : i]
    return {"line": line, "character": len(before.encode("utf-16-le")) // 2}


@pytest.fixture
def client(tmp_path: Path):
    (tmp_path / "common.hair").write_text(COMMON)
    c = Client(tmp_path)
    root = tmp_path.as_uri()
    c.request("initialize", {"processId": os.getpid(), "rootUri": root, "capabilities": {}})
    c.notify("initialized", {})
    yield c, tmp_path
    if c.proc.poll() is None:
        c.proc.kill()


def _open(c: Client, path: Path, text: str, version: int = 1) -> str:
    uri = path.as_uri()
    doc = {"uri": uri, "languageId": "hair", "version": version, "text": text}
    c.notify("textDocument/didOpen", {"textDocument": doc})
    return uri


def test_the_diagnostics_are_hairc_checks(client, tmp_path):
    """GIVEN an unsaved buffer with a unit error (the file on disk is empty)
    WHEN the client opens it, then fixes it
    THEN the server publishes E0301 with exactly the range and hint that `hairc check` reports
    for that text (its columns in UTF-16 units: the line has a character outside the BMP
    before the error), then no diagnostics; hovering the error shows the code's
    explanation."""
    c, folder = client
    path = folder / "bad.hair"
    path.write_text("")
    uri = _open(c, path, BAD)
    got = c.diagnostics(uri)
    (path).write_text(BAD)
    expected = compile_target(str(path), all_styles=True).diagnostics
    assert [d["code"] for d in got] == [str(d.code) for d in expected] == ["E0301"]
    span = expected[0].span
    row = BAD.splitlines()[span.line - 1]

    def utf16(col: int) -> int:  # a 1-based Python column as 0-based UTF-16 code units
        return len(row[: col - 1].encode("utf-16-le")) // 2

    assert utf16(span.col) == span.col  # the comment: one unit more than its characters
    assert got[0]["range"] == {
        "start": {"line": span.line - 1, "character": utf16(span.col)},
        "end": {"line": span.end_line - 1, "character": utf16(span.end_col)},
    }
    assert got[0]["message"] == f"{expected[0].message}\nhint: {expected[0].hint}"
    assert got[0]["source"] == "hairc"
    check = subprocess.run(
        [sys.executable, "-m", "hairc.cli", "check", "bad.hair"],
        cwd=folder,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO / "src")),
    )
    assert check.returncode == 1
    assert f"bad.hair:{span.line}:{span.col}: error: {expected[0].message}  [E0301]" in check.stderr

    hover = c.request(
        "textDocument/hover", {"textDocument": {"uri": uri}, "position": _pos(BAD, "3deg")}
    )
    assert "E0301" in hover["contents"]["value"]
    assert "mismatched units" in hover["contents"]["value"]

    change = {"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": GOOD}]}
    c.notify("textDocument/didChange", change)
    assert c.diagnostics(uri, version=2) == []
    assert c.close() == 0


def test_hover_completion_definition_and_formatting(client, tmp_path):
    """GIVEN a buffer that imports a module, uses a let, a primitive and a stdlib component
    WHEN the client asks for hover, completion, definition and formatting
    THEN hover documents the primitive (its parameters from the registry), the parameter, the
    setting and the let; completion offers the primitive's parameters inside its call and the
    render block's settings inside `render {}`; definition goes to the lets (the module's and
    the style's own), to the repeat's variable, to the imported
    module's let, to the import's file and to the stdlib component; formatting gives `hairc
    fmt`'s text."""
    c, folder = client
    path = folder / "good.hair"
    path.write_text(GOOD)
    uri = _open(c, path, GOOD)
    assert c.diagnostics(uri) == []
    td = {"uri": uri}

    def hover(needle: str, after: int = 0) -> str:
        got = c.request(
            "textDocument/hover", {"textDocument": td, "position": _pos(GOOD, needle, after)}
        )
        return got["contents"]["value"] if got else ""

    text = hover("gather")
    assert "gather" in text and "(primitive)" in text and "`radius`" in text
    assert "`strength`" in text
    assert "strands to grow" in hover("hairs=")  # the setting's doc from the schema
    assert "default" in hover("radius:")  # the parameter
    assert "let reach = 3cm" in hover("reach, strength")
    assert "let len = 12cm" in hover("common.len", 8)
    assert "fringe" in hover("fringe(") and "component" in hover("fringe(")
    assert "camera" in hover("camera")

    def complete(position: dict) -> list[str]:
        got = c.request("textDocument/completion", {"textDocument": td, "position": position})
        return [i["label"] for i in got["items"]]

    inside = _pos(GOOD, "radius: reach")  # the start of the first argument of gather(...)
    labels = complete(inside)
    assert {"radius", "strength", "falloff", "transform", "domain"} <= set(labels)
    in_render = _pos(GOOD, "camera = front")
    assert {"camera", "size", "hair_colour", "lights"} <= set(complete(in_render))
    assert {"pull", "len"} <= set(complete(_pos(GOOD, "common.len", 7)))

    def define(needle: str, after: int = 0) -> dict:
        pos = _pos(GOOD, needle, after)
        return c.request("textDocument/definition", {"textDocument": td, "position": pos})

    got = define("reach, strength")
    assert got["uri"] == uri and got["range"]["start"] == {"line": 1, "character": 4}
    got = define("common.pull", 8)
    assert got["uri"] == (folder / "common.hair").as_uri()
    assert got["range"]["start"] == {"line": 0, "character": 4}
    assert define('"common.hair"', 2)["uri"] == (folder / "common.hair").as_uri()
    got = define("lift * i")  # a let of the style's own body
    assert got["uri"] == uri and got["range"]["start"] == {"line": 7, "character": 8}
    assert define("lift * i", 7)["range"]["start"] == {"line": 8, "character": 4}  # repeat's i
    got = define("fringe(")
    assert got["uri"].endswith("stdlib_components/components.hair")

    edits = c.request(
        "textDocument/formatting",
        {"textDocument": td, "options": {"tabSize": 4, "insertSpaces": True}},
    )
    formatted, _ = format_source(GOOD, str(path))
    assert formatted is not None and formatted != GOOD
    assert len(edits) == 1 and edits[0]["newText"] == formatted
    assert edits[0]["range"]["start"] == {"line": 0, "character": 0}
    assert c.close() == 0


def test_an_error_in_an_import_is_shown_at_the_import(client, tmp_path):
    """GIVEN a buffer whose imported module has a syntax error
    WHEN the client opens it
    THEN the server publishes the module's diagnostic (its code, and its file:line:col in the
    message) on the buffer's import line, as `hairc check` reports it for the buffer."""
    c, folder = client
    (folder / "broken.hair").write_text("let x = (1cm\n")
    text = 'let a = 1\nimport "broken.hair" as broken\nstyle s { hairs = 10 }\n'
    path = folder / "uses.hair"
    path.write_text(text)
    uri = _open(c, path, text)
    got = c.diagnostics(uri)
    expected = compile_target(str(path), all_styles=True).diagnostics
    assert [d["code"] for d in got] == [str(d.code) for d in expected]
    assert got and all(d["range"]["start"]["line"] == 1 for d in got)
    span = expected[0].span
    assert Path(span.file).resolve() == folder / "broken.hair"
    # named relative to the buffer's folder, as its import names it
    assert got[0]["message"].startswith(f"broken.hair:{span.line}:{span.col}: ")
    assert c.close() == 0
