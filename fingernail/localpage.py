"""What the project's local web pages share (the annotation page, the subject display): a
request handler on the standard library's ``http.server`` that logs at debug level and sends
whole, uncached responses, and the page's assets shipped in a package's ``static/``."""

from __future__ import annotations

import logging
from http.server import BaseHTTPRequestHandler
from importlib import resources

log = logging.getLogger(__name__)


def asset(package: str, name: str) -> bytes:
    """The bytes of ``static/<name>`` shipped in ``package``."""
    return resources.files(package).joinpath("static", name).read_bytes()


class PageHandler(BaseHTTPRequestHandler):
    """HTTP/1.1 handler of a local page: quiet request log, whole uncached responses."""

    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args) -> None:  # noqa: A002 (the base class's name)
        log.debug("%s %s", self.address_string(), format % args)

    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)
