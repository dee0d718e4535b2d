"""Reference planning and item references from real renders of the living room (16 px probes)."""
import numpy as np

from pipeline.references import plan_references, probe_item, render_item_reference
from schemas.render import ReferenceSettings, RenderSettings
from tests.references.conftest import living_room_space

RENDER = RenderSettings(width=24, height=16, spp_ladder=[1, 2], reference_spp=64)


def test_a_glossy_room_needs_more_reference_spp_than_a_diffuse_one():
    diffuse = probe_item(living_room_space("diffuse", 1.0), RENDER, 0, "validation", 0.01, 8192, 16)
    glossy = probe_item(living_room_space("metal", 0.05), RENDER, 0, "validation", 0.01, 8192, 16)
    assert diffuse.converged and glossy.converged
    assert glossy.spp >= 8 * diffuse.spp
    assert diffuse.rel_mse <= 0.01 and glossy.rel_mse <= 0.01
    assert glossy.samples == glossy.spp * 24 * 16 and glossy.seconds > diffuse.seconds > 0


def test_plan_gives_nfor_training_items_their_fixed_spp():
    render = RENDER.model_copy(update={"reference": ReferenceSettings(kind="nfor")})
    plans = plan_references(living_room_space("diffuse", 1.0), render, 0.02, 256, 16, [(0, "train"), (1, "validation")])
    assert [(p.item, p.kind) for p in plans] == [(0, "nfor"), (1, "path_traced")]
    assert plans[0].spp == 4 * 2 and plans[0].samples == 8 * 24 * 16 and plans[0].seconds > 0
    assert 8 <= plans[1].spp <= 256 and plans[1].to_dict()["split"] == "validation"


def _scene(space, render, index):
    from pipeline.dataset.build import _scene_for
    from pipeline.perturb import sample_perturbation
    from pipeline.scenes import apply_perturbation
    from schemas.run import DatasetConfig

    scene, _ = _scene_for(space, DatasetConfig(space=space, render=render))
    apply_perturbation(scene, sample_perturbation(space, index))
    return scene


def test_item_references_of_each_kind():
    space = living_room_space("diffuse", 1.0)
    fixed = render_item_reference(_scene(space, RENDER, 0), space, RENDER, 0, "train", 11)
    assert fixed.attrs == {"kind": "path_traced", "spp": 64} and fixed.image.shape == (16, 24, 3)
    adaptive = RENDER.model_copy(update={"reference": ReferenceSettings(rel_mse_threshold=0.02, max_spp=512,
                                                                        probe_resolution=16)})
    ref = render_item_reference(_scene(space, adaptive, 0), space, adaptive, 0, "validation", 11)
    assert ref.attrs["kind"] == "path_traced" and 8 <= ref.attrs["spp"] <= 512 and "rel_mse_estimate" in ref.attrs
    nfor_kind = RENDER.model_copy(update={"reference": ReferenceSettings(kind="nfor")})
    ref = render_item_reference(_scene(space, nfor_kind, 0), space, nfor_kind, 0, "train", 11)
    assert ref.attrs["kind"] == "nfor" and ref.attrs["spp"] == 8 and ref.attrs["solver"]["fallbacks"] == 0
    assert ref.image.shape == (16, 24, 3) and np.isfinite(ref.image).all()
    assert render_item_reference(_scene(space, nfor_kind, 1), space, nfor_kind, 1, "validation", 11).attrs["kind"] \
        == "path_traced"  # held-out items always get a path-traced reference
