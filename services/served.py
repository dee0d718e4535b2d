"""What a run config becomes on the server: the ``config`` parameter of one flow, i.e. the
fields of the flow's view (``schemas.run.run_view``) that the config sets, with every space that
is a built-in scene's shipped space named by its scene (a form then shows a choice, not an
inlined space, and the worker reads its own copy)."""
from __future__ import annotations

import typing
from typing import Any

from schemas.io import load, space_file
from schemas.run import RunConfig, RunView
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
    for entry, served in zip(config.dataset.spaces, doc.get("dataset", {}).get("spaces", [])):
        if isinstance(entry.space, PerturbationSpace) and (name := _shipped_name(entry.space)):
            served["space"] = name
    return doc
