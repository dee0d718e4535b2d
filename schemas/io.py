"""Load specs and run configs from YAML or JSON, with errors that name the field and the fix.

Input is bounded before it is trusted: at most ``MAX_SPEC_BYTES``, UTF-8 text, YAML without
aliases (no expansion bombs) and no duplicate keys in YAML or JSON.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, get_args

import yaml
from pydantic import BaseModel, ValidationError

from schemas.oidn import oidn_network_of
from schemas.run import RunConfig
from schemas.spec import BuiltinScene, PerturbationSpace

KINDS: dict[str, type[BaseModel]] = {"perturbation_space": PerturbationSpace, "run_config": RunConfig}

#: Largest spec or config file read (bytes): specs name scenes by path rather than inlining data,
#: and parsing this much YAML takes about 1.5 s.
MAX_SPEC_BYTES = 256 * 1024


class SpecError(ValueError):
    """A spec or config that cannot be used; the message names the field and what is allowed."""


class _SpecLoader(yaml.SafeLoader):
    """PyYAML's safe loader refusing aliases (``*name``, so no exponential expansion) and
    duplicate keys (which would otherwise be silently last-wins)."""

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, f"alias *{event.anchor} is not allowed in a spec; write the "
                                              "value out (anchors and aliases are refused)", event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:  # unhashable key: the base class reports it
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}; keep one",
                                                        key_node.start_mark)
        return super().construct_mapping(node, deep)


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error in one line: the problem and where it is (PyYAML's own text spans lines)."""
    problem = getattr(exc, "problem", None) or str(exc).strip().splitlines()[0]
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    if isinstance(exc, yaml.constructor.ConstructorError) and "constructor for the tag" in problem:
        problem += " (tags that make Python objects are refused; write plain values)"
    return problem if mark is None else f"{problem} (line {mark.line + 1}, column {mark.column + 1})"


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}; keep one")
        out[key] = value
    return out


def load_document(path: str | Path) -> dict[str, Any]:
    """Parse a .yaml/.yml/.json file into a mapping."""
    p = Path(path)
    if not p.is_file():
        raise SpecError(f"{p}: file not found" + ("" if p.is_absolute() else f" (in {Path.cwd()})"))
    size = p.stat().st_size
    if size > MAX_SPEC_BYTES:
        raise SpecError(f"{p}: {size} bytes, more than a spec may have ({MAX_SPEC_BYTES}); name scenes and "
                        "spaces by path instead of inlining them")
    raw = p.read_bytes()
    is_json = p.suffix.lower() == ".json"
    try:
        text = raw.decode("utf-8")
        if "\x00" in text:
            raise UnicodeError("it holds NUL bytes")
    except UnicodeError as exc:
        raise SpecError(f"{p}: not a text file (UTF-8 {'JSON' if is_json else 'YAML'} expected: {exc})") from None
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys) if is_json else yaml.load(text, Loader=_SpecLoader)
    except yaml.YAMLError as exc:
        raise SpecError(f"{p}: not valid YAML: {_yaml_problem(exc)}") from None
    except ValueError as exc:  # JSONDecodeError is a ValueError, and so is a duplicate key
        raise SpecError(f"{p}: not valid JSON: {exc}") from None
    except RecursionError:
        raise SpecError(f"{p}: nested too deeply to be a spec") from None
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
        got_s = "" if isinstance(got, dict) or err["type"] == "missing" else f" (got {_short(got)})"
        lines.append(f"{source}: {loc}: {msg}{got_s}")
    return "\n".join(lines)


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def parse(data: dict[str, Any], source: str, expect: type[BaseModel] | None = None) -> BaseModel:
    """Validate a mapping into the model its ``kind`` names (or ``expect``)."""
    kind = data.get("kind")
    if expect is None:
        if not isinstance(kind, str) or kind not in KINDS:
            raise SpecError(f"{source}: kind: must be one of {sorted(KINDS)} (got {_short(kind)})")
        expect = KINDS[kind]
    try:
        return expect.model_validate(data)
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, source)) from None


#: The repository root. A path a config names inside it is kept relative to it (a shipped model or
#: space is found in whichever checkout or image reads the config); ``repo_path`` reads it back.
REPO = Path(__file__).resolve().parents[1]
#: The shipped configs: ``perturbations/SCENE.yaml`` is the space of each built-in scene.
CONFIGS_DIR = REPO / "configs"


