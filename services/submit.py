"""`mcdp submit`: a run config (or a bare perturbation space) plus ``--param k=v`` pairs ->
validated flow-run parameters -> a flow run of a deployment on the server."""
from __future__ import annotations

import inspect
import json
import re
import typing
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from schemas.io import SpecError, parse
from schemas.run import DatasetConfig, RunConfig
from schemas.spec import PerturbationSpace
from services.deployments import DeploymentSpec
from services.served import served_config

CONFIG_PREFIX = "config."


def as_run_config(model: RunConfig | PerturbationSpace, source: Path) -> RunConfig:
    """A run config as is; a perturbation space as the run config with every default around it,
    named after the file (``configs/perturbations/kitchen.yaml`` -> run ``kitchen``)."""
    if isinstance(model, RunConfig):
        return model
    name = re.sub(r"[^A-Za-z0-9_.-]", "-", source.stem) or "run"
    return RunConfig(name=name, dataset=DatasetConfig(space=model))


def parse_pairs(pairs: list[str]) -> dict[str, str]:
    """``k=v`` -> {k: v} (raw strings)."""
    out: dict[str, str] = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep or not key:
            raise SpecError(f"--param {pair!r}: expected KEY=VALUE")
        out[key] = raw
    return out


def _json_or_text(raw: str) -> Any:
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return raw


def _key(node: dict | list, key: str, dotted: str) -> str | int:
    """``key`` as it addresses ``node``: a list index (checked) or a mapping key."""
    if isinstance(node, dict):
        return key
    if not key.isdigit() or int(key) >= len(node):
        raise SpecError(f"--param config.{dotted}: {key} is not an index of the list (0..{len(node) - 1})")
    return int(key)


def _set(doc: dict[str, Any], dotted: str, value: Any) -> None:
    """``doc[a][b]... = value`` for ``a.b...``; a number indexes a list (``spaces.0.train_count``)."""
    *parents, leaf = dotted.split(".")
    node: dict | list = doc
    for key in parents:
        k = _key(node, key, dotted)
        child = node.setdefault(k, {}) if isinstance(node, dict) else node[k]
        if not isinstance(child, (dict, list)):
            raise SpecError(f"--param config.{dotted}: {key} is not a section")
        node = child
    node[_key(node, leaf, dotted)] = value


def _typed(name: str, annotation: Any, raw: str) -> Any:
    """``raw`` as the parameter's type: the string itself when the type takes strings, else
    its JSON value."""
    adapter = TypeAdapter(annotation)
    parsed = _json_or_text(raw)
    for value in [raw] if parsed == raw else [raw, parsed]:
        try:
            adapter.validate_python(value)
            return value
        except ValidationError as exc:
            problem = exc.errors()[0]["msg"]
    raise SpecError(f"--param {name}: {problem} (got {raw!r})")


def parameters(config: RunConfig, pairs: list[str], deployment: DeploymentSpec, source: str) -> dict[str, Any]:
    """JSON parameters for a run of ``deployment``: ``config`` with every
    ``config.SECTION.FIELD=VALUE`` applied (VALUE read as JSON when it parses), cut to the
    sections the flow takes, and the flow's other parameters; SpecError naming the bad field or
    parameter, like `mcdp validate` (an evaluating flow's method patterns included: one that
    matches no method fails here, not after the dataset is rendered). Only fields the user set travel
    (``services.served.served_config``): the flow fills the rest with its defaults, so a default
    never reaches it as a set value (a fine-tuned network takes its architecture from its
    checkpoint unless the user set one)."""
    given = parse_pairs(pairs)
    doc = config.model_dump(mode="json", exclude_unset=True)
    for key in [k for k in given if k.startswith(CONFIG_PREFIX)]:
        _set(doc, key.removeprefix(CONFIG_PREFIX), _json_or_text(given.pop(key)))
    flow = deployment.flow()
    known = inspect.signature(flow.fn).parameters
    unknown = sorted(set(given) - set(known) | ({"config"} & set(given)))
    if unknown:
        others = [k for k in known if k != "config"]
        takes = f"{', '.join(others)} and config.SECTION.FIELD" if others else "only config.SECTION.FIELD"
        raise SpecError(f"--param {', '.join(unknown)}: {deployment.name} takes {takes}")
    hints = typing.get_type_hints(flow.fn)
    checked = parse(doc, source, RunConfig)
    if "config" in known and "evaluation" in hints["config"].model_fields:  # its methods, before any work
        from services.run_checks import method_errors

        problems = method_errors(checked)
        if problems:
            raise SpecError("; ".join(problems))
    params = {"config": served_config(checked, hints["config"])} if "config" in known else {}
    params.update({name: _typed(name, hints[name], raw) for name, raw in given.items()})
    return params


def create_run(deployment: DeploymentSpec, params: dict[str, Any]):
    """Create (not wait for) a flow run of ``deployment``; returns the FlowRun."""
    from prefect.deployments import run_deployment

    return run_deployment(deployment.full_name, parameters=params, timeout=0)
