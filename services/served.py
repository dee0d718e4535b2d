"""What a run config becomes on the server: the ``config`` parameter of one flow, i.e. the
fields of the flow's view (``schemas.run.run_view``) that the config sets, with every space that
is a built-in scene's shipped space named by its scene (a form then shows a choice, not an
inlined space, and the worker reads its own copy) and a one-space dataset in its shorthand
(space and counts first); and the check a served config must pass (``config_problems``)."""
from __future__ import annotations

import typing
from typing import Any

from pydantic import ValidationError

from schemas.io import format_validation_error, load, space_file
from schemas.run import RunConfig, RunView, validate_view
from schemas.spec import BuiltinScene, PerturbationSpace


def config_view(flow: Any) -> type[RunView] | None:
    """The model of ``flow``'s ``config`` parameter (a view of RunConfig, or RunConfig itself);
    None when it takes none."""
    return typing.get_type_hints(flow.fn).get("config")


def _shipped_name(space: PerturbationSpace) -> str | None:
    """The built-in scene whose shipped space ``space`` is, else None."""
    if space.scene not in typing.get_args(BuiltinScene):
        return None
    shipped = space_file(space.scene, ".")
    return space.scene if shipped.is_file() and load(shipped, PerturbationSpace) == space else None


def served_config(config: RunConfig, view: type[RunView]) -> dict[str, Any]:
    """``config`` as JSON for a ``config`` parameter of type ``view``: only the fields ``view``
    has and ``config`` sets (a default never reaches the flow as a set value), shipped spaces by
    their scene's name."""
    doc = {k: v for k, v in config.model_dump(mode="json", exclude_unset=True).items() if k in view.model_fields}
    dataset = doc.get("dataset")
    if dataset is None:
        return doc
    for entry, served in zip(config.dataset.spaces, dataset["spaces"]):
        if isinstance(entry.space, PerturbationSpace) and (name := _shipped_name(entry.space)):
            served["space"] = name
    if len(dataset["spaces"]) == 1:  # the one-space shorthand, what a form shows first
        doc["dataset"] = {**dataset.pop("spaces")[0], **dataset}
    return doc


def config_problems(parameters: dict[str, Any]) -> list[str]:
    """One ``config: field: problem`` line per reason the flow-run ``parameters`` (JSON, as the
    server holds them) must not run: their ``config`` does not validate as the view of the
    sections it holds. Values the server fills in later (``__prefect_kind`` placeholders: Jinja,
    workspace variables) are left to the flow. Empty when it may run."""
    from prefect.utilities.schema_tools.hydration import HydrationContext, Placeholder, hydrate

    config = hydrate({"config": parameters.get("config")}, HydrationContext())["config"]
    if not isinstance(config, dict) or _holds(config, Placeholder):
        return []
    try:
        validate_view(config)
    except ValidationError as exc:
        return format_validation_error(exc, "config").splitlines()
    return []


def _holds(node: Any, kind: type) -> bool:
    if isinstance(node, kind):
        return True
    children = node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()
    return any(_holds(child, kind) for child in children)
