"""Built-in USD scenes, authored by code on first use into a cache directory (scene.usda plus
procedural textures, in a folder named by the content hash). Their perturbation spaces ship as
``configs/perturbations/<name>.yaml``."""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from pipeline.scenes.errors import SceneError
from pipeline.scenes.library.bathroom import author_bathroom
from pipeline.scenes.library.courtyard import author_courtyard
from pipeline.scenes.library.glass_still_life import author_glass_still_life
from pipeline.scenes.library.kitchen import author_kitchen
from pipeline.scenes.library.living_room import author_living_room
from pipeline.scenes.library.reading_room import author_reading_room

#: name -> function writing the scene into a directory and returning its .usda path.
BUILTIN_SCENES: dict[str, Callable[[str | Path], Path]] = {
    "living_room": author_living_room, "bathroom": author_bathroom, "kitchen": author_kitchen,
    "courtyard": author_courtyard, "glass_still_life": author_glass_still_life,
    "reading_room": author_reading_room}
SCENE_FILE = "scene.usda"

_AUTHORED: dict[tuple[str, Path], Path] = {}


def cache_dir() -> Path:
    """``$MCDP_SCENE_CACHE``, else ``$XDG_CACHE_HOME/mcdp/scenes`` (default ~/.cache)."""
    if os.environ.get("MCDP_SCENE_CACHE"):
        return Path(os.environ["MCDP_SCENE_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mcdp" / "scenes"


def _digest(directory: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(p for p in directory.rglob("*") if p.is_file()):
        h.update(path.relative_to(directory).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def builtin_scene_path(name: str) -> Path:
    """Path of the built-in scene ``name``: ``<cache>/<name>-<content hash>/scene.usda``, so a
    changed author function never reuses stale files. Authored into a temporary folder that is
    renamed into place, so concurrent processes are safe; authored once per process and cache."""
    if name not in BUILTIN_SCENES:
        raise SceneError(f"unknown built-in scene {name!r}; built-in scenes: "
                         f"{', '.join(sorted(BUILTIN_SCENES))}")
    directory = cache_dir()
    known = _AUTHORED.get((name, directory))
    if known is not None and known.exists():
        return known
    directory.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=directory))
    try:
        BUILTIN_SCENES[name](tmp)
        final = directory / f"{name}-{_digest(tmp)}"
        if not final.exists():
            try:
                os.replace(tmp, final)
            except OSError:  # another process renamed the same content first
                pass
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _AUTHORED[(name, directory)] = final / SCENE_FILE
    return final / SCENE_FILE
