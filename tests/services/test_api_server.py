"""`mcdp server`'s admission check around a stand-in for Prefect's API: a new run of an mcdp
deployment whose merged parameters break a model's rule is answered 422 and never reaches the
API; anything else passes through untouched."""
import json

import httpx
import pytest

from services.api_server import AdmissionCheck

DEPLOYMENT = "0f0e7f6c-9a57-4c0a-b1a4-6a3a3e1c1f11"


class FakeApi:
    """The two routes the check touches, and what reached the create route."""

    def __init__(self, tags: list[str], parameters: dict, token: str | None = None) -> None:
        self.deployment = {"id": DEPLOYMENT, "tags": tags, "parameters": parameters}
        self.token, self.created = token, []

    async def __call__(self, scope, receive, send):
        headers = dict(scope["headers"])
        authorized = self.token is None or headers.get(b"authorization") == self.token.encode()
        body = b""
        while True:
            message = await receive()
            body += message.get("body", b"")
            if not message.get("more_body"):
                break
        if not authorized:
            status, payload = 401, {"exception_message": "Unauthorized"}
        elif scope["method"] == "GET":
            status, payload = 200, self.deployment
        else:
            self.created.append(json.loads(body))
            status, payload = 201, {"id": "new"}
        data = json.dumps(payload).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json")]})
        await send({"type": "http.response.body", "body": data})


async def _create(app, parameters: dict, headers: dict | None = None) -> httpx.Response:
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=AdmissionCheck(app)), base_url="http://t") as c:
        return await c.post(f"/api/deployments/{DEPLOYMENT}/create_flow_run", json={"parameters": parameters},
                            headers=headers or {})


@pytest.mark.anyio
async def test_a_bad_merged_config_is_refused_and_never_reaches_the_api():
    api = FakeApi(["mcdp"], {"config": {"training": {"steps": 5}}, "store_path": None})
    response = await _create(api, {"config": {"training": {"finetune_loss": "mse"}}})
    assert response.status_code == 422 and "finetune_loss and finetune_steps" in response.json()["detail"]
    assert api.created == []


@pytest.mark.anyio
async def test_a_good_one_passes_with_its_body_intact():
    api = FakeApi(["mcdp"], {"config": {"training": {"steps": 5}}})
    response = await _create(api, {"store_path": "s.zarr"})
    assert response.status_code == 201 and api.created == [{"parameters": {"store_path": "s.zarr"}}]


@pytest.mark.anyio
async def test_other_deployments_and_unauthenticated_requests_are_left_to_the_api():
    odd = {"config": {"training": {"finetune_loss": "mse"}}}
    other = FakeApi(["theirs"], {})
    assert (await _create(other, odd)).status_code == 201
    locked = FakeApi(["mcdp"], {}, token="Basic abc")
    assert (await _create(locked, odd)).status_code == 401  # nothing read, nothing said about the config
    assert (await _create(locked, odd, {"Authorization": "Basic abc"})).status_code == 422


@pytest.fixture
def anyio_backend():
    return "asyncio"
