"""Where a scene reference points, checked without opening anything (no USD import, so `mcdp
validate` stays fast): a built-in scene name, or a USD file (by suffix) that exists, is a
regular file and lies inside its scene root. The root is ``scene_root`` when given (a relative
scene is then relative to it), else the scene file's folder."""
from __future__ import annotations

from pathlib import Path
from typing import get_args

from pipeline.scenes.errors import SceneError
from schemas.spec import USD_SUFFIXES, BuiltinScene

BUILTIN_NAMES = get_args(BuiltinScene)


def choices() -> str:
    """What a scene reference may be, in words."""
    return (f"built-in scenes: {', '.join(sorted(BUILTIN_NAMES))}; otherwise pass a path to a "
            f"{'/'.join(USD_SUFFIXES)} file")


def outside_root(what: str, path: str | Path, root: Path) -> SceneError:
    """The one error for any path outside the scene root, whether or not it exists: it names the
    path as written (never where a symlink points)."""
    return SceneError(f"{what} {path} is outside the scene root {root.resolve()} (or links out of it); only files "
                      "under the root are read (set scene_root to a folder that holds them all)")


def is_inside(path: str | Path, root: Path) -> bool:
    """``path`` with symlinks resolved (and ``..`` applied) lies under ``root`` (resolved);
    nothing is opened (lstat and readlink only)."""
    return Path(path).resolve().is_relative_to(root.resolve())


def scene_location(ref: str, root: str | Path | None = None) -> tuple[Path, Path]:
    """(USD file, scene root) of a scene path reference (not a built-in name); SceneError for a
    file of another kind, one outside the root, a missing file or one that is not a regular file."""
    path = Path(ref).expanduser()
    folder = Path(root).expanduser() if root is not None else None
    if folder is not None:
        path = folder / path
    if path.suffix.lower() not in USD_SUFFIXES:
        raise SceneError(f"unknown scene {ref!r}; {choices()}")
    folder = folder if folder is not None else path.parent
    if not is_inside(path, folder):
        raise outside_root("scene", path, folder)
    if not path.is_file():
        raise SceneError(f"scene file {path} {'is not a regular file' if path.exists() else 'not found'}; "
                         f"{choices()}")
    return path, folder


def check_scene_reference(ref: str, root: str | Path | None = None) -> None:
    """SceneError unless ``ref`` is a built-in scene or a usable USD file (``scene_location``)."""
    if ref not in BUILTIN_NAMES:
        scene_location(ref, root)
