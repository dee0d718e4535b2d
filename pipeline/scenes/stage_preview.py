"""Quick look at a converted stage: its camera (or one framing the scene) and a low-spp
path-traced render (``load_scene`` has already lit an unlit stage with the default sky)."""
from __future__ import annotations

import numpy as np

from pipeline.scenes.converted import ConvertedScene


def render_stage(conv: ConvertedScene, width: int, spp: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) linear render of the stage camera (framing camera when there is none; its
    film aspect, else square), path traced at ``spp``."""
    import mitsuba as mi

    from pipeline.scenes.mitsuba import build_scene

    aspect = conv.camera.aspect if conv.camera else 1.0
    scene = build_scene(conv, width, max(1, round(width / aspect)), {"type": "path", "max_depth": 8})
    return np.array(mi.render(scene, spp=spp, seed=seed))[..., :3]
