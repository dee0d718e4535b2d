"""Which scenes a spec submitted to a server may name: built-in scenes, files under the shipped
``configs/`` and files under the scene roots the server is configured with (`mcdp serve
--scene-root DIR`). Space files a run config points to, and a space's ``scene_root``, must lie
there too (a worker would read them). `mcdp validate --served` and the workers (before a flow
run starts) call ``scene_problems``; local runs keep any path."""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

from pydantic import BaseModel

from pipeline.paths import CONFIGS_DIR
from schemas.io import SpecError, load, repo_path, space_file
from schemas.run import RunView
from schemas.spec import PerturbationSpace


def describe_roots(roots: Sequence[Path]) -> str:
    """What a server with scene roots ``roots`` allows, for error messages."""
    from pipeline.scenes.library import BUILTIN_SCENES

    places = ", ".join(str(r) for r in [*roots, CONFIGS_DIR])
    extra = "" if roots else " (the server has no --scene-root)"
    return f"built-in scenes ({', '.join(sorted(BUILTIN_SCENES))}) or files under {places}{extra}"


def _under(path: str | Path, roots: Sequence[Path], base: Path) -> bool:
    from pipeline.scenes.assets import file_of

    resolved = (base / file_of(Path(path).expanduser())).resolve()
    return any(resolved.is_relative_to(r.resolve()) for r in [*roots, CONFIGS_DIR])


def _spaces(model: BaseModel, base: Path) -> Iterator[tuple[str, PerturbationSpace | Path]]:
    """(field, space or the space file it names) of every perturbation space a spec names;
    held-out space files resolve as the evaluation does (``schemas.io.repo_path``)."""
    if isinstance(model, PerturbationSpace):
        yield "", model
        return
    if not isinstance(model, RunView):  # a run config, or a view of one (a served flow's config)
        return
    dataset, evaluation = getattr(model, "dataset", None), getattr(model, "evaluation", None)
    for n, entry in enumerate(dataset.spaces if dataset else []):
        yield f"dataset.spaces.{n}.space", entry.space if isinstance(entry.space, PerturbationSpace) \
            else space_file(entry.space, base)
    for n, name in enumerate(evaluation.held_out_spaces or [] if evaluation else []):
        yield f"evaluation.held_out_spaces.{n}", repo_path(name)


def _space_problems(space: PerturbationSpace, roots: Sequence[Path], base: Path) -> list[str]:
    from pipeline.scenes.library import BUILTIN_SCENES

    if space.scene in BUILTIN_SCENES:
        return []
    problems = []
    scene = space.scene if space.scene_root is None else Path(space.scene_root) / space.scene
    if not _under(scene, roots, base):
        problems.append(f"scene: {space.scene!r} is not allowed on this server; allowed: {describe_roots(roots)}")
    if space.scene_root is not None and not _under(space.scene_root, roots, base):
        problems.append(f"scene_root: {space.scene_root!r} is not allowed on this server; allowed: "
                        f"{describe_roots(roots)}")
    return problems


def scene_problems(model: BaseModel, roots: Sequence[Path], base: Path | None = None) -> list[str]:
    """One ``field: problem`` line per scene, scene root or space file of ``model`` that lies
    outside what the server allows; relative paths resolve against ``base`` (default: the
    current directory, where flow runs start). Empty when everything is allowed."""
    base = base or Path.cwd()
    problems: list[str] = []
    for field, space in _spaces(model, base):
        prefix = f"{field}." if field else ""
        if isinstance(space, Path):
            if not _under(space, roots, base):
                problems.append(f"{field}: space file {space} is not allowed on this server; allowed: "
                                f"{describe_roots(roots)}")
                continue
            if not space.is_file():
                continue  # nothing to read; the flow itself reports the missing file
            try:
                space, prefix = load(space, PerturbationSpace), f"{field} ({space}): "
            except SpecError as exc:
                problems.append(f"{field}: {exc}")
                continue
        problems.extend(prefix + p for p in _space_problems(space, roots, base))
    return problems
