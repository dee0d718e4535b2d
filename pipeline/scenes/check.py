"""Checks of a perturbation space against the scene it perturbs (what the schema alone cannot
know): material slots, prims, lights and the environment must exist; hotspots and camera boxes
must lie near the scene (``mcdp validate --deep``)."""
from __future__ import annotations

import numpy as np

from pipeline.scenes.converted import ConvertedScene, PrimvarColor
from pipeline.scenes.errors import SceneError
from pipeline.scenes.framing import scene_bounds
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


#: How far hotspots may lie outside the scene bounds: this share of the bounds' diagonal, plus
#: ``HOTSPOT_SLACK_M``. Camera boxes must meet the bounds grown by ``CAMERA_REACH`` diagonals
#: plus ``CAMERA_SLACK_M`` (cameras outside an object are normal; a hundred times its size away
#: is a units mistake).
HOTSPOT_MARGIN, HOTSPOT_SLACK_M = 0.1, 0.05
CAMERA_REACH, CAMERA_SLACK_M = 3.0, 1.0


def check_space_bounds(space: PerturbationSpace, conv: ConvertedScene) -> None:
    """SceneError naming ``hotspots.<i>`` or ``camera_boxes.<i>`` when it lies outside the scene
    bounds (metres, grown by the margins above), with the bounds."""
    bounds = scene_bounds(conv)
    if bounds is None:
        raise SceneError(f"scene: {space.scene} has no geometry to look at")
    lo, hi = bounds
    diagonal = float(np.linalg.norm(hi - lo))
    where = f"the scene bounds {_fmt(lo)}..{_fmt(hi)} m"
    grow = HOTSPOT_MARGIN * diagonal + HOTSPOT_SLACK_M
    for i, hotspot in enumerate(space.hotspots):
        p = np.asarray(hotspot, dtype=float)
        if np.any(p < lo - grow) or np.any(p > hi + grow):
            raise SceneError(f"hotspots.{i}: {_fmt(p)} lies outside {where} (grown by {grow:.3g} m); "
                             "hotspots must be points of the scene (check the units: metres, Y up)")
    reach = CAMERA_REACH * diagonal + CAMERA_SLACK_M
    for i, box in enumerate(space.camera_boxes):
        bmin, bmax = np.asarray(box.min, dtype=float), np.asarray(box.max, dtype=float)
        if np.any(bmax < lo - reach) or np.any(bmin > hi + reach):
            raise SceneError(f"camera_boxes.{i}: {_fmt(bmin)}..{_fmt(bmax)} is further than {reach:.3g} m from "
                             f"{where}; move it near the scene (check the units: metres, Y up)")


def _fmt(v) -> str:
    return "[" + ", ".join(f"{float(x):.3g}" for x in v) + "]"
