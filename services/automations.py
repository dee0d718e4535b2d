"""The Prefect automations `mcdp serve` registers: resubmit crashed runs of resumable deployments
(they resume from what they wrote), and crash flow runs whose process stopped sending
heartbeats (a worker killed with SIGKILL, a lost machine) so that the first one can act."""
from __future__ import annotations

from collections.abc import Iterable
from datetime import timedelta
from uuid import UUID

from prefect.client.orchestration import PrefectClient
from prefect.client.schemas.objects import StateType
from prefect.events.actions import ChangeFlowRunState
from prefect.events.schemas.automations import AutomationCore, EventTrigger, Posture

from services.deployments import HEARTBEAT_S, RESUBMISSIONS, ZOMBIE_AFTER_S

RESUBMIT_NAME = "mcdp: resubmit crashed dataset runs"
ZOMBIE_NAME = "mcdp: crash flow runs without heartbeats"
#: The state a resubmitted run is put in: the one the UI's "Retry" uses.
RESUBMITTED_STATE = "AwaitingRetry"
FINAL_EVENTS = {f"prefect.flow-run.{s}" for s in ("Completed", "Failed", "Cancelled", "Crashed")}


def resubmit_crashed(deployment_ids: Iterable[UUID], resubmissions: int = RESUBMISSIONS) -> AutomationCore:
    """Each crash of a flow run of these deployments puts the run back in the queue (same run id,
    same parameters), at most ``resubmissions`` times per run."""
    return AutomationCore(
        name=RESUBMIT_NAME, enabled=resubmissions > 0,
        description=f"A crashed run of a resumable deployment is scheduled again (at most {resubmissions} "
                    "times); it renders only what is missing.",
        trigger=EventTrigger(
            expect={"prefect.flow-run.Crashed"}, posture=Posture.Reactive, threshold=1, within=timedelta(0),
            match={"prefect.resource.id": "prefect.flow-run.*",
                   "prefect.run-count": [str(n) for n in range(max(resubmissions, 1) + 1)]},
            match_related={"prefect.resource.role": "deployment",
                           "prefect.resource.id": sorted(f"prefect.deployment.{i}" for i in deployment_ids)}),
        actions=[ChangeFlowRunState(state=StateType.SCHEDULED, name=RESUBMITTED_STATE,
                                    message="resubmitted after a crash by the mcdp automation")])


def crash_zombies(after_s: float = ZOMBIE_AFTER_S) -> AutomationCore:
    """A flow run that sent a heartbeat and then neither another one nor a final state for
    ``after_s`` seconds is marked Crashed."""
    return AutomationCore(
        name=ZOMBIE_NAME,
        description=f"No heartbeat for {after_s:g} s (heartbeats every {HEARTBEAT_S} s): the process running "
                    "the flow run is gone.",
        trigger=EventTrigger(
            after={"prefect.flow-run.heartbeat"}, expect={"prefect.flow-run.heartbeat", *FINAL_EVENTS},
            match={"prefect.resource.id": "prefect.flow-run.*"}, for_each={"prefect.resource.id"},
            posture=Posture.Proactive, threshold=1, within=timedelta(seconds=after_s)),
        actions=[ChangeFlowRunState(state=StateType.CRASHED, force=True,
                                    message=f"no heartbeat for {after_s:g} s: its worker or machine is gone")])


def _same(a: AutomationCore, b: AutomationCore) -> bool:
    """Equal in every field but the owner; compared as Python values, not JSON, because the
    triggers' event sets (``after``, ``expect``) dump as lists in hash order, which differs
    between processes."""
    fields = set(AutomationCore.model_fields) - {"owner_resource"}
    return a.model_dump(include=fields) == b.model_dump(include=fields)


async def ensure_automation(client: PrefectClient, automation: AutomationCore) -> str:
    """Create ``automation``, or update the one of that name where it differs; returns
    "created", "updated" or "unchanged"."""
    existing = await client.read_automations_by_name(automation.name)
    if not existing:
        await client.create_automation(automation)
        return "created"
    first, *duplicates = existing
    for extra in duplicates:
        await client.delete_automation(extra.id)
    if _same(first, automation):
        return "unchanged"
    await client.update_automation(first.id, automation)
    return "updated"
