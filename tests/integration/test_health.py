"""Health that tells the truth: a worker's /health is 503 until the API answers its polls and
again as soon as the API stops answering (the worker keeps running and recovers); a
PREFECT_API_URL that answers but is not a Prefect API is exit 5 with one line naming what
answered."""
from __future__ import annotations

import socket
import subprocess
import threading
import urllib.error
import urllib.request
from urllib.parse import urlsplit

import pytest

from services.errors import EXIT_SERVER
from tests.integration.conftest import MCDP, REPO, free_port, stop, wait_until

RUN = "5eff9a45-f73d-4636-8110-d5ebda99f556"


class Gate:
    """A TCP forwarder to ``target`` that can be cut (open connections closed, new ones refused
    by closing them at once) and restored: the API going away and coming back."""

    def __init__(self, target: tuple[str, int]) -> None:
        self.target, self.open = target, True
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.live: list[socket.socket] = []
        self.lock = threading.Lock()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            if not self.open:
                client.close()
                continue
            upstream = socket.create_connection(self.target)
            with self.lock:
                self.live += [client, upstream]
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pipe, args=(a, b), daemon=True).start()

    @staticmethod
    def _pipe(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(65536):
                dst.sendall(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass

    def cut(self) -> None:
        self.open = False
        with self.lock:
            for s in self.live:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
            self.live.clear()

    def restore(self) -> None:
        self.open = True

    def close(self) -> None:
        self.cut()
        self.listener.close()


def _health(port: int) -> int:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=3) as r:
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code
    except OSError:
        return 0


@pytest.fixture
def gated_worker(registered, tmp_path):
    """`mcdp serve --no-register` polling every second through a Gate (closed at first)."""
    server = urlsplit(registered.server.url)
    gate = Gate((server.hostname, server.port))
    gate.cut()
    port = free_port()
    env = {**registered.server.env, "PREFECT_API_URL": f"http://127.0.0.1:{gate.port}/api",
           "PREFECT_WORKER_QUERY_SECONDS": "1"}
    log = open(tmp_path / "worker.log", "w")
    proc = subprocess.Popen([MCDP, "serve", "--no-register", "--workdir", str(registered.root), "--http-port",
                             str(port)], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=log, text=True,
                            start_new_session=True)
    assert proc.stdout.readline(), (tmp_path / "worker.log").read_text()[-3000:]
    yield proc, port, gate
    stop(proc)
    gate.close()


def test_health_is_503_while_the_api_does_not_answer_and_the_worker_recovers(gated_worker, tmp_path):
    proc, port, gate = gated_worker
    wait_until(lambda: _health(port) == 503, 20, "/health to answer 503 before the API was ever reached")
    gate.restore()
    wait_until(lambda: _health(port) == 200, 60, "/health 200 once the API answers the polls")
    gate.cut()  # the server goes away: within two polling intervals the worker says so
    wait_until(lambda: _health(port) == 503, 10, "/health 503 after the API stopped answering")
    assert proc.poll() is None, "the worker keeps running and waits for the server"
    gate.restore()
    wait_until(lambda: _health(port) == 200, 60, "/health 200 again once the API is back")
    assert "does not answer yet" in (tmp_path / "worker.log").read_text()


def _one_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr[-3000:]
    return lines[0]


def test_a_url_that_is_not_a_prefect_api_is_exit_5_naming_what_answered(served):
    health_port = urlsplit(served.http_url).port
    cases = [(f"{served.server.url}/", ("status", RUN), f"from a Prefect server whose API is {served.server.url}/api;"),
             (f"{served.server.url}/api/nope", ("submit", "configs/quickstart.yaml"), "application/json"),
             (f"http://127.0.0.1:{health_port}", ("serve", "--no-register"),  # a worker waits for a server that is
              "the /health and reports server of `mcdp serve --http-port`")]  # down, not for the wrong one
    for url, args, what in cases:
        res = served.server.mcdp(*args, env={"PREFECT_API_URL": url}, timeout=120)
        assert res.returncode == EXIT_SERVER, (url, args, res.stderr[-3000:])
        line = _one_line(res)
        assert f"PREFECT_API_URL {url} is not a Prefect API" in line and what in line, line
