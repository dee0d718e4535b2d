"""What `mcdp validate` checks in a run config beyond its schema, before any work: method
patterns against the registered methods, every path it names, and where each relative path
resolves. Nothing is rendered and no checkpoint or scene is loaded."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from schemas.io import SpecError, repo_path
from schemas.oidn import oidn_network_of
from schemas.run import RunConfig


@dataclass
class Findings:
    """``errors``: problems that stop a run (each names its field); ``notes``: where things resolve."""

    errors: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _methods(cfg: RunConfig, out: Findings) -> None:
    from pipeline.evaluate.names import registered_names, run_model_names, select_names

    models = [m.name for m in cfg.evaluation.models] or run_model_names(cfg.training.init_from,
                                                                        cfg.training.oidn_network)
    try:
        chosen = select_names(registered_names(models), cfg.evaluation.methods)
        out.notes.append(f"evaluation.methods: {len(chosen)} methods: {', '.join(chosen)}")
    except ValueError as exc:
        out.errors.append(f"evaluation.methods: {exc}")


def method_errors(cfg: RunConfig) -> list[str]:
    """What stops ``cfg``'s evaluation from choosing its methods (each naming the field), found
    before any work: a pattern matching no method the run will have."""
    out = Findings()
    _methods(cfg, out)
    return out.errors


def _inputs(cfg: RunConfig) -> list[tuple[str, str]]:
    """(field, path) of every input file the config names besides its dataset spaces."""
    ev, init = cfg.evaluation, cfg.training.init_from
    starts = init is not None and oidn_network_of(init) is None  # oidn:NETWORK names no file
    return ([("training.init_from", init)] if starts else []) + \
        [(f"evaluation.models.{n}.path", spec.path) for n, spec in enumerate(ev.models)] + \
        [(f"evaluation.held_out_spaces.{n}", path) for n, path in enumerate(ev.held_out_spaces or [])]


def _paths(cfg: RunConfig, out: Findings) -> None:
    for name, path in _inputs(cfg):
        found = repo_path(path)
        if not found.is_file():
            out.errors.append(f"{name}: {path!r} not found at {found}")
        elif not Path(path).is_absolute():
            out.notes.append(f"{name}: {path!r} is in the repository ({found})")


def _held_out(cfg: RunConfig, out: Findings) -> None:
    from pipeline.evaluate.heldout_spaces import DEFAULT_SPACE, held_out_spaces, seen_scenes

    ev = cfg.evaluation
    if not all(repo_path(path).is_file() for path in ev.held_out_spaces or []):
        return  # a missing file is reported by _paths
    try:
        spaces = held_out_spaces(ev, cfg.dataset)
    except SpecError as exc:
        out.errors.append(str(exc))
        return
    own = sorted({e.space.scene for e in cfg.dataset.spaces} - seen_scenes(cfg.dataset))
    if own:
        out.notes.append(f"held-out scenes (test items only in the dataset): {', '.join(own)}")
    if ev.held_out_spaces is None and spaces and not DEFAULT_SPACE.is_file():
        out.notes.append(f"evaluation.held_out_spaces: {DEFAULT_SPACE} is not shipped; held out instead: "
                         f"{spaces[0].description}")
    elif spaces:
        out.notes.append("held-out scenes rendered for the evaluation: " + ", ".join(h.description for h in spaces))


def check_run_config(cfg: RunConfig, config_path: Path) -> Findings:
    """Every finding for ``cfg`` loaded from ``config_path`` (relative dataset spaces and
    ``work_dir`` were resolved against its directory by ``schemas.io.load``)."""
    from pipeline.paths import RunPaths

    out = Findings()
    out.notes.append(f"outputs go to {RunPaths.of(cfg).root.resolve()} (work_dir resolves against the config file's "
                     f"directory, {config_path.parent.resolve()})")
    for n, entry in enumerate(cfg.dataset.spaces):
        out.notes.append(f"dataset.spaces.{n}: scene {getattr(entry.space, 'scene', entry.space)}, "
                         f"{entry.train_count} train / {entry.validation_count} validation / {entry.test_count} test")
    _methods(cfg, out)
    _paths(cfg, out)
    _held_out(cfg, out)
    return out
