"""Is ``PREFECT_API_URL`` a Prefect API? One request (``GET URL/admin/version``, with the
client's credentials) before a service command talks to it: something else answering (a wrong
path, the UI's root, the health port of `mcdp serve`) is told apart from a server that is down
(the request fails: ``services.errors`` says so) or refuses the credentials (401/403)."""
from __future__ import annotations

import base64

import httpx

from services.http_server import SERVER_NAME

TIMEOUT_S = 10.0


def _headers() -> dict[str, str]:
    from prefect.settings import PREFECT_API_AUTH_STRING, PREFECT_API_KEY

    if key := PREFECT_API_KEY.value():
        return {"Authorization": f"Bearer {key}"}
    if auth := PREFECT_API_AUTH_STRING.value():
        return {"Authorization": "Basic " + base64.b64encode(auth.encode()).decode()}
    return {}


def _what(response: httpx.Response) -> str:
    """Who answered, in words."""
    kind = response.headers.get("content-type", "no content type").split(";")[0]
    if response.headers.get("server") == SERVER_NAME:
        return "the /health and reports server of `mcdp serve --http-port`"
    if kind == "text/html":
        return "a web page"
    return f"{kind} {response.text[:80]!r}"


def _version(url: str) -> tuple[httpx.Response, str | None]:
    """``GET URL/admin/version``: the response and the Prefect version it names (None: not one)."""
    response = httpx.get(f"{url.rstrip('/')}/admin/version", headers=_headers(), timeout=TIMEOUT_S)
    if response.status_code in (401, 403):
        response.raise_for_status()
    try:
        version = response.json() if response.status_code == 200 else None
    except ValueError:
        version = None
    return response, version if isinstance(version, str) else None


def not_an_api(url: str) -> str | None:
    """One line naming what answered at ``url`` when it is not a Prefect API, None when it is;
    httpx's errors when nothing answers, HTTPStatusError for 401/403 (``services.errors``)."""
    response, version = _version(url)
    if version is not None:
        return None
    head = (f"PREFECT_API_URL {url} is not a Prefect API: GET {response.request.url} answered "
            f"{response.status_code}")
    inner = f"{url.rstrip('/')}/api"
    if _version(inner)[1] is not None:
        return f"{head} from a Prefect server whose API is {inner}; set PREFECT_API_URL={inner}"
    return f"{head} from {_what(response)}; point it at the server's API, e.g. http://HOST:4200/api"
