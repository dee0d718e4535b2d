"""Pruning rejects constructed bad cameras and lighting, re-samples deterministically, and fails
with a clear error when a space yields too few valid perturbations."""
from __future__ import annotations

import pytest

from pipeline.perturb import sample_perturbation
from pipeline.render.pruning import PruningError, sample_valid_perturbation
from pipeline.scenes import SceneError
from schemas.spec import PerturbationSpace

GOOD_CAMERA = [1.5, 1.6, 1.5]


def space(camera, hotspot=(0.0, 1.0, 0.0), **fields) -> PerturbationSpace:
    """A space with one camera position (a point box) and one hotspot in the test room."""
    boxes = fields.pop("camera_boxes", None) or [{"min": list(camera), "max": list(camera)}]
    return PerturbationSpace.model_validate({
        "scene": "room.usda", "hotspots": [list(hotspot)], "camera_boxes": boxes,
        "fov_deg": {"min": 50.0, "max": 50.0}, "seed": 3, **fields})


@pytest.mark.parametrize("camera, hotspot, lights, reason", [
    ((0.0, 0.5, 0.0), (1.5, 1.0, 1.5), {}, "inside_geometry"),        # in the block
    ((1.96, 1.5, 1.0), (0.0, 1.0, 0.0), {}, "too_close"),             # 4 cm from a wall
    ((0.0, 0.6, 1.5), (0.0, 0.6, -1.5), {}, "hotspot_occluded"),       # block in between
    ((1.5, 1.5, 1.5), (1.5, 1.5, 2.0), {}, "flat_surface"),            # facing a wall at 0.5 m
    (GOOD_CAMERA, (0.0, 1.0, 0.0), {"/World/Light": {"intensity_scale": {"min": 0, "max": 0}}}, "too_dark"),
    (GOOD_CAMERA, (0.0, 1.0, 0.0), {"/World/Light": {"intensity_scale": {"min": 500, "max": 500}}},
     "blown_out"),
])
def test_bad_cameras_and_lighting_are_rejected(room, camera, hotspot, lights, reason):
    bad = space(camera, hotspot, lights=lights, pruning={"max_attempts": 2})
    with pytest.raises(PruningError, match=rf"all 2 attempts for item 0 were rejected \({reason}: 2\)"):
        sample_valid_perturbation(bad, 0, room[1])


def test_good_camera_is_accepted_at_once_with_its_measures(room):
    p, record = sample_valid_perturbation(space(GOOD_CAMERA), 0, room[1])
    assert p == sample_perturbation(space(GOOD_CAMERA), 0)
    assert (record.attempts, record.rejections) == (1, {})
    assert record.measures["hotspot_visible"] == 1.0 and record.measures["min_distance_m"] > 0.4
    assert 0.0 < record.measures["flat_fraction"] < 0.85 and record.measures["mean_luminance"] > 0.01


def test_resampling_is_counted_and_order_independent(room):
    mixed = space(None, camera_boxes=[{"min": [-0.3, 0.2, -0.3], "max": [0.3, 0.8, 0.3]},  # in the block
                                      {"min": [1.0, 1.2, 1.0], "max": [1.7, 2.0, 1.7]}])
    forward = [sample_valid_perturbation(mixed, i, room[1]) for i in range(6)]
    backward = [sample_valid_perturbation(mixed, i, room[1]) for i in reversed(range(6))][::-1]
    assert forward == backward
    assert any(r.attempts > 1 for _, r in forward)
    for p, r in forward:
        assert p.attempt == r.attempts - 1 and sum(r.rejections.values()) == r.attempts - 1
        assert p.camera.box == 1 and set(r.rejections) <= {"inside_geometry", "too_close"}
        assert p == sample_perturbation(mixed, p.index, p.attempt)


def test_space_naming_what_the_scene_lacks_is_refused(room):
    with pytest.raises(SceneError, match=r"materials\.curtains: unknown material slot.*'block'"):
        sample_valid_perturbation(space(GOOD_CAMERA, materials={"curtains": {"choices": [{"family": "metal"}]}}),
                                  0, room[1])
