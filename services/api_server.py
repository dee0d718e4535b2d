"""`mcdp server`: Prefect's server (REST API, UI and background services, as `prefect server
start` runs them) behind one check of its own: a flow run of an mcdp deployment is created only
when its ``config`` parameter validates as the sections it holds (``services.served``), every
cross-field rule of the models included, which the JSON Schema the server enforces cannot
express (``min <= max``, ``finetune_loss`` with ``finetune_steps``, the render budget). A refused
request is answered 422 naming each field, and no flow run exists."""
from __future__ import annotations

import json
import re
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

import httpx

from services.served import config_problems

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: The route of a new flow run of a deployment (the UI's run form, `run_deployment`, schedules
#: excepted: the scheduler creates runs inside the server from the deployment's own parameters).
CREATE_RUN = re.compile(r"^/api/deployments/(?P<id>[0-9a-fA-F-]{36})/create_flow_run$")
#: Deployments carrying this tag are checked (`mcdp serve` tags every deployment it registers).
TAG = "mcdp"


async def _read_body(receive: Receive) -> bytes:
    body, more = b"", True
    while more:
        message = await receive()
        body += message.get("body", b"")
        more = message.get("more_body", False)
    return body


class AdmissionCheck:
    """ASGI middleware around the Prefect app: refuses (422) a new flow run of an mcdp
    deployment whose merged parameters (the deployment's, then the request's) do not validate."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def _deployment(self, scope: Scope, deployment_id: str) -> dict[str, Any] | None:
        """The deployment as the API returns it to this request's credentials; None when it
        does not (unknown id, no credentials: the route itself then answers)."""
        headers = {k.decode(): v.decode() for k, v in scope["headers"] if k.lower() == b"authorization"}
        transport = httpx.ASGITransport(app=self.app)
        async with httpx.AsyncClient(transport=transport, base_url="http://mcdp-server") as client:
            response = await client.get(f"/api/deployments/{deployment_id}", headers=headers)
        return response.json() if response.status_code == 200 else None

    async def problems(self, scope: Scope, deployment_id: str, body: bytes) -> list[str]:
        """Why the flow run this request asks for must not be created (empty: it may)."""
        try:
            request = json.loads(body or b"{}")
        except ValueError:
            return []  # the route answers malformed JSON itself
        deployment = await self._deployment(scope, deployment_id)
        if deployment is None or TAG not in (deployment.get("tags") or []):
            return []
        parameters = {**(deployment.get("parameters") or {}), **(request.get("parameters") or {})}
        return config_problems(parameters)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        match = CREATE_RUN.match(scope.get("path", "")) if scope["type"] == "http" else None
        if match is None or scope["method"] != "POST":
            return await self.app(scope, receive, send)
        body = await _read_body(receive)
        problems = await self.problems(scope, match["id"], body)
        if problems:
            from starlette.responses import JSONResponse

            detail = "refused by the mcdp server, no flow run created: " + "; ".join(problems)
            return await JSONResponse({"detail": detail}, status_code=422)(scope, receive, send)
        replay: list[Message] = [{"type": "http.request", "body": body, "more_body": False}]

        async def replayed() -> Message:
            return replay.pop() if replay else await receive()

        await self.app(scope, replayed, send)


def run(host: str, port: int) -> None:
    """Serve Prefect's API, UI and services with the admission check on ``host:port`` until
    SIGTERM / Ctrl-C (the settings are Prefect's: ``PREFECT_SERVER_*``)."""
    import uvicorn
    from prefect.server.api.server import create_app
    from prefect.settings import PREFECT_SERVER_API_KEEPALIVE_TIMEOUT, PREFECT_SERVER_LOGGING_LEVEL

    uvicorn.run(AdmissionCheck(create_app(final=True)), host=host, port=port,
                timeout_keep_alive=PREFECT_SERVER_API_KEEPALIVE_TIMEOUT.value(),
                log_level=str(PREFECT_SERVER_LOGGING_LEVEL.value()).lower())
