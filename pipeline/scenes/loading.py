"""Opening a scene as a space (or the CLI) says: a built-in scene by name or a USD file
(.usd/.usda/.usdc/.usdz) confined to a scene root, the stage options applied, converted, and lit
by a uniform default sky when the stage emits no light. ``load_space_scene`` is the one place a
perturbation space's scene is opened (preview, pruning, references, datasets, evaluation), so
they all see the same scene; ``ConvertedScene.stage_record`` says how it was opened."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from pxr import Usd

from pipeline.scenes.converted import ConvertedScene, EnvironmentData
from pipeline.scenes.library import BUILTIN_SCENES, builtin_scene_path
from pipeline.scenes.reference import scene_location
from pipeline.scenes.usd import convert_stage
from pipeline.scenes.usd_stage import open_stage
from schemas.spec import PerturbationSpace, StageOptions

#: Radiance of the default sky (uniform, linear RGB) added to stages without lights.
DEFAULT_SKY = (1.0, 1.0, 1.0)
DEFAULT_SKY_KEY = "default_sky"


def with_default_sky(conv: ConvertedScene) -> ConvertedScene:
    """``conv`` itself when it emits light, else a copy lit by a uniform ``DEFAULT_SKY`` (an
    environment, so a space's ``environment`` can perturb it), with a warning."""
    if conv.has_lights():
        return conv
    sky = EnvironmentData(texture=None, color=DEFAULT_SKY, scale=1.0, to_world=np.eye(4))
    warning = ("no lights and no emissive materials (other than textured ones) in the stage: lit by a uniform "
               "default sky of "
               f"radiance {DEFAULT_SKY[0]:g} (add lights or a DomeLight to the stage, or give the space an "
               "environment to vary it)")
    return replace(conv, scene_dict={**conv.scene_dict, DEFAULT_SKY_KEY: sky},
                   sources={**conv.sources, DEFAULT_SKY_KEY: "/" + DEFAULT_SKY_KEY},
                   warnings=[*conv.warnings, warning])


def scene_file(ref: str, root: str | Path | None = None) -> tuple[Path, Path]:
    """(USD file, scene root) of a scene reference: a built-in name (its cache directory is the
    root) or a path (``reference.scene_location``: relative to ``root`` when given; the root
    defaults to the file's folder). SceneError for an unknown name, a missing file or a file
    outside the root."""
    if ref in BUILTIN_SCENES:
        path = builtin_scene_path(ref)
        return path, path.parent
    return scene_location(ref, root)


def load_scene(ref: str, root: str | Path | None = None,
               options: StageOptions | None = None) -> ConvertedScene:
    """Convert a built-in scene (by name) or a USD file opened with ``options``. The file, every
    layer it composes and every asset path it holds must lie inside the scene root (SceneError
    otherwise): ``root`` when given (a relative ``ref`` is then taken relative to it), else the
    file's directory; a built-in scene's root is its cache directory. A stage without lights
    gets the default sky (``with_default_sky``)."""
    options = options or StageOptions()
    path, root_dir = scene_file(ref, root)
    opened = open_stage(path, root_dir, options)
    conv = with_default_sky(convert_stage(opened.stage, options, opened.warnings))
    conv.stage_record = {"scene": ref, "file": str(path), "scene_root": str(root_dir.resolve()),
                         **conv.stage_record, "default_sky": DEFAULT_SKY_KEY in conv.scene_dict}
    return conv


def load_space_scene(space: PerturbationSpace) -> ConvertedScene:
    """The scene of a perturbation space, opened as the space says (scene, scene_root, stage
    options): the one place preview, pruning, references, datasets and evaluation open it."""
    return load_scene(space.scene, root=space.scene_root, options=space.stage)


def variant_set_owners(ref: str, root: str | Path | None = None) -> dict[str, dict[str, list[str]]]:
    """Variant set name -> prim that has it -> its variants (default selections composed)."""
    path, root_dir = scene_file(ref, root)
    stage = open_stage(path, root_dir).stage
    owners: dict[str, dict[str, list[str]]] = {}
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        sets = prim.GetVariantSets()
        for name in sets.GetNames() if prim.HasVariantSets() else []:
            owners.setdefault(name, {})[str(prim.GetPath())] = list(sets.GetVariantSet(name).GetVariantNames())
    return owners
