"""Built-in USD scenes, authored on first use into a cache directory, and their default
perturbation spaces (Mitsuba world coordinates: metres, Y up)."""
from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from pipeline.scenes.errors import SceneError
from pipeline.scenes.library.living_room import author_living_room

#: name -> function writing the scene as a .usda file at the given path.
BUILTIN_SCENES: dict[str, Callable[[str | Path], Path]] = {"living_room": author_living_room}

LIVING_ROOM_HOTSPOTS: list[list[float]] = [
    [0.0, 0.6, -2.0],   # sofa
    [0.0, 0.45, -0.8],  # coffee table
    [0.25, 0.6, -0.8],  # metal sphere on the table
    [1.6, 0.2, -0.6],   # pouf
    [-1.8, 1.2, -2.2],  # back-left corner
]

#: name -> default perturbation-space fields (see schemas.spec.PerturbationSpace).
DEFAULT_SPACES: dict[str, dict] = {
    "living_room": {
        "hotspots": LIVING_ROOM_HOTSPOTS,
        "camera_boxes": [{"min": [-1.8, 1.0, 0.4], "max": [1.8, 2.0, 2.2]}],
        "fov_deg": {"min": 45.0, "max": 70.0},
    },
}


_AUTHORED: dict[tuple[str, Path], Path] = {}


def cache_dir() -> Path:
    """``$MCDP_SCENE_CACHE``, else ``$XDG_CACHE_HOME/mcdp/scenes`` (default ~/.cache)."""
    if os.environ.get("MCDP_SCENE_CACHE"):
        return Path(os.environ["MCDP_SCENE_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mcdp" / "scenes"


def builtin_scene_path(name: str) -> Path:
    """Path of the built-in scene ``name`` as a .usda file named by its content hash, so a
    changed author function never reuses a stale file. Authored through a temporary file and
    ``os.replace``, so concurrent processes are safe; authored once per process and directory."""
    if name not in BUILTIN_SCENES:
        raise SceneError(f"unknown built-in scene {name!r}; built-in scenes: "
                         f"{', '.join(sorted(BUILTIN_SCENES))}")
    directory = cache_dir()
    known = _AUTHORED.get((name, directory))
    if known is not None and known.exists():
        return known
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}-", suffix=".usda", dir=directory)
    os.close(fd)
    try:
        BUILTIN_SCENES[name](tmp)
        digest = hashlib.sha256(Path(tmp).read_bytes()).hexdigest()[:16]
        path = directory / f"{name}-{digest}.usda"
        if not path.exists():
            os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    _AUTHORED[(name, directory)] = path
    return path
