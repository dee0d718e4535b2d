"""Quick look at a converted stage: its camera (or one framing the scene), a default sky when it
has no lights, and a low-spp path-traced render."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.scenes.converted import ConvertedScene, EnvironmentData

#: Radiance of the default sky (uniform, linear RGB) added to stages without lights.
DEFAULT_SKY = (1.0, 1.0, 1.0)
DEFAULT_SKY_KEY = "default_sky"


def with_default_sky(conv: ConvertedScene) -> ConvertedScene:
    """``conv`` itself when it emits light, else a copy lit by a uniform ``DEFAULT_SKY``."""
    if conv.has_lights():
        return conv
    sky = EnvironmentData(texture=None, color=DEFAULT_SKY, scale=1.0, to_world=np.eye(4))
    return replace(conv, scene_dict={**conv.scene_dict, DEFAULT_SKY_KEY: sky},
                   sources={**conv.sources, DEFAULT_SKY_KEY: "/" + DEFAULT_SKY_KEY})


def render_stage(conv: ConvertedScene, width: int, spp: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) linear render of the stage camera (framing camera when there is none; its
    film aspect, else square) with ``with_default_sky``, path traced at ``spp``."""
    import mitsuba as mi

    from pipeline.scenes.mitsuba import build_scene

    aspect = conv.camera.aspect if conv.camera else 1.0
    scene = build_scene(with_default_sky(conv), width, max(1, round(width / aspect)),
                        {"type": "path", "max_depth": 8})
    return np.array(mi.render(scene, spp=spp, seed=seed))[..., :3]
