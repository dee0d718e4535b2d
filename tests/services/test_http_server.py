"""`mcdp serve --http-port`'s server: /health follows the workers; /files/ serves report files
under the root and nothing else."""
import urllib.error
import urllib.request

import pytest

from services.http_server import start_http_server
from tests.integration.conftest import free_port


@pytest.fixture
def site(tmp_path):
    root = tmp_path / "work"
    (root / "run" / "report").mkdir(parents=True)
    (root / "run" / "report" / "report.html").write_text("<html>report</html>")
    (root / "run" / "model.pt").write_bytes(b"weights")
    (tmp_path / "secret.html").write_text("outside")
    (root / "run" / "report" / "link.html").symlink_to(tmp_path / "secret.html")
    healthy = {"value": True}
    port = free_port()
    server = start_http_server(port, root, lambda: healthy["value"], host="127.0.0.1")
    yield f"http://127.0.0.1:{port}", healthy
    server.shutdown()


def _status(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code


def test_health_follows_the_workers(site):
    url, healthy = site
    assert _status(f"{url}/health") == 200
    with urllib.request.urlopen(f"{url}/health", timeout=5) as r:
        assert r.headers["Server"] == "mcdp-serve"  # how `mcdp` tells it from a Prefect API
    healthy["value"] = False
    assert _status(f"{url}/health") == 503


def test_only_report_files_under_the_root_are_served(site):
    url, _ = site
    with urllib.request.urlopen(f"{url}/files/run/report/report.html", timeout=5) as r:
        assert r.read() == b"<html>report</html>"
    for path in ("/files/run/model.pt", "/files/run/", "/files/../secret.html", "/files/%2e%2e/secret.html",
                 "/files/run/report/link.html", "/run/report/report.html", "/"):
        assert _status(url + path) == 404, path
