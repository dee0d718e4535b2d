"""The render-ready scene cache: bounded, and every scene it hands out stays perturbable however
many other scenes the process builds (the scene registry keeps only 32 unpinned ones)."""
import numpy as np
from pxr import Gf, UsdLux

from pipeline.perturb import sample_perturbation
from pipeline.render import scene as render_scene_module
from pipeline.render.ladder import render_ladder
from pipeline.render.scene import CACHE_SIZE, RENDER_LOCK, cached_scenes, render_scene
from pipeline.scenes import apply_perturbation, scene_info
from pipeline.scenes.mitsuba import REGISTRY_SIZE
from schemas.render import RenderSettings
from schemas.spec import PerturbationSpace


def _tiny_space(tmp_path) -> PerturbationSpace:
    """A 2 m box room with a light, as a USD file: cheap to build many times."""
    from pipeline.scenes.library import authoring as a

    stage = a.new_stage()
    a.box(stage, "/World/Room", (0.0, 1.0, 0.0), (2.0, 2.0, 2.0), a.material(stage, "walls", (0.6, 0.6, 0.6)),
          inward=True)
    light = UsdLux.SphereLight.Define(stage, "/World/Light")
    light.AddTranslateOp().Set(Gf.Vec3d(0.0, 1.5, 0.0))
    light.CreateIntensityAttr(20.0)
    path = a.save(stage, tmp_path)
    return PerturbationSpace.model_validate({"scene": str(path), "hotspots": [[0.0, 0.5, -0.9]],
                                             "camera_boxes": [{"min": [-0.3, 0.8, 0.3], "max": [0.3, 1.2, 0.6]}]})


def test_more_scene_sizes_than_the_registry_holds_render_and_stay_perturbable(tmp_path):
    space = _tiny_space(tmp_path)
    first = render_scene(space, RenderSettings(width=8, height=8, max_depth=2))
    for width in range(9, 9 + REGISTRY_SIZE + 7):  # 39 more distinct sizes
        with RENDER_LOCK:
            scene, _ = render_scene(space, RenderSettings(width=width, height=8, max_depth=2))
            apply_perturbation(scene, sample_perturbation(space, width))
            result = render_ladder(scene, [1], seed=width)
        assert result.halves["A"]["color"].shape == (1, 8, width, 3)
        assert np.isfinite(result.halves["A"]["color"]).all()
        render_scene(space, RenderSettings(width=8, height=8, max_depth=2))  # the first size, used again
    assert cached_scenes() == CACHE_SIZE
    assert first in render_scene_module._CACHE.values()
    scene_info(first.scene)  # raises SceneError if the registry dropped it
    with RENDER_LOCK:
        apply_perturbation(first.scene, sample_perturbation(space, 0))
