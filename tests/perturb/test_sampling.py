from schemas.spec import PerturbationSpace
from pipeline.perturb import render_seeds, sample_perturbation

SPACE = PerturbationSpace.model_validate({
    "scene": "living_room", "hotspots": [[0, 1, 0], [1, 1, 1]], "count": 20, "seed": 7,
    "camera_boxes": [{"min": [0, 1, 0], "max": [1, 2, 1]}, {"min": [-2, 1, -2], "max": [-1, 2, -1], "weight": 3}],
    "fov_deg": {"min": 30, "max": 70},
    "materials": {"floor": {"choices": [{"family": "diffuse"}, {"family": "metal", "weight": 2}]}},
})


def test_sampling_is_order_and_count_independent():
    forward = [sample_perturbation(SPACE, i) for i in range(20)]
    backward = [sample_perturbation(SPACE, i) for i in reversed(range(20))][::-1]
    assert forward == backward
    bigger = SPACE.model_copy(update={"count": 500})
    assert [sample_perturbation(bigger, i) for i in range(20)] == forward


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
