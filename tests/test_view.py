"""`hairc view`: the server (only its own paths, the groom's arrays, the event stream) and the
page in a real headless Chromium (tests/browser.py): it draws hair over a head with no console
error, its strand control decimates, and it reloads when the script is saved."""

from __future__ import annotations

import http.client
import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from browser import Browser, find_chromium
from hairc.cli import main
from hairc.compiler.pipeline import compile_target
from hairc.runtime.pipeline import grow, render_settings
from hairc.runtime.render.frame import coverage_scale

SCRIPT = """\
style v {
    seed = 5
    hairs = 600
    length = 4cm
    field gravity = uniform_field(direction: (0, -1, 0), strength: 0.3)
    field out = point_charge(strength: 0.5)
    render {
        camera = three_quarter
        hair_colour = #2a40c0
    }
}
"""


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A ViewServer on a free port with a small groom published."""
    from hairc.author.view.server import Groom, State, ViewServer, describe

    folder = tmp_path_factory.mktemp("view")
    (folder / "v.hair").write_text(SCRIPT)
    style = compile_target(str(folder / "v.hair")).style
    groom = grow(style)
    state = State()
    state.publish(Groom(groom), {**describe(style, render_settings(groom)), "hash": "h1"}, "")
    server = ViewServer(0, state)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield server, state, groom
    state.close()
    server.shutdown()
    server.server_close()


def _get(server, path: str, host: str | None = None) -> tuple[int, bytes]:
    port = server.server_address[1]
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.putrequest("GET", path, skip_host=True)
    conn.putheader("Host", host or f"127.0.0.1:{port}")
    conn.endheaders()
    response = conn.getresponse()
    body = response.read()
    conn.close()
    return response.status, body


@pytest.mark.parametrize(
    "path",
    ["/../etc/passwd", "/static/../server.py", "/static/../../__init__.py", "/static/",
     "/static", "/static/three/", "/%2e%2e/%2e%2e/etc/passwd", "/static/%2e%2e/server.py",
     "/nope", "/index.html", "/static/three/../view.js", "//etc/passwd"],
)  # fmt: skip
def test_nothing_outside_its_own_files_is_served(served, path):
    """GIVEN the viewer's server
    WHEN a path outside its assets and the groom is asked for (a ../ path, a folder, an
    unknown name)
    THEN it answers 404, never a file or a listing."""
    status, body = _get(served[0], path)
    assert status == 404 and body == b"not found\n"


def test_its_own_files_and_the_groom_are_served(served):
    """GIVEN the viewer's server
    WHEN the page, its scripts, three.js with its licence and the groom are asked for
    THEN each is there; another Host (a rebinding site's name) is refused."""
    server = served[0]
    for path in ["/", "/static/view.js", "/static/three/three.module.js",
                 "/static/three/OrbitControls.js", "/static/three/LICENSE", "/groom.json",
                 "/head.bin", "/hair.bin?strands=10"]:  # fmt: skip
        status, body = _get(server, path)
        assert status == 200 and body, path
    assert b"MIT License" in _get(server, "/static/three/LICENSE")[1]
    assert _get(server, "/", host="attacker.example:80")[0] == 403


def test_hair_bin_holds_the_strands_decimated_evenly(served):
    """GIVEN a groom of 600 strands served
    WHEN /hair.bin is asked for all of them and for 50
    THEN it holds exactly those strands' points, their per-strand colours, and the widths the
    renderer draws them with (coverage_hairs over the groom's count)."""
    from hairc.runtime.colour import strand_widths

    server, _, groom = served
    strands = groom.strands
    for asked, expected in ((None, np.arange(strands.count)), (50, None)):
        status, body = _get(server, "/hair.bin" + ("" if asked is None else f"?strands={asked}"))
        assert status == 200 and body[:4] == b"HHR1"
        n, p = struct.unpack("<II", body[4:12])
        if expected is None:
            expected = np.unique(np.linspace(0, strands.count - 1, asked).round().astype(int))
        assert n == len(expected)
        at = 12
        points = np.frombuffer(body, "<f4", p * 3, at).reshape(p, 3)
        at += p * 12
        counts = np.frombuffer(body, "<u4", n, at)
        at += n * 4 + n * 12
        widths = np.frombuffer(body, "<f4", p, at)
        assert len(body) == at + p * 4
        want = [strands.points[strands.offsets[i] : strands.offsets[i + 1]] for i in expected]
        assert np.array_equal(points, np.concatenate(want))
        assert np.array_equal(counts, [len(w) for w in want])
        scale = coverage_scale(render_settings(groom), strands.count)
        full = strand_widths(strands, render_settings(groom))
        picked = np.concatenate(
            [full[strands.offsets[i] : strands.offsets[i + 1]] for i in expected]
        )
        np.testing.assert_allclose(widths, picked * np.float32(scale), rtol=1e-6)


def test_the_event_stream_says_when_the_groom_changed(served):
    """GIVEN a page listening to /events
    WHEN a new build is published
    THEN a `groom` event with the new generation arrives."""
    server, state, _ = served
    sock = socket.create_connection(("127.0.0.1", server.server_address[1]), timeout=10)
    port = server.server_address[1]
    sock.sendall(f"GET /events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
    stream = sock.makefile("rb")
    seen: list[str] = []

    def until_data() -> str:
        while True:
            line = stream.readline().decode()
            seen.append(line)
            if line.startswith("data: "):
                return line[6:].strip()

    first = int(until_data())
    state.publish(None, {}, "")
    assert int(until_data()) == first + 1
    assert "event: groom\n" in seen
    sock.close()


def test_a_port_in_use_is_a_command_line_error(tmp_path, capsys):
    """GIVEN a port on 127.0.0.1 already listened on
    WHEN `hairc view --port` names it
    THEN it exits 2 with one line saying so and what to do."""
    (tmp_path / "v.hair").write_text(SCRIPT)
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    try:
        port = busy.getsockname()[1]
        code = main(["view", str(tmp_path / "v.hair"), "--port", str(port), "--no-browser"])
    finally:
        busy.close()
    err = capsys.readouterr().err
    assert code == 2
    assert f"port {port} on 127.0.0.1 is in use" in err and "--port" in err
    assert "Traceback" not in err


# ---------------------------------------------------------------- in a real browser
def _colour_masks(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    skin = (r > 0.4) & (r - b > 0.15) & (r >= g)
    hair = (b - r > 0.12) & (b > g)
    return skin, hair


@pytest.mark.skipif(
    find_chromium() is None,
    reason="needs a Chromium to test the viewer in (Debian: apt-get install chromium; "
    "make test installs it when run as root)",
)
def _view_process(folder: Path) -> tuple[subprocess.Popen, dict[str, str]]:
    """`hairc view v.hair` on any free port in `folder`, as a process (stdout and stderr
    together, text), and the environment it runs in (this checkout's sources)."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    # Ctrl-C as a terminal sends it (as test_watch.py): a process started in the background of
    # a shell without job control has SIGINT ignored, its children too, and Python then
    # installs no KeyboardInterrupt for it: the Ctrl-C test waited out --exit-after (121 s)
    proc = subprocess.Popen(
        [sys.executable, "-m", "hairc.cli", "view", "v.hair", "--port", "0", "--no-browser",
         "--exit-after", "120"],
        cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    return proc, env


def test_the_page_draws_hair_over_the_head_and_reloads_on_save(tmp_path):
    """GIVEN `hairc view` serving a short blue-haired style, opened in headless Chromium
    WHEN the page has loaded the groom, the strand control is set to 120, and the script is
    then saved with another hair count, then with an error, then fixed
    THEN the screenshot shows blue hair on top of a skin-coloured head, the console has no
    error, the control draws 120 strands, and the page reloads the new groom by itself; a save
    with a mistake shows `hairc check`'s report over the groom, and the fix takes it away."""
    pytest.importorskip("websocket", reason="needs websocket-client (pip install -e '.[test]')")
    script = tmp_path / "v.hair"
    script.write_text(SCRIPT)
    server, env = _view_process(tmp_path)
    browser = None
    try:
        assert server.stdout is not None
        url = re.search(r"serving (http://127\.0\.0\.1:\d+/)", server.stdout.readline()).group(1)
        while "strands in" not in server.stdout.readline():  # grown (kernels may compile)
            assert server.poll() is None
        browser = Browser((640, 640))
        browser.call("Page.navigate", url=url)
        first = browser.wait_for("document.body && document.body.dataset.hash", 30)
        assert browser.evaluate("document.body.dataset.strands") == "600"
        assert browser.evaluate("document.title") == f"hairc view: v ({first})"
        rgb = browser.screenshot()
        scene = rgb[100:600]  # below the panel, above the error box
        skin, hair = _colour_masks(scene)
        assert skin.mean() > 0.03 and hair.mean() > 0.02, (skin.mean(), hair.mean())
        rows = np.arange(scene.shape[0])[:, None]
        assert (rows * hair).sum() / hair.sum() < (rows * skin).sum() / skin.sum()  # on top
        cols = np.nonzero(hair.any(axis=0))[0]
        skin_cols = np.nonzero(skin.any(axis=0))[0]
        assert cols.min() < skin_cols.mean() < cols.max()  # over the head, not beside it
        assert browser.errors == [], browser.errors

        browser.evaluate(
            "const s = document.getElementById('strands'); s.value = 120;"
            "s.dispatchEvent(new Event('input'))"
        )
        browser.wait_for("document.body.dataset.strands === '120'", 20)

        script.write_text(SCRIPT.replace("hairs = 600", "hairs = 900"))
        second = browser.wait_for(f"document.body.dataset.hash !== '{first}' && "
                                  "document.body.dataset.hash", 60)  # fmt: skip
        assert second != first
        assert browser.evaluate("document.getElementById('info').textContent").startswith(
            "v: 900 strands"
        )
        assert browser.evaluate("document.body.dataset.strands") == "120"  # the reader's choice
        assert browser.errors == [], browser.errors

        script.write_text(SCRIPT.replace("length = 4cm", "length = 4cm cm"))
        checked = subprocess.run(
            [sys.executable, "-m", "hairc.cli", "check", "v.hair"], cwd=tmp_path, env=env,
            capture_output=True, text=True,
        )  # fmt: skip
        assert checked.returncode == 1 and "[E0" in checked.stderr
        report = json.dumps(checked.stderr.strip())
        browser.wait_for(  # the report `hairc check` prints, shown over the groom
            "getComputedStyle(document.getElementById('errors')).display === 'block' && "
            f"document.getElementById('errors').textContent.trim() === {report}",
            30,
        )  # fmt: skip
        script.write_text(SCRIPT.replace("hairs = 600", "hairs = 900"))
        browser.wait_for(
            "getComputedStyle(document.getElementById('errors')).display === 'none'", 30
        )
        assert browser.evaluate("document.body.dataset.hash") == second  # the same groom again
        path = os.environ.get("HAIRC_VIEW_SHOT")
        if path:  # to look at: HAIRC_VIEW_SHOT=/tmp/view.png pytest tests/test_view.py
            Path(path).write_bytes(
                __import__("base64").b64decode(
                    browser.call("Page.captureScreenshot", format="png")["data"]
                )
            )
    finally:
        if browser is not None:
            browser.close()
        server.terminate()
        server.wait(timeout=20)


def test_ctrl_c_stops_the_server_cleanly(tmp_path):
    """GIVEN a running `hairc view`
    WHEN it gets Ctrl-C (SIGINT)
    THEN it closes its port, says so and exits 0 without a traceback."""
    (tmp_path / "v.hair").write_text(SCRIPT)
    proc, _ = _view_process(tmp_path)
    try:
        assert proc.stdout is not None
        port = int(re.search(r":(\d+)/", proc.stdout.readline()).group(1))
        while "watching" not in proc.stdout.readline():
            assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        rest = proc.stdout.read()
        assert proc.wait(timeout=20) == 0
        assert "stopped serving" in rest and "Traceback" not in rest
        with pytest.raises(OSError):
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
    finally:
        if proc.poll() is None:
            proc.kill()
