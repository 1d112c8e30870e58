"""The viewer's web server: the page, its scripts, the current groom as binary arrays, and a
stream of server-sent events that says when the groom changed.

It listens on 127.0.0.1 only and answers a fixed set of paths: `/`, the files of `static/`
(read once at start; a name not among them is 404, so no path leaves that folder and no folder
is listed), `/groom.json` (what the page shows beside the groom), `/head.bin`, `/hair.bin`
(`?strands=N`: every strand, or N of them spread evenly, for a browser that draws fewer) and
`/events`. A request whose Host is not this server's is refused (403), so that a page of another
site cannot reach it through a name that resolves to 127.0.0.1.

Binary layout (little-endian, every array 4-byte aligned):
  head.bin: uint32 magic "HHD1", vertices V, faces F; float32 positions (V, 3) metres;
            float32 linear colours (V, 3); uint32 faces (F, 3).
  hair.bin: uint32 magic "HHR1", strands N, points P; float32 points (P, 3) metres; uint32
            points per strand (N,); float32 linear colour per strand (N, 3); float32 width per
            point (P,) metres, as the renderer draws them (scaled by
            `coverage_hairs` for the groom's count, not for the N drawn)."""

from __future__ import annotations

import json
import struct
import threading
import urllib.parse
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

import numpy as np

TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
         ".css": "text/css; charset=utf-8", ".txt": "text/plain; charset=utf-8"}  # fmt: skip
KEEPALIVE_S = 10.0


def static_files() -> dict[str, tuple[bytes, str]]:
    """URL path -> (bytes, content type) for every file of static/, read once."""
    out: dict[str, tuple[bytes, str]] = {}

    def walk(folder: Any, prefix: str) -> None:
        for entry in folder.iterdir():
            if entry.is_dir():
                walk(entry, f"{prefix}{entry.name}/")
            elif entry.is_file():
                suffix = "." + entry.name.rsplit(".", 1)[-1] if "." in entry.name else ".txt"
                kind = TYPES.get(suffix, "text/plain; charset=utf-8")
                out[f"{prefix}{entry.name}"] = (entry.read_bytes(), kind)

    walk(resources.files(__package__) / "static", "/static/")
    out["/"] = out.pop("/static/index.html")
    return out


# ---------------------------------------------------------------- the groom as arrays
class Groom:
    """What the page draws of one build: arrays ready to send (see the module's layout)."""

    def __init__(self, groom: Any):
        from ...runtime.colour import strand_colours, strand_widths
        from ...runtime.pipeline import render_settings, scalp_face_colours
        from ...runtime.streams import stage

        style = groom.style
        settings = render_settings(groom)
        strands = groom.strands
        self.settings = settings
        self.count = strands.count
        self.points = np.ascontiguousarray(strands.points, dtype=np.float32)
        self.offsets = np.asarray(strands.offsets, dtype=np.int64)
        self.colours = strand_colours(
            strands, settings, np.random.default_rng(stage(style.seed, "render"))
        )
        self.widths = strand_widths(strands, settings)
        head = groom.head
        faces = np.asarray(head.faces, dtype=np.uint32)
        face_colour = scalp_face_colours(style, head, groom.centroid).astype(np.float32)
        vertex_colour = np.zeros((head.vertices.shape[0], 3), dtype=np.float32)
        np.add.at(vertex_colour, faces.ravel(), np.repeat(face_colour, 3, axis=0))
        used = np.bincount(faces.ravel(), minlength=head.vertices.shape[0]).astype(np.float32)
        vertex_colour /= np.maximum(used, 1.0)[:, None]
        self.head_bytes = b"".join([
            b"HHD1", struct.pack("<II", head.vertices.shape[0], faces.shape[0]),
            np.ascontiguousarray(head.vertices, dtype="<f4").tobytes(),
            vertex_colour.astype("<f4").tobytes(), faces.astype("<u4").tobytes(),
        ])  # fmt: skip

    def hair_bytes(self, shown: int | None) -> bytes:
        from ...runtime.render.frame import coverage_scale

        n = self.count
        if shown is None or shown >= n:
            pick = np.arange(n)
        else:
            pick = np.unique(np.linspace(0, n - 1, max(shown, 1)).round().astype(np.int64))
        starts, ends = self.offsets[pick], self.offsets[pick + 1]
        counts = (ends - starts).astype(np.int64)
        first = np.zeros_like(counts)  # where each picked strand starts in the output
        np.cumsum(counts[:-1], out=first[1:])
        index = np.repeat(starts - first, counts) + np.arange(int(counts.sum()), dtype=np.int64)
        scale = coverage_scale(self.settings, n)  # the renderer's widths, however many shown
        return b"".join([
            b"HHR1", struct.pack("<II", len(pick), int(counts.sum())),
            self.points[index].astype("<f4").tobytes(), counts.astype("<u4").tobytes(),
            self.colours[pick].astype("<f4").tobytes(),
            (self.widths[index] * np.float32(scale)).astype("<f4").tobytes(),
        ])  # fmt: skip


