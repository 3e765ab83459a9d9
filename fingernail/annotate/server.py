"""The annotation page's local web server (Python standard library ``http.server``).

Routes (all JSON but the page, its assets and the images):

- ``GET /`` the page; ``GET /static/<asset>`` its script and style (shipped in the package);
- ``GET /api/session`` the session, the image size, the images offered and the settings;
- ``GET /api/image/<NNNNNN.png>`` an offered image, as stored;
- ``GET /api/annotation/<NNNNNN.png>`` its saved clicks, or ``null``;
- ``POST /api/preview`` ``{image, finger, nail}`` -> checks and smoothed landmarks;
- ``POST /api/save`` ``{image, finger, nail, annotator}`` -> writes ``annotations/NNNNNN.json``;
- ``POST /api/not_in_view`` ``{image, annotator}`` -> writes it saying the finger is not wholly
  in view (no contours).

Only images offered by the :class:`~fingernail.annotate.work.AnnotationWork` are served or
written; the server listens on the loopback interface unless told otherwise.
"""

from __future__ import annotations

import json
import logging
import threading
from http import HTTPStatus
from http.server import ThreadingHTTPServer
from urllib.parse import unquote, urlsplit

from fingernail.annotate.work import AnnotationWork
from fingernail.io.errors import DataError
from fingernail.localpage import PageHandler, asset

log = logging.getLogger(__name__)

ASSETS = {"annotate.js": "text/javascript; charset=utf-8", "annotate.css": "text/css; charset=utf-8",
          "index.html": "text/html; charset=utf-8"}
MAX_BODY_BYTES = 1 << 20  # a request holds a few hundred clicks at most


def _asset(name: str) -> bytes:
    return asset("fingernail.annotate", name)


class AnnotationServer(ThreadingHTTPServer):
    """Serves one :class:`AnnotationWork` on ``(host, port)`` (port 0: any free port)."""

    daemon_threads = True

    def __init__(self, work: AnnotationWork, host: str = "127.0.0.1", port: int = 0,
                 annotator: str = "") -> None:
        super().__init__((host, port), _Handler)
        self.work = work
        self.annotator = annotator
        self.lock = threading.Lock()  # one preview or save at a time: they share the image cache

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host}:{port}/"

    def session_json(self) -> dict:
        w = self.work
        return {
            "session": str(w.session.id),
            "size": list(w.size),
            "bits": w.session.bits,
            "annotator": self.annotator,
            "settings": {"points": w.settings.points, "interpolation": w.settings.interpolation,
                         "snap_radius_px": w.settings.snap_radius_px},
            "images": [{"name": e.name, "needed": e.needed, "why": e.why, "annotated": e.annotated}
                       for e in w.entries],
        }


class _Handler(PageHandler):
    server: AnnotationServer

    # ----------------------------------------------------------------------- responses

    def _json(self, obj: object, status: int = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(obj).encode(), "application/json")

    def _error(self, status: int, text: str) -> None:
        self._json({"ok": False, "messages": [{"level": "error", "text": text}]}, status)

    def _image_name(self, path: str, prefix: str) -> str | None:
        name = unquote(path[len(prefix):])
        try:
            self.server.work.entry(name)
        except KeyError:
            self._error(HTTPStatus.NOT_FOUND, f"{name!r} is not an image offered for annotation")
            return None
        return name

    # ----------------------------------------------------------------------- routes

    def do_GET(self) -> None:  # noqa: N802 (http.server's name)
        path = urlsplit(self.path).path
        work = self.server.work
        if path in ("/", "/index.html"):
            self._send(HTTPStatus.OK, _asset("index.html"), ASSETS["index.html"])
        elif path.startswith("/static/") and path[8:] in ASSETS:
            self._send(HTTPStatus.OK, _asset(path[8:]), ASSETS[path[8:]])
        elif path == "/api/session":
            self._json(self.server.session_json())
        elif path.startswith("/api/image/"):
            name = self._image_name(path, "/api/image/")
            if name is not None:
                self._send(HTTPStatus.OK, work.image_path(name).read_bytes(), "image/png")
        elif path.startswith("/api/annotation/"):
            name = self._image_name(path, "/api/annotation/")
            if name is not None:
                try:
                    a = work.annotation(name)
                except DataError as exc:
                    self._error(HTTPStatus.UNPROCESSABLE_ENTITY, str(exc))
                    return
                self._json(None if a is None else a.to_json())
        else:
            self._error(HTTPStatus.NOT_FOUND, f"no such page: {path}")

    def do_POST(self) -> None:  # noqa: N802
        path = urlsplit(self.path).path
        if path not in ("/api/preview", "/api/save", "/api/not_in_view"):
            self._error(HTTPStatus.NOT_FOUND, f"no such action: {path}")
            return
        length = int(self.headers.get("Content-Length") or 0)
        if not 0 < length <= MAX_BODY_BYTES:
            self._error(HTTPStatus.BAD_REQUEST, f"request body of {length} bytes (expected 1 B–1 MiB of JSON)")
            return
        try:
            body = json.loads(self.rfile.read(length))
            name = str(body["image"])
        except (ValueError, KeyError, TypeError):
            self._error(HTTPStatus.BAD_REQUEST, "expected JSON with 'image', 'finger' and 'nail'")
            return
        work = self.server.work
        try:
            work.entry(name)
        except KeyError:
            self._error(HTTPStatus.NOT_FOUND, f"{name!r} is not an image offered for annotation")
            return
        with self.server.lock:
            if path == "/api/preview":
                self._json(work.preview(name, body.get("finger"), body.get("nail")).to_json())
                return
            if path == "/api/not_in_view":
                saved, preview = work.save_not_in_view(name, str(body.get("annotator", "")))
            else:
                saved, preview = work.save(name, body.get("finger"), body.get("nail"), str(body.get("annotator", "")))
        if preview.ok:
            log.info("saved %s", saved)
        self._json({**preview.to_json(), "saved": str(saved) if preview.ok else None})
