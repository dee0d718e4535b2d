"""Load specs and run configs from YAML or JSON, with errors that name the field and the fix."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from schemas.run import RunConfig
from schemas.spec import PerturbationSpace

KINDS: dict[str, type[BaseModel]] = {"perturbation_space": PerturbationSpace, "run_config": RunConfig}


class SpecError(ValueError):
    """A spec or config that cannot be used; the message names the field and what is allowed."""


def load_document(path: str | Path) -> dict[str, Any]:
    """Parse a .yaml/.yml/.json file into a mapping."""
    p = Path(path)
    if not p.is_file():
        raise SpecError(f"{p}: file not found")
    text = p.read_text()
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise SpecError(f"{p}: not valid {'JSON' if p.suffix.lower() == '.json' else 'YAML'}: {exc}") from None
    if not isinstance(data, dict):
        raise SpecError(f"{p}: the top level must be a mapping with a 'kind' field")
    return data


def format_validation_error(exc: ValidationError, source: str) -> str:
    """One line per problem: ``source: field.path: message (got value)``."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key (a typo?); remove it or check the schema in schemas/json/"
        got = err.get("input")
        got_s = "" if isinstance(got, dict) or err["type"] == "missing" else f" (got {got!r})"
        lines.append(f"{source}: {loc}: {msg}{got_s}")
    return "\n".join(lines)


def parse(data: dict[str, Any], source: str, expect: type[BaseModel] | None = None) -> BaseModel:
    """Validate a mapping into the model its ``kind`` names (or ``expect``)."""
    kind = data.get("kind")
    if expect is None:
        if kind not in KINDS:
            raise SpecError(f"{source}: kind: must be one of {sorted(KINDS)} (got {kind!r})")
        expect = KINDS[kind]
    try:
        return expect.model_validate(data)
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, source)) from None


def load(path: str | Path, expect: type[BaseModel] | None = None) -> BaseModel:
    """Load and validate a spec/config file; relative space paths in a run config, and a
    space's relative ``scene`` / ``scene_root``, resolve against the file's directory."""
    model = parse(load_document(path), str(path), expect)
    if isinstance(model, PerturbationSpace):
        model = model.anchored(Path(path).parent)
    if isinstance(model, RunConfig):
        for n, entry in enumerate(model.dataset.spaces):
            if isinstance(entry.space, PerturbationSpace):
                entry.space = entry.space.anchored(Path(path).parent)
            if isinstance(entry.space, str):
                space_path = Path(entry.space)
                if not space_path.is_absolute():
                    space_path = Path(path).parent / space_path
                try:
                    entry.space = load(space_path, PerturbationSpace)
                except SpecError as exc:
                    raise SpecError(f"{path}: dataset.spaces.{n}.space: {exc}") from None
    return model
