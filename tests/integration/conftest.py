"""A real Prefect server (SQLite in a temp PREFECT_HOME) and `mcdp serve` against it, started
once for the integration tests and stopped after them."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import REPO, tiny_config

#: The console script next to this Python, as `make bootstrap` installs it.
MCDP = str(Path(sys.executable).with_name("mcdp"))
START_TIMEOUT_S = 120


@dataclass(frozen=True)
class Server:
    url: str  #: the UI's root, e.g. http://127.0.0.1:PORT
    env: dict[str, str]  #: environment of a client of this server

    def mcdp(self, *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
        """Run `mcdp ARGS` as a user would, against this server."""
        return subprocess.run([MCDP, *args], cwd=REPO, env=self.env, capture_output=True, text=True,
                              timeout=timeout)


@dataclass(frozen=True)
class Served:
    server: Server
    work_dir: Path  #: where the default run config (served as every form's default) writes
    deployments: list[str]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _healthy(api: str) -> bool:
    try:
        with urllib.request.urlopen(f"{api}/health", timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


@pytest.fixture(scope="session")
def prefect_server(tmp_path_factory) -> Server:
    home = tmp_path_factory.mktemp("prefect-home")
    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    base = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_")}
    env = {**base, "PREFECT_HOME": str(home), "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
           "PREFECT_UI_API_URL": f"{url}/api", "PYTHONPATH": str(REPO)}
    log = open(home / "server.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "prefect", "server", "start", "--host", "127.0.0.1",
                             "--port", str(port)], env=env, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + START_TIMEOUT_S
    while not _healthy(f"{url}/api"):
        if proc.poll() is not None or time.monotonic() > deadline:
            _stop(proc)
            pytest.fail(f"prefect server did not start: {(home / 'server.log').read_text()[-3000:]}")
        time.sleep(0.5)
    client_env = {**base, "PREFECT_HOME": str(home / "client"), "PREFECT_API_URL": f"{url}/api",
                  "PREFECT_SERVER_ANALYTICS_ENABLED": "false", "PYTHONPATH": str(REPO)}
    yield Server(url, client_env)
    _stop(proc)
    log.close()


@pytest.fixture(scope="session")
def served(prefect_server: Server, tmp_path_factory) -> Served:
    """`mcdp serve --config ui.json` working both pools, polling every second."""
    root = tmp_path_factory.mktemp("served")
    defaults = root / "ui.json"
    defaults.write_text(tiny_config(root / "work", name="ui").model_dump_json())
    env = {**prefect_server.env, "PREFECT_WORKER_QUERY_SECONDS": "1"}
    log = open(root / "serve.log", "w")
    proc = subprocess.Popen([MCDP, "serve", "--config", str(defaults), "--workdir", str(root)], cwd=REPO,
                            env=env, stdout=subprocess.PIPE, stderr=log, text=True)
    first = proc.stdout.readline()  # the JSON line printed once everything is registered
    if not first:
        _stop(proc)
        pytest.fail(f"mcdp serve failed: {(root / 'serve.log').read_text()[-3000:]}")
    yield Served(prefect_server, root / "work", json.loads(first)["deployments"])
    _stop(proc)
    log.close()