def _beside(config: str | Path, value: str) -> Path:
    """``value`` resolved against the directory of the file ``config`` (absolute values as they are)."""
    return Path(value) if Path(value).is_absolute() else Path(os.path.normpath(Path(config).parent / value))


def _input(config: str | Path, value: str) -> str:
    """An input file ``config`` names: beside it, else (a relative path that is not beside it but is
    in the repository, as a saved config or a form writes ``models/library-full.pt``) the
    repository's; kept repository-relative when it lies in ``REPO``."""
    path = Path(os.path.abspath(_beside(config, value)))
    if not path.exists() and not Path(value).is_absolute() and (REPO / value).exists():
        path = REPO / value
    return path.relative_to(REPO).as_posix() if path.is_relative_to(REPO) else str(path)


def repo_path(value: str | Path) -> Path:
    """Where an input path of a loaded config is: absolute as it is, relative against ``REPO``
    (``load`` leaves only repository files relative; a form or a test may name them so too)."""
    path = Path(value).expanduser()
    return path if path.is_absolute() else REPO / path


def space_file(ref: str, base: str | Path) -> Path:
    """The file a dataset's ``space`` string names: a built-in scene's shipped space
    (``configs/perturbations/SCENE.yaml``), else ``ref`` resolved against the folder ``base``."""
    if ref in get_args(BuiltinScene):
        return CONFIGS_DIR / "perturbations" / f"{ref}.yaml"
    return Path(ref) if Path(ref).is_absolute() else Path(os.path.normpath(Path(base) / ref))


EXTENDS = "extends"


def _extended(path: str | Path, data: dict[str, Any], chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """``data`` over the config its ``extends`` names (a file in the same folder, so that the
    relative paths of both resolve alike): each top-level key ``data`` sets replaces the base's
    whole, the rest is the base's. A base may extend another; a cycle is a SpecError."""
    if EXTENDS not in data:
        return data
    ref, here = data[EXTENDS], Path(path).resolve()
    if not isinstance(ref, str) or not ref or Path(ref).name != ref:
        raise SpecError(f"{path}: {EXTENDS}: name a config file in the same folder (e.g. library.yaml), got "
                        f"{_short(ref)}")
    base = here.parent / ref
    if base in (*chain, here):
        raise SpecError(f"{path}: {EXTENDS}: {ref} extends back to {here.name}; break the cycle")
    if not base.is_file():
        raise SpecError(f"{path}: {EXTENDS}: {ref} is not a file beside it (in {here.parent})")
    merged = _extended(base, load_document(base), (*chain, here))
    merged.update({k: v for k, v in data.items() if k != EXTENDS})
    return merged


def load(path: str | Path, expect: type[BaseModel] | None = None) -> BaseModel:
    """Load and validate a spec/config file (over the one its ``extends`` names, if any: each
    top-level section it sets replaces the base's). Relative paths in it resolve against the file's
    directory: a run config's ``work_dir``; its input files (space paths, a built-in scene's name
    standing for its shipped space; ``training.init_from``, evaluated model paths, held-out
    spaces), kept repository-relative where they lie in the repository (``repo_path`` reads
    them); a space's ``scene`` / ``scene_root``."""
    model = parse(_extended(path, load_document(path)), str(path), expect)
    if isinstance(model, PerturbationSpace):
        model = model.anchored(Path(path).parent)
    if isinstance(model, RunConfig):
        model.work_dir = str(_beside(path, model.work_dir))
        if model.training.init_from is not None and oidn_network_of(model.training.init_from) is None:
            model.training.init_from = _input(path, model.training.init_from)
        ev = model.evaluation
        for spec in ev.models:
            spec.path = _input(path, spec.path)
        if ev.held_out_spaces:
            ev.held_out_spaces = [_input(path, s) for s in ev.held_out_spaces]
        for n, entry in enumerate(model.dataset.spaces):
            if isinstance(entry.space, PerturbationSpace):
                entry.space = entry.space.anchored(Path(path).parent)
            if isinstance(entry.space, str):
                space_path = space_file(entry.space, Path(path).parent)
                if not space_path.is_file():
                    raise SpecError(f"{path}: dataset.spaces.{n}.space: {entry.space!r} resolves to {space_path}, "
                                    f"which does not exist (relative paths resolve against the config file's "
                                    f"directory, {Path(path).parent.resolve()})")
                try:
                    entry.space = load(space_path, PerturbationSpace)
                except SpecError as exc:
                    raise SpecError(f"{path}: dataset.spaces.{n}.space: {exc}") from None
    return model
