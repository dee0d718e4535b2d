"""The automations `mcdp serve` registers, as the server will evaluate them."""
from datetime import timedelta
from uuid import uuid4

import pytest
from prefect.events.schemas.automations import Posture
from prefect.events.schemas.events import RelatedResource, Resource

from services.automations import crash_zombies, resubmit_crashed


def _crash_event_resource(run_count: int) -> Resource:
    return Resource({"prefect.resource.id": f"prefect.flow-run.{uuid4()}", "prefect.run-count": str(run_count),
                     "prefect.state-type": "CRASHED"})


def test_crashed_runs_of_the_given_deployments_are_resubmitted_a_bounded_number_of_times():
    deployment = uuid4()
    automation = resubmit_crashed([deployment], resubmissions=2)
    trigger = automation.trigger
    assert trigger.expect == {"prefect.flow-run.Crashed"} and trigger.posture == Posture.Reactive
    assert [trigger.match.matches(_crash_event_resource(n)) for n in range(5)] == [True, True, True, False, False]
    ours, other = ({"prefect.resource.id": f"prefect.deployment.{d}", "prefect.resource.role": "deployment"}
                   for d in (deployment, uuid4()))
    assert trigger.match_related.matches(RelatedResource(ours))
    assert not trigger.match_related.matches(RelatedResource(other))
    (action,) = automation.actions
    assert action.state.value == "SCHEDULED" and action.name == "AwaitingRetry"
    assert resubmit_crashed([deployment], resubmissions=0).enabled is False


def test_runs_without_heartbeats_are_crashed_after_the_timeout():
    automation = crash_zombies(after_s=120)
    trigger = automation.trigger
    assert trigger.posture == Posture.Proactive and trigger.within == timedelta(seconds=120)
    assert trigger.after == {"prefect.flow-run.heartbeat"} and "prefect.flow-run.Completed" in trigger.expect
    assert trigger.for_each == {"prefect.resource.id"}
    (action,) = automation.actions
    assert action.state.value == "CRASHED" and action.force is True


@pytest.mark.parametrize("order", [sorted, lambda events: sorted(events, reverse=True)])
def test_an_automation_read_back_with_its_event_sets_in_another_order_is_unchanged(order):
    """The server hands the trigger's ``after``/``expect`` back as lists in whatever order the
    registering process's hashing gave them; registration must not call that an update."""
    from prefect.events.schemas.automations import AutomationCore

    from services.automations import _same

    mine = crash_zombies(after_s=30)
    doc = mine.model_dump(mode="json")
    doc["trigger"]["expect"] = order(doc["trigger"]["expect"])
    assert _same(AutomationCore.model_validate(doc), mine)
    assert not _same(AutomationCore.model_validate(doc), crash_zombies(after_s=31))
