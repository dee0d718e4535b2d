"""The small HTTP server of `mcdp serve --http-port`: ``/health`` (200 while every worker here
polls its pool, 503 otherwise) and ``/files/PATH``, the report files under the work directory
(read only, no listings, report file types only), which the runs' artifacts link to."""
from __future__ import annotations

import threading
from collections.abc import Callable
from functools import partial
from http import HTTPStatus
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

FILES_PREFIX = "/files/"
#: Its ``Server`` header, by which `mcdp` tells it apart from a Prefect API (``services.probe``).
SERVER_NAME = "mcdp-serve"
#: What /files/ serves: reports, their images and data; never stores, checkpoints or configs.
SERVED_SUFFIXES = frozenset({".html", ".json", ".png", ".jpg", ".jpeg", ".svg", ".css", ".js", ".csv", ".txt"})


class _Handler(SimpleHTTPRequestHandler):
    def __init__(self, *args, healthy: Callable[[], bool], **kwargs) -> None:
        self._healthy = healthy
        super().__init__(*args, **kwargs)

    def _served(self, local: Path) -> bool:
        return (local.suffix.lower() in SERVED_SUFFIXES and local.is_file()
                and local.resolve().is_relative_to(Path(self.directory).resolve()))

    def version_string(self) -> str:
        return SERVER_NAME

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the base class's name
        pass

    def _refuse(self) -> None:
        self.send_error(HTTPStatus.NOT_FOUND)

    def send_head(self):
        path = self.path.split("?", 1)[0]
        if path == "/health":
            ok = self._healthy()
            body = b"ok\n" if ok else b"workers are not polling\n"
            self.send_response(HTTPStatus.OK if ok else HTTPStatus.SERVICE_UNAVAILABLE)
            self.send_header("Content-Type", "text/plain")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            if self.command == "GET":
                self.wfile.write(body)
            return None
        if not path.startswith(FILES_PREFIX):
            return self._refuse()
        self.path = "/" + self.path[len(FILES_PREFIX):]
        if not self._served(Path(self.translate_path(self.path))):
            return self._refuse()
        return super().send_head()


def start_http_server(port: int, root: Path, healthy: Callable[[], bool], host: str = "0.0.0.0") -> ThreadingHTTPServer:
    """Serve ``/health`` and ``root``'s report files on ``host:port`` from a daemon thread;
    ``server.shutdown()`` stops it."""
    handler = partial(_Handler, directory=str(root), healthy=healthy)
    server = ThreadingHTTPServer((host, port), handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, name="mcdp-http", daemon=True).start()
    return server
