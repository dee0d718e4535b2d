import pytest
from pxr import UsdLux

from pipeline.perturb import render_seeds, sample_perturbation
from schemas.perturbation import Perturbation
from schemas.spec import PerturbationSpace

SPACE = PerturbationSpace.model_validate({
    "scene": "living_room", "hotspots": [[0, 1, 0], [1, 1, 1]], "seed": 7,
    "camera_boxes": [{"min": [0, 1, 0], "max": [1, 2, 1]}, {"min": [-2, 1, -2], "max": [-1, 2, -1], "weight": 3}],
    "fov_deg": {"min": 30, "max": 70},
    "materials": {"floor": {"choices": [{"family": "diffuse"}, {"family": "metal", "weight": 2}]}},
})


def test_sampling_is_order_independent():
    forward = [sample_perturbation(SPACE, i) for i in range(20)]
    backward = [sample_perturbation(SPACE, i) for i in reversed(range(20))][::-1]
    assert forward == backward
    assert [sample_perturbation(SPACE, i) for i in (500, 3, 7)] == [sample_perturbation(SPACE, 500), *forward[3:8:4]]


def test_samples_respect_the_space_and_differ_between_items():
    samples = [sample_perturbation(SPACE, i) for i in range(50)]
    assert len({tuple(s.camera.origin) for s in samples}) == 50
    for s in samples:
        assert 30 <= s.camera.fov_deg <= 70
        assert s.camera.target in SPACE.hotspots
        in_box = [all(b.min[k] <= s.camera.origin[k] <= b.max[k] for k in range(3)) for b in SPACE.camera_boxes]
        assert any(in_box)
        assert s.materials["floor"].family in ("diffuse", "metal")
    families = [s.materials["floor"].family for s in samples]
    assert families.count("metal") > families.count("diffuse")  # weight 2 vs 1


def test_seed_changes_samples_and_render_seeds_are_distinct():
    other = SPACE.model_copy(update={"seed": 8})
    assert sample_perturbation(other, 0) != sample_perturbation(SPACE, 0)
    seeds = [s for i in range(10) for s in render_seeds(SPACE.seed, i, 9)]
    assert len(set(seeds)) == len(seeds)


def test_existing_fields_sample_as_before():
    """Values of the living-room space's item 0 from before the space was extended."""
    from schemas.io import load
    from tests.conftest import REPO

    p = sample_perturbation(load(REPO / "configs" / "perturbations" / "living_room.yaml"), 0)
    assert p.seed == 1126952529
    assert p.camera.origin == [1.4202727170050988, 1.203099642188253, 1.1018487287713636]
    assert (p.camera.target, p.camera.fov_deg) == ([1.6, 0.2, -0.6], 56.10874124104627)
    assert p.materials["floor"].base_color == [0.5215579276950557, 0.3512054839014779, 0.20372657125473176]
    assert p.materials["floor"].roughness == 0.9442342352081663
    assert p.materials["metal_object"].base_color == [0.7554591742896242, 0.7567005549385548, 0.6341604214100656]
    assert p.materials["sofa"].base_color == [0.16221652743370418, 0.36541728813414726, 0.17959607206956213]


FULL = PerturbationSpace.model_validate({
    "scene": "glass_still_life", "hotspots": [[0, 1, 0]], "seed": 11, "box_choice": "volume",
    "camera_boxes": [{"min": [0, 1, 0], "max": [1, 2, 1]}, {"min": [-3, 1, -3], "max": [0, 4, 0]}],
    "roll_deg": {"min": -10, "max": 10},
    "materials": {f"slot_{f}": {"choices": [{"family": f}]} for f in
                  ("diffuse", "metal", "wood", "parquet", "tiles", "fabric", "glass")},
    "environment": {"choices": [{"family": "sky"}, {"family": "uniform", "weight": 2}],
                    "rotation_deg": {"min": 0, "max": 360}, "intensity": {"min": 0.5, "max": 2}},
    "transforms": {"/World/A": {"rotate_deg": {"min": -30, "max": 30}, "translate_min": [-1, 0, 0],
                                "translate_max": [1, 0, 0]}},
    "lights": {"/World/L": {"intensity_scale": {"min": 0.5, "max": 2}, "temperature_k": {"min": 3000, "max": 6000}}},
})


def test_every_dimension_is_sampled_in_range_and_recorded():
    samples = [sample_perturbation(FULL, i) for i in range(200)]
    boxes = [s.camera.box for s in samples]
    assert 0.9 < boxes.count(1) / len(boxes) < 1.0  # by volume: 27 / 28
    for s in samples[:40]:
        assert -10 <= s.camera.roll_deg <= 10
        assert {m.family for m in s.materials.values()} == {"diffuse", "metal", "wood", "parquet", "tiles",
                                                           "fabric", "glass"}
        assert s.materials["slot_wood"].texture_seed >= 0
        assert 0 <= s.environment.rotation_deg <= 360 and 0.5 <= s.environment.intensity <= 2
        t = s.transforms["/World/A"]
        assert -30 <= t.rotate_deg <= 30 and -1 <= t.translate[0] <= 1 and t.translate[1:] == [0.0, 0.0]
        light = s.lights["/World/L"]
        assert 3000 <= light.temperature_k <= 6000
        assert light.tint == pytest.approx(list(UsdLux.BlackbodyTemperatureAsRgb(light.temperature_k)))
        assert sum(w * c for w, c in zip((0.2126, 0.7152, 0.0722), light.tint)) == pytest.approx(1.0, abs=0.02)
        assert Perturbation.model_validate(s.model_dump(mode="json")) == s  # exact round trip
    families = [s.environment.family for s in samples]
    assert families.count("uniform") > families.count("sky")


def test_attempts_are_independent_and_reproducible():
    first = [sample_perturbation(FULL, 4, a) for a in range(4)]
    assert len({tuple(p.camera.origin) for p in first}) == 4
    assert first == [sample_perturbation(FULL, 4, a) for a in range(4)]
    assert {p.seed for p in first} == {render_seeds(FULL.seed, 4, 1)[0]} and first[2].attempt == 2
