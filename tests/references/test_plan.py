"""Reference planning and item references from real renders of the living room (16 px probes)."""
import numpy as np

from pipeline.references import plan_references, probe_item, render_item_reference
from schemas.render import ReferenceSettings, RenderSettings
from tests.references.conftest import living_room_space

RENDER = RenderSettings(width=24, height=16, spp_ladder=[1, 2], reference_spp=64,
                        reference=ReferenceSettings(kind="path_traced", rel_mse_threshold=None))


def _probe(space, split: str = "validation"):
    from pipeline.perturb import sample_perturbation

    return probe_item(space, RENDER, sample_perturbation(space, 0), split, 0.01, 8192, 16)


def test_a_glossy_room_needs_more_reference_spp_than_a_diffuse_one():
    diffuse = _probe(living_room_space("diffuse", 1.0))
    glossy = _probe(living_room_space("metal", 0.05))
    assert diffuse.converged and glossy.converged
    assert glossy.spp >= 8 * diffuse.spp
    assert diffuse.rel_mse <= 0.01 and glossy.rel_mse <= 0.01
    assert glossy.samples == glossy.spp * 24 * 16 and glossy.seconds > 0 and diffuse.seconds > 0
    assert 0 < diffuse.reference_share < glossy.reference_share < 1


def test_plan_gives_nfor_training_items_their_fixed_spp():
    render = RENDER.model_copy(update={"reference": ReferenceSettings(kind="nfor")})
    space = living_room_space("diffuse", 1.0)
    plans = plan_references([(space, 5, 0, "train"), (space, 6, 1, "validation")], render, 0.02, 256, 16)
    assert [(p.item, p.kind) for p in plans] == [(5, "nfor"), (6, "path_traced")]
    assert plans[0].spp == 4 * 2 and plans[0].samples == 8 * 24 * 16 and plans[0].seconds > 0
    assert 8 <= plans[1].spp <= 256 and plans[1].to_dict()["split"] == "validation"


def _reference(space, render, index: int, split: str):
    """The reference of item ``index`` of ``space`` at ``render`` (seed 11)."""
    from pipeline.perturb import sample_perturbation
    from pipeline.render.scene import render_scene
    from pipeline.scenes import apply_perturbation

    scene = render_scene(space, render).scene
    pert = sample_perturbation(space, index)
    apply_perturbation(scene, pert)
    return render_item_reference(scene, space, render, pert, split, 11)


def test_item_references_of_each_kind():
    space = living_room_space("diffuse", 1.0)
    fixed = _reference(space, RENDER, 0, "train")
    assert fixed.attrs == {"kind": "path_traced", "spp": 64} and fixed.image.shape == (16, 24, 3)
    adaptive = RENDER.model_copy(update={"reference": ReferenceSettings(rel_mse_threshold=0.02, max_spp=512,
                                                                        probe_resolution=16)})
    ref = _reference(space, adaptive, 0, "validation")
    assert ref.attrs["kind"] == "path_traced" and 8 <= ref.attrs["spp"] <= 512 and "rel_mse_estimate" in ref.attrs
    nfor_kind = RENDER.model_copy(update={"reference": ReferenceSettings(kind="nfor", rel_mse_threshold=None)})
    ref = _reference(space, nfor_kind, 0, "train")
    assert ref.attrs["kind"] == "nfor" and ref.attrs["spp"] == 8 and ref.attrs["solver"]["fallbacks"] == 0
    assert ref.image.shape == (16, 24, 3) and np.isfinite(ref.image).all()
    assert _reference(space, nfor_kind, 1, "test").attrs["kind"] == "path_traced"  # held-out items: path traced


def test_nfor_spp_factor_sets_the_reference_spp_and_plan():
    space = living_room_space("diffuse", 1.0)
    render = RENDER.model_copy(update={"reference": ReferenceSettings(kind="nfor", rel_mse_threshold=None,
                                                                      nfor_spp_factor=4)})
    ref = _reference(space, render, 0, "train")
    assert ref.attrs["spp"] == 16 and ref.attrs["half_spp"] == 8  # 4 x the top rung's full 4 spp
    plan = plan_references([(space, 0, 0, "train")], render, 0.02, 256, 16)[0]
    assert plan.spp == 16 and plan.samples == 16 * 24 * 16
