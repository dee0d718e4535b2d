"""A real Prefect server (`mcdp server`, SQLite in a temp PREFECT_HOME) with the deployments registered by
`mcdp serve --no-work`, started once for the integration tests; `mcdp serve --no-register`
workers started per module (``served``) or per test (``start_worker``), each in its own session
so that a test can stop it, or kill it with everything it started."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from uuid import UUID

import pytest

from tests.conftest import REPO, tiny_config

#: The console script next to this Python, as `make bootstrap` installs it.
MCDP = str(Path(sys.executable).with_name("mcdp"))
START_TIMEOUT_S = 120
#: The zombie automation's timeout in these tests (the shortest `mcdp serve` accepts).
ZOMBIE_AFTER_S = 60


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(check: Callable[[], object], timeout: float, what: str, poll_s: float = 0.2):
    """Poll ``check`` until it returns something truthy (returned); fail naming ``what``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if value := check():
            return value
        time.sleep(poll_s)
    pytest.fail(f"timed out after {timeout:g} s waiting for {what}")


def flow_run(server, run_id: str):
    """The flow run ``run_id`` as the API has it now."""
    from prefect.client.orchestration import get_client

    async def read():
        async with get_client() as client:
            return await client.read_flow_run(run_id)

    return server.call(read)


def final_state(server, run_id: str, timeout: float = 60) -> tuple[str, str]:
    """Wait (polling the API each second) until flow run ``run_id`` ends: (state type, message)."""
    state = wait_until(lambda: (s := flow_run(server, run_id).state) and s.is_final() and s, timeout,
                       f"flow run {run_id} to end", poll_s=1)
    return state.type.value, state.message or ""


def _descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (from /proc), children first."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, frontier = [], [pid]
    while frontier:
        children = [p for p, parent in parents.items() if parent in frontier]
        out += children
        frontier = children
    return out


def kill_tree(proc: subprocess.Popen) -> None:
    """SIGKILL ``proc`` and every process it started (what `docker kill` does to a container)."""
    for pid in [proc.pid, *_descendants(proc.pid)]:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait()


def stop(proc: subprocess.Popen, timeout: float = 60) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill_tree(proc)


