"""Prefect on PostgreSQL, as compose runs it: `mcdp server` on a fresh database of a local
PostgreSQL (``MCDP_TEST_POSTGRES``, default 127.0.0.1:5432, trust auth; the connection from
parts and a password file, as compose gives them), the deployments registered, two workers
sharing two runs; then the database is backed up and restored into another fresh database with
the commands of docs/operations.md, and a server on the copy sees the same deployments and
runs. Skipped, saying so, where PostgreSQL or its client tools are absent."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

import pytest

from tests.conftest import tiny_config
from tests.integration.conftest import (
    Registered,
    Server,
    launch_worker,
    served_config,
    start_server,
    stop,
    wait_until,
)

ADMIN = os.environ.get("MCDP_TEST_POSTGRES", "postgresql://127.0.0.1:5432/test")
TOOLS = ("psql", "pg_dump", "pg_restore", "createdb", "dropdb")


def _pg(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    url = urlsplit(ADMIN)
    command = [args[0], "-h", url.hostname or "127.0.0.1", "-p", str(url.port or 5432), *args[1:]]
    if url.username:
        command[3:3] = ["-U", url.username]
    return subprocess.run(command, capture_output=True, text=True, timeout=300, check=check)


@pytest.fixture(scope="module")
def databases() -> Iterator[list[str]]:
    """A factory's list of fresh databases, each dropped at the end."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        pytest.skip(f"PostgreSQL client tools missing ({', '.join(missing)}): apt-get install postgresql-client")
    probe = _pg("psql", "-d", urlsplit(ADMIN).path.lstrip("/") or "postgres", "-Atc", "select 1", check=False)
    if probe.returncode != 0:
        reason = (probe.stderr.strip().splitlines() or ["no answer"])[0][:200]
        pytest.skip(f"no PostgreSQL at {ADMIN} ({reason}): the Prefect-on-PostgreSQL tests need "
                    "one (MCDP_TEST_POSTGRES=postgresql://HOST:PORT/DB)")
    made: list[str] = []
    yield made
    for name in made:
        _pg("dropdb", "--if-exists", "--force", name, check=False)


def _new_database(databases: list[str]) -> str:
    name = f"mcdp_test_{uuid.uuid4().hex[:12]}"
    _pg("createdb", name)
    databases.append(name)
    return name


def _server_env(database: str, secrets: Path) -> dict[str, str]:
    """Prefect's database settings by part, the password from a file (as compose sets them)."""
    url = urlsplit(ADMIN)
    password = secrets / "postgres_password"
    password.write_text("unused-with-trust-auth\n")
    return {"PREFECT_SERVER_DATABASE_DRIVER": "postgresql+asyncpg", "PREFECT_SERVER_DATABASE_HOST": url.hostname,
            "PREFECT_SERVER_DATABASE_PORT": str(url.port or 5432), "PREFECT_SERVER_DATABASE_NAME": database,
            "PREFECT_SERVER_DATABASE_USER": url.username or os.environ.get("USER", "postgres"),
            "PREFECT_SERVER_DATABASE_PASSWORD_FILE": str(password)}


@pytest.fixture(scope="module")
def pg_registered(databases, tmp_path_factory) -> Iterator[tuple[Registered, str]]:
    """`mcdp server` on a fresh PostgreSQL database with the deployments registered."""
    database = _new_database(databases)
    home = tmp_path_factory.mktemp("pg-home")
    proc, server = start_server(home, _server_env(database, tmp_path_factory.mktemp("pg-secrets")))
    root = tmp_path_factory.mktemp("pg-served")
    (root / "served.json").write_text(served_config(root / "work").model_dump_json(exclude_unset=True))
    res = server.mcdp("serve", "--no-work", "--config", str(root / "served.json"), "--workdir", str(root))
    assert res.returncode == 0, res.stderr[-3000:]
    deployments = json.loads(res.stdout.splitlines()[-1])["deployments"]
    yield Registered(server, root, root / "work", deployments), database
    stop(proc)


def _snapshot(server: Server) -> tuple[dict[str, str], dict[str, str]]:
    """{deployment id: name}, {flow run id: state}."""
    from prefect.client.orchestration import get_client

    async def read():
        async with get_client() as client:
            deployments = await client.read_deployments()
            runs = await client.read_flow_runs()
        return {str(d.id): d.name for d in deployments}, {str(r.id): r.state_type.value for r in runs}

    return server.call(read)


def test_two_workers_share_the_runs_of_a_server_on_postgres(pg_registered, tmp_path):
    registered, _ = pg_registered
    workers = [launch_worker(registered, f"pg-worker-{n}", "--pool", "cpu", "--limit", "1") for n in range(2)]
    try:
        ids = []
        for n in range(2):
            cfg = tiny_config(tmp_path / "work", name=f"pg-{n}")
            cfg.dataset.spaces[0].train_count, cfg.dataset.spaces[0].validation_count = 1, 0
            cfg.dataset.spaces[0].test_count = 0
            spec = tmp_path / f"pg-{n}.json"
            spec.write_text(cfg.model_dump_json())
            res = registered.server.mcdp("submit", str(spec), "-d", "generate-dataset")
            assert res.returncode == 0, res.stderr[-3000:]
            ids.append(json.loads(res.stdout.splitlines()[-1])["flow_run_id"])
        wait_until(lambda: set(_snapshot(registered.server)[1].get(i) for i in ids) == {"COMPLETED"}, 400,
                   "both runs to complete", poll_s=1)
        # one each (--limit 1, polled by both): both may log "submitting" for a run and one abort
        # it, so what counts is the worker that handed the run to its infrastructure
        started = [w.output().count("submitted to infrastructure") for w in workers]
        assert started == [1, 1], [w.output()[-2000:] for w in workers]
    finally:
        for w in workers:
            stop(w.proc)


def test_a_backup_restored_into_a_fresh_database_has_the_same_deployments_and_runs(pg_registered, databases,
                                                                                   tmp_path):
    registered, database = pg_registered
    before = _snapshot(registered.server)
    assert len(before[0]) == 9
    dump = tmp_path / "prefect.dump"
    _pg("pg_dump", "--format=custom", "--file", str(dump), database)  # docs/operations.md: backup
    copy = _new_database(databases)
    _pg("pg_restore", "--no-owner", "--dbname", copy, str(dump))  # docs/operations.md: restore
    (tmp_path / "home").mkdir()
    proc, server = start_server(tmp_path / "home", _server_env(copy, tmp_path))
    try:
        assert _snapshot(server) == before
    finally:
        stop(proc)
