"""Against a server with auth (as in compose): missing or wrong credentials end every service
command in one line naming the URL and the fix, exit 5; the right ones get through, from the
environment or from a file (``PREFECT_API_AUTH_STRING_FILE``, as compose's secrets mount them;
the server reads its own from ``PREFECT_SERVER_API_AUTH_STRING_FILE``)."""
from __future__ import annotations

import pytest

from services.errors import EXIT_SERVER
from tests.integration.conftest import start_server, stop

AUTH = "admin:s3cret"
RUN = "5eff9a45-f73d-4636-8110-d5ebda99f556"


@pytest.fixture(scope="module")
def auth_server(tmp_path_factory):
    """`mcdp server` reading its auth string from a file, as compose's secrets give it."""
    secret = tmp_path_factory.mktemp("secrets") / "server_auth"
    secret.write_text(AUTH)
    proc, server = start_server(tmp_path_factory.mktemp("auth-home"),
                                {"PREFECT_SERVER_API_AUTH_STRING_FILE": str(secret)})
    yield server
    stop(proc)


def _one_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr[-3000:]
    return lines[0]


@pytest.mark.parametrize("credentials", [None, "admin:wrong"])
def test_missing_or_wrong_credentials_are_one_line_and_exit_5(auth_server, credentials):
    env = {"PREFECT_API_AUTH_STRING": credentials} if credentials else {}
    for args in (("status", RUN), ("serve", "--no-work")):
        res = auth_server.mcdp(*args, env=env)
        assert res.returncode == EXIT_SERVER, (args, res.stderr[-3000:])
        line = _one_line(res)
        assert "401 Unauthorized" in line and auth_server.url in line and "PREFECT_API_AUTH_STRING" in line


def test_the_right_credentials_reach_the_server(auth_server):
    res = auth_server.mcdp("status", RUN, env={"PREFECT_API_AUTH_STRING": AUTH})
    assert res.returncode == 1 and _one_line(res) == f"error: no flow run {RUN} on the server"


def test_the_credentials_may_come_from_a_file(auth_server, tmp_path):
    secret = tmp_path / "prefect_auth"
    secret.write_text(AUTH + "\n")
    res = auth_server.mcdp("status", RUN, env={"PREFECT_API_AUTH_STRING_FILE": str(secret)})
    assert res.returncode == 1 and _one_line(res) == f"error: no flow run {RUN} on the server"
    res = auth_server.mcdp("status", RUN, env={"PREFECT_API_AUTH_STRING_FILE": str(secret),
                                               "PREFECT_API_AUTH_STRING": AUTH})
    assert res.returncode == 2 and "PREFECT_API_AUTH_STRING and PREFECT_API_AUTH_STRING_FILE are both set" in \
        _one_line(res)
    res = auth_server.mcdp("status", RUN, env={"PREFECT_API_AUTH_STRING_FILE": str(tmp_path / "missing")})
    assert res.returncode == 2 and "PREFECT_API_AUTH_STRING_FILE: cannot read" in _one_line(res)