def healthy(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


@dataclass(frozen=True)
class Server:
    url: str  #: the UI's root, e.g. http://127.0.0.1:PORT
    env: dict[str, str]  #: environment of a client of this server
    log: Path  #: the server's output

    def mcdp(self, *args: str, timeout: float = 240, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        """Run `mcdp ARGS` as a user would, against this server."""
        return subprocess.run([MCDP, *args], cwd=REPO, env={**self.env, **(env or {})}, capture_output=True,
                              text=True, timeout=timeout)

    def states(self, run_id: str | UUID) -> list[str]:
        """The run's state history, oldest first, as ``TYPE:Name``."""
        from prefect.client.orchestration import get_client

        async def read() -> list[str]:
            async with get_client() as client:
                return [f"{s.type.value}:{s.name}" for s in await client.read_flow_run_states(UUID(str(run_id)))]

        return self.call(read)

    def call(self, coroutine_fn: Callable[[], Any]) -> Any:
        """Run ``coroutine_fn()`` here with the Prefect client pointed at this server."""
        import asyncio

        from prefect.settings import PREFECT_API_AUTH_STRING, PREFECT_API_URL, temporary_settings

        settings = {PREFECT_API_URL: self.env["PREFECT_API_URL"]}
        if "PREFECT_API_AUTH_STRING" in self.env:
            settings[PREFECT_API_AUTH_STRING] = self.env["PREFECT_API_AUTH_STRING"]
        with temporary_settings(settings):
            return asyncio.run(coroutine_fn())


def start_server(home: Path, extra_env: dict[str, str] | None = None) -> tuple[subprocess.Popen, Server]:
    """`mcdp server` (Prefect's server with mcdp's check on new runs) on a free port with its state
    in ``home`` (or ``extra_env``'s database); waits for /api/health."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    base = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_")}
    env = {**base, "PREFECT_HOME": str(home), "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
           "PREFECT_UI_API_URL": f"{url}/api", "PYTHONPATH": str(REPO), **(extra_env or {})}
    log = open(home / "server.log", "w")
    proc = subprocess.Popen([MCDP, "server", "--host", "127.0.0.1", "--port", str(port)], env=env, stdout=log,
                            stderr=subprocess.STDOUT)
    deadline = time.monotonic() + START_TIMEOUT_S
    while not healthy(f"{url}/api/health"):
        if proc.poll() is not None or time.monotonic() > deadline:
            stop(proc)
            pytest.fail(f"prefect server did not start: {(home / 'server.log').read_text()[-3000:]}")
        time.sleep(0.5)
    client_env = {**base, "PREFECT_HOME": str(home / "client"), "PREFECT_API_URL": f"{url}/api",
                  "PREFECT_SERVER_ANALYTICS_ENABLED": "false", "PYTHONPATH": str(REPO)}
    return proc, Server(url, client_env, home / "server.log")


@pytest.fixture(scope="session")
def prefect_server(tmp_path_factory) -> Iterator[Server]:
    proc, server = start_server(tmp_path_factory.mktemp("prefect-home"))
    yield server
    stop(proc)


def served_config(work_dir: Path, name: str = "served"):
    """The shipped quickstart as these tests serve it: `tiny_config`'s sizes (32x32, 5 items),
    but the quickstart's own training block (fine-tuning OIDN's rt_hdr_alb_nrm network, its
    rates) cut to 4 steps, and a lean evaluation (noisy input and the run's model), so a
    full-pipeline run takes tens of seconds."""
    from schemas.io import load

    cfg = tiny_config(work_dir, name=name)
    cfg.training = load(REPO / "configs" / "quickstart.yaml").training
    cfg.training.steps, cfg.training.validate_every = 4, 2
    cfg.evaluation.methods = ["noisy", "oidn-tuned"]
    cfg.evaluation.model_sweep.enabled = False
    cfg.evaluation.held_out_spaces = []
    cfg.evaluation.stability.enabled = False
    return cfg


@dataclass(frozen=True)
class Registered:
    server: Server
    root: Path  #: --workdir of the registration and the workers
    work_dir: Path  #: where the default run config (``served_config``, every form's default) writes
    deployments: list[str]


@pytest.fixture(scope="session")
def registered(prefect_server: Server, tmp_path_factory) -> Registered:
    """`mcdp serve --no-work --config served.json`: pools, limit, automations, deployments."""
    root = tmp_path_factory.mktemp("served")
    defaults = root / "served.json"
    defaults.write_text(served_config(root / "work").model_dump_json(exclude_unset=True))
    res = prefect_server.mcdp("serve", "--no-work", "--config", str(defaults), "--workdir", str(root),
                              "--zombie-after", str(ZOMBIE_AFTER_S))
    assert res.returncode == 0, res.stderr[-3000:]
    return Registered(prefect_server, root, root / "work", json.loads(res.stdout.splitlines()[-1])["deployments"])


@dataclass
class Worker:
    """A running `mcdp serve --no-register` process."""

    proc: subprocess.Popen
    log: Path
    http_port: int | None = None

    def output(self) -> str:
        return self.log.read_text()


def launch_worker(registered: Registered, name: str, *args: str, http_port: int | None = None) -> Worker:
    """Start `mcdp serve --no-register --workdir ROOT ARGS` (polling every second) in its own
    session; returns once it has printed its JSON line."""
    env = {**registered.server.env, "PREFECT_WORKER_QUERY_SECONDS": "1"}
    log = registered.root / f"{name}.log"
    extra = ["--http-port", str(http_port), "--public-url", f"http://127.0.0.1:{http_port}"] if http_port else []
    proc = subprocess.Popen([MCDP, "serve", "--no-register", "--workdir", str(registered.root), *extra, *args],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=open(log, "w"), text=True,
                            start_new_session=True)
    if not proc.stdout.readline():
        stop(proc)
        pytest.fail(f"mcdp serve failed: {log.read_text()[-3000:]}")
    return Worker(proc, log, http_port)


@pytest.fixture
def start_worker(registered: Registered) -> Iterator[Callable[..., Worker]]:
    """Start workers (``launch_worker``); each is stopped (SIGTERM, else killed) after the test."""
    started: list[Worker] = []

    def start(*args: str) -> Worker:
        started.append(launch_worker(registered, f"worker-{len(started)}", *args))
        return started[-1]

    yield start
    for w in started:
        stop(w.proc)


@dataclass(frozen=True)
class Served:
    server: Server
    root: Path
    work_dir: Path
    deployments: list[str]
    http_url: str  #: the worker's /health and /files/ server


@pytest.fixture(scope="module")
def served(registered: Registered) -> Iterator[Served]:
    """One worker on both pools with --http-port, for the module's tests."""
    worker = launch_worker(registered, "served", http_port=free_port())
    yield Served(registered.server, registered.root, registered.work_dir, registered.deployments,
                 f"http://127.0.0.1:{worker.http_port}")
    stop(worker.proc)
