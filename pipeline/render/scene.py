"""The render-ready scene: a space's scene converted, built with the feature integrator at a
render resolution, and cached for reuse by every item of that space in this process.

``render_scene(space, render)`` returns the cached (scene, conversion) for the space's scene
and stage options at ``render``'s width, height and max depth. The cache is bounded
(``CACHE_SIZE`` scenes, least recently used evicted); it pins what it holds in the scene
registry (``pipeline.scenes.pin_scene``) and releases what it evicts, so a cached scene is
always perturbable however many other scenes the process builds. Mitsuba scenes are not safe to
re-parameterise from two threads: hold ``RENDER_LOCK`` from ``apply_perturbation`` to the end
of the render.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from typing import NamedTuple

import mitsuba as mi

from pipeline.core.variant import select_variant
from pipeline.render.channels import INTEGRATOR_NAME
from pipeline.render.integrator import register
from pipeline.scenes import ConvertedScene, build_scene, load_space_scene, pin_scene, release_scene
from schemas.render import RenderSettings
from schemas.spec import PerturbationSpace

#: One render at a time per process (Mitsuba scenes are re-parameterised in place).
RENDER_LOCK = threading.RLock()
#: Render-ready scenes kept per process (each holds its geometry and textures on the device).
CACHE_SIZE = 8


class RenderScene(NamedTuple):
    scene: mi.Scene
    conv: ConvertedScene


_CACHE: OrderedDict[tuple, RenderScene] = OrderedDict()


def scene_key(space: PerturbationSpace, render: RenderSettings) -> tuple:
    """What determines a render-ready scene: the scene, how its stage is opened, the film size
    and the path depth."""
    return (space.scene, space.scene_root, space.stage.model_dump_json(), render.width, render.height,
            render.max_depth)


def render_scene(space: PerturbationSpace, render: RenderSettings) -> RenderScene:
    """The cached render-ready scene of ``space`` at ``render``'s size (built on first use)."""
    key = scene_key(space, render)
    with RENDER_LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key]
        select_variant()
        register()
        conv = load_space_scene(space)
        scene = build_scene(conv, render.width, render.height,
                            {"type": INTEGRATOR_NAME, "max_depth": render.max_depth})
        pin_scene(scene)
        _CACHE[key] = RenderScene(scene, conv)
        while len(_CACHE) > CACHE_SIZE:
            _, old = _CACHE.popitem(last=False)
            release_scene(old.scene)
        return _CACHE[key]


def cached_scenes() -> int:
    """How many render-ready scenes this process holds."""
    return len(_CACHE)