def describe(style: Any, settings: Any) -> dict[str, Any]:
    """What the page needs beside the arrays: the camera, lights and colours of the style."""
    cam = settings.camera
    return {
        "name": style.name,
        "hairs": style.hairs,
        "camera": {"eye": cam.eye, "target": cam.target, "up": cam.up, "fov": cam.fov},
        "lights": [
            {"direction": x.direction, "colour": x.colour, "intensity": x.intensity}
            for x in settings.lights
        ],
        "ambient": settings.ambient,
        "background": settings.background,
        "hair_colour": settings.hair_colour,
    }


# ---------------------------------------------------------------- the shared state
class State:
    """The current groom and the build's messages, shared by the builder and the request
    threads; `generation` counts builds and wakes the event streams when it moves."""

    def __init__(self) -> None:
        self.changed = threading.Condition()
        self.generation = 0
        self.groom: Groom | None = None
        self.meta: dict[str, Any] = {}
        self.errors = ""
        self.closing = False

    def publish(self, groom: Groom | None, meta: dict[str, Any], errors: str) -> None:
        with self.changed:
            if groom is not None:
                self.groom, self.meta = groom, meta
            self.errors = errors
            self.generation += 1
            self.changed.notify_all()

    def close(self) -> None:
        with self.changed:
            self.closing = True
            self.changed.notify_all()

    def info(self) -> dict[str, Any]:
        with self.changed:
            groom = self.groom
            return {
                **self.meta,
                "generation": self.generation,
                "errors": self.errors,
                "strands": 0 if groom is None else groom.count,
            }


class Handler(BaseHTTPRequestHandler):
    server: ViewServer
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # quiet: the terminal is the user's
        pass

    def _send(self, status: int, body: bytes, kind: str = "text/plain; charset=utf-8") -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _host_ok(self) -> bool:
        port = self.server.server_address[1]
        return self.headers.get("Host", "") in {f"127.0.0.1:{port}", f"localhost:{port}"}

    def do_HEAD(self) -> None:
        self.do_GET()

    def do_GET(self) -> None:
        if not self._host_ok():
            self._send(HTTPStatus.FORBIDDEN, b"forbidden\n")
            return
        url = urllib.parse.urlsplit(self.path)
        state = self.server.state
        found = self.server.files.get(url.path)
        if found is not None:
            self._send(HTTPStatus.OK, *found)
        elif url.path == "/groom.json":
            self._send(HTTPStatus.OK, json.dumps(state.info()).encode(), "application/json")
        elif url.path in ("/head.bin", "/hair.bin"):
            groom = state.groom
            if groom is None:
                self._send(HTTPStatus.SERVICE_UNAVAILABLE, b"no groom yet\n")
                return
            if url.path == "/head.bin":
                body = groom.head_bytes
            else:
                shown = urllib.parse.parse_qs(url.query).get("strands", [""])[0]
                body = groom.hair_bytes(int(shown) if shown.isdigit() else None)
            self._send(HTTPStatus.OK, body, "application/octet-stream")
        elif url.path == "/events":
            self._events(state)
        else:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n")

    def _events(self, state: State) -> None:
        """Server-sent events: `groom` with the generation now and at every change."""
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.close_connection = True
        seen = -1
        try:
            while True:
                with state.changed:
                    if state.generation == seen and not state.closing:
                        state.changed.wait(KEEPALIVE_S)
                    if state.closing:
                        return
                    now = state.generation
                if now != seen:
                    self.wfile.write(f"event: groom\ndata: {now}\n\n".encode())
                    seen = now
                else:
                    self.wfile.write(b": keepalive\n\n")
                self.wfile.flush()
        except OSError:  # the page went away
            return


class ViewServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, port: int, state: State):
        self.state = state
        self.files = static_files()
        super().__init__(("127.0.0.1", port), Handler)


__all__ = ["Groom", "State", "ViewServer", "describe"]
