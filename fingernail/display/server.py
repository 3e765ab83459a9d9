"""The subject display's local web server (Python standard library ``http.server``).

Routes:

- ``GET /`` the page; ``GET /static/<asset>`` its script and style (shipped in the package);
- ``GET /api/frame`` the newest :class:`~fingernail.display.feed.DisplayFrame` as JSON
  (``null`` before the session starts);
- ``GET /events`` the frames as server-sent events (``text/event-stream``): the newest frame
  whenever there is one, at most :data:`STREAM_HZ` per second, so the page keeps up whatever
  the rig's rate; the stream ends after the session's last frame.

Nothing is fetched from anywhere else; the server listens on the loopback interface unless
told otherwise.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from http import HTTPStatus
from http.server import ThreadingHTTPServer
from urllib.parse import urlsplit

from fingernail.display.feed import DisplayFeed
from fingernail.localpage import PageHandler, asset

log = logging.getLogger(__name__)

ASSETS = {"display.js": "text/javascript; charset=utf-8", "display.css": "text/css; charset=utf-8",
          "index.html": "text/html; charset=utf-8"}
STREAM_HZ = 60.0
"""Most frames per second sent to a page (a screen's refresh; the display needs ≥ 30)."""
KEEPALIVE_S = 10.0


def _asset(name: str) -> bytes:
    return asset("fingernail.display", name)


class DisplayServer(ThreadingHTTPServer):
    """Serves one :class:`DisplayFeed` on ``(host, port)`` (port 0: any free port)."""

    daemon_threads = True

    def __init__(self, feed: DisplayFeed, host: str = "127.0.0.1", port: int = 0) -> None:
        super().__init__((host, port), _Handler)
        self.feed = feed

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host}:{port}/"


class _Handler(PageHandler):
    server: DisplayServer

    def do_GET(self) -> None:  # noqa: N802 (http.server's name)
        path = urlsplit(self.path).path
        if path in ("/", "/index.html"):
            self._send(HTTPStatus.OK, _asset("index.html"), ASSETS["index.html"])
        elif path.startswith("/static/") and path[8:] in ASSETS:
            self._send(HTTPStatus.OK, _asset(path[8:]), ASSETS[path[8:]])
        elif path == "/api/frame":
            frame = self.server.feed.latest()
            self._send(HTTPStatus.OK, json.dumps(None if frame is None else frame.to_json()).encode(),
                       "application/json")
        elif path == "/events":
            self._stream()
        else:
            body = json.dumps({"ok": False, "error": f"no such page: {path}"}).encode()
            self._send(HTTPStatus.NOT_FOUND, body, "application/json")

    def _stream(self) -> None:
        """Server-sent events: the newest frame, at most STREAM_HZ a second, until the session ends."""
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        feed, seq, period = self.server.feed, 0, 1.0 / STREAM_HZ
        try:
            while True:
                t0 = time.perf_counter()
                frame = feed.wait_newer(seq, KEEPALIVE_S)
                if frame is None:
                    if feed.closed:
                        break
                    self.wfile.write(b": keep-alive\n\n")
                    self.wfile.flush()
                    continue
                seq = frame.seq
                self.wfile.write(b"data: " + json.dumps(frame.to_json()).encode() + b"\n\n")
                self.wfile.flush()
                if frame.status == "done":
                    break
                time.sleep(max(0.0, period - (time.perf_counter() - t0)))
        except (BrokenPipeError, ConnectionResetError):
            log.debug("the display page closed its stream")


@contextmanager
def serving(feed: DisplayFeed, host: str = "127.0.0.1", port: int = 0,
            open_browser: bool = False) -> Iterator[DisplayServer]:
    """Serve ``feed`` in a background thread while the block runs (and open the page in the
    default browser when asked); the server stops when the block ends."""
    server = DisplayServer(feed, host, port)
    thread = threading.Thread(target=server.serve_forever, name="fingernail-display", daemon=True)
    thread.start()
    try:
        if open_browser:
            import webbrowser

            webbrowser.open(server.url)
        yield server
    finally:
        feed.close()
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
