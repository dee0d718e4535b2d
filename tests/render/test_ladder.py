"""The render stage on the built-in scene: moments, variances, features, determinism."""
import numpy as np
import pytest

from pipeline.core.variant import select_variant
from pipeline.perturb import sample_perturbation
from pipeline.render.ladder import render_ladder, render_reference
from tests.conftest import REPO


@pytest.fixture(scope="module")
def scene():
    import mitsuba as mi  # noqa: F401

    from pipeline.render.channels import INTEGRATOR_NAME
    from pipeline.render.integrator import register
    from pipeline.scenes import apply_perturbation, build_scene, load_scene
    from schemas.io import load

    select_variant()
    register()
    space = load(REPO / "configs" / "quickstart.yaml").dataset.spaces[0].space
    sc = build_scene(load_scene(space.scene), 24, 24, {"type": INTEGRATOR_NAME, "max_depth": 6})
    apply_perturbation(sc, sample_perturbation(space, 0))
    return sc


def test_variance_of_mean_matches_empirical_variance(scene):
    """Moment-based variance of the mean at each rung vs the variance over 48 independent seeds."""
    ladder = [1, 2, 4, 8]
    runs = [render_ladder(scene, ladder, 1000 * k) for k in range(48)]
    for name in ("color", "albedo", "normal", "depth", "visibility"):
        for rung in (2, 3):
            means = np.stack([r.halves["A"][name][rung] for r in runs]).astype(np.float64)
            predicted = np.stack([r.halves["A"][name + "_var"][rung] for r in runs]).mean(0)
            empirical = means.var(0, ddof=1)
            mask = empirical > 1e-10
            if mask.sum() < 10:
                continue
            ratio = predicted[mask].sum() / empirical[mask].sum()
            assert 0.9 <= ratio <= 1.1, f"{name} rung {ladder[rung]}: predicted/empirical {ratio:.3f}"


def test_features_are_sane_and_colour_matches_mitsuba_path(scene):
    import mitsuba as mi

    r = render_ladder(scene, [4, 16], 1)
    a = r.halves["A"]
    n = np.linalg.norm(a["normal"][1], axis=-1)
    assert np.all(n <= 1 + 1e-4), "a mean of unit normals is at most unit length"
    assert np.median(n) > 0.999, "away from edges the mean normal is unit length"
    assert np.all((a["visibility"] >= 0) & (a["visibility"] <= 1))
    assert 0 < a["visibility"][1].mean() < 1
    assert np.all(a["albedo"] >= 0) and np.all(a["albedo"] <= 1.0 + 1e-5)
    assert a["depth"][1].max() > 0
    assert not r.nonfinite
    # mean colour agrees with Mitsuba's own path tracer on the same scene (independent seeds)
    ours, _, _ = render_reference(scene, 512, 11)
    params = mi.traverse(scene)
    assert "sensor.to_world" in params
    ref_scene_dict = {"type": "path", "max_depth": 6}
    path = mi.load_dict(ref_scene_dict)
    theirs = np.asarray(mi.render(scene, integrator=path, spp=512, seed=12))[..., :3]
    assert abs(ours.mean() - theirs.mean()) / theirs.mean() < 0.03


def test_rendering_is_deterministic_per_seed(scene):
    r1 = render_ladder(scene, [1, 2], 5)
    r2 = render_ladder(scene, [1, 2], 5)
    for h in "AB":
        for k, v in r1.halves[h].items():
            assert np.array_equal(v, r2.halves[h][k]), k
    r3 = render_ladder(scene, [1, 2], 9)
    assert not np.array_equal(r1.halves["A"]["color"][0], r3.halves["A"]["color"][0])


def test_reference_traced_in_the_ladder_launch(scene):
    """A reference riding in the ladder's launch: deterministic, and the same image (in the mean)
    as one from its own launch."""
    r1 = render_ladder(scene, [1, 2], 5, reference_spp=256)
    r2 = render_ladder(scene, [1, 2], 5, reference_spp=256)
    assert r1.reference.shape == (24, 24, 3) and r1.reference.dtype == np.float32
    assert np.array_equal(r1.reference, r2.reference)
    assert all(np.array_equal(r1.packed[h], r2.packed[h]) for h in "AB")
    alone, _, _ = render_reference(scene, 256, 6)
    assert abs(r1.reference.mean() - alone.mean()) / alone.mean() < 0.03
    assert render_ladder(scene, [1, 2], 5).reference is None
