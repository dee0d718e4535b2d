"""What answers at PREFECT_API_URL, named (no Prefect server needed: the other answers)."""
import httpx
import pytest

from services.http_server import start_http_server
from services.probe import not_an_api
from tests.integration.conftest import free_port


def test_the_health_port_of_mcdp_serve_is_named(tmp_path):
    port = free_port()
    server = start_http_server(port, tmp_path, lambda: True, host="127.0.0.1")
    try:
        line = not_an_api(f"http://127.0.0.1:{port}")
    finally:
        server.shutdown()
    assert line.startswith(f"PREFECT_API_URL http://127.0.0.1:{port} is not a Prefect API: GET "
                           f"http://127.0.0.1:{port}/admin/version answered 404 from the /health and reports server")


def test_nothing_answering_is_a_network_error_for_the_one_line_of_services_errors():
    with pytest.raises(httpx.ConnectError):
        not_an_api(f"http://127.0.0.1:{free_port()}/api")
