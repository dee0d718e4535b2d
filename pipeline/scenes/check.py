"""Checks of a perturbation space against the scene it perturbs (what the schema alone cannot
know): material slots, prims, lights and the environment must exist."""
from __future__ import annotations

from pipeline.scenes.converted import ConvertedScene, PrimvarColor
from pipeline.scenes.errors import SceneError
from schemas.spec import PerturbationSpace


def check_space(space: PerturbationSpace, conv: ConvertedScene) -> None:
    """SceneError naming the field (``materials.<slot>``, ``transforms.<prim>``,
    ``lights.<prim>``, ``environment``) and what the scene offers."""
    for slot in sorted(space.materials):
        if slot not in conv.slots:
            raise SceneError(f"materials.{slot}: unknown material slot; {space.scene} has "
                             f"{sorted(conv.slots)}")
        base = conv.scene_dict[slot].base_color
        if isinstance(base, PrimvarColor):
            raise SceneError(f"materials.{slot}: this slot's colour comes per vertex from the primvar "
                             f"{base.name!r} and cannot be given a material family; remove it from "
                             "materials (or bind a material in the stage)")
    for prim in sorted(space.transforms):
        if not conv.movable(prim):
            movable = sorted(set(conv.sources.values()))
            raise SceneError(f"transforms.{prim}: unknown prim (or one without geometry or lights "
                             f"outside instances); e.g. {movable[:8]}")
    lights = sorted(conv.light_keys())
    for prim in sorted(space.lights):
        if prim not in lights:
            raise SceneError(f"lights.{prim}: not a light of {space.scene}; lights: {lights}")
    if space.environment is not None and conv.environment_key() is None:
        raise SceneError(f"environment: {space.scene} has no DomeLight to perturb")
