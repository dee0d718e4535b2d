"""The floor-corrected relMSE on synthetic data of known truth: the converged image mu is known,
the reference and the item's halves are mu plus Gaussian noise of known per-sample variance,
and a method's true relMSE is measured against mu itself."""
import numpy as np
import pytest

from pipeline.score.floor import noise_floor
from pipeline.score.loop import score
from pipeline.score.method import Method
from pipeline.score.metrics import EPS
from pipeline.store.item import FEATURE_CHANNELS, Item

TOP = 32  # spp per half at the item's top rung


def _item(index: int, reference_spp: int, size: int = 96) -> tuple[Item, np.ndarray]:
    """(item, mu): per-sample standard deviation equal to mu (relative noise), so the
    reference's relative error is 1 / sqrt(reference_spp)."""
    rng = np.random.default_rng(index)
    mu = rng.uniform(0.05, 2.0, (size, size, 3))
    halves = {}
    for h in ("A", "B"):
        bufs = {f: np.zeros((1, size, size, c), np.float32) for f, c in FEATURE_CHANNELS.items()}
        bufs["color"][0] = mu + rng.normal(0.0, 1.0, mu.shape) * mu / np.sqrt(TOP)
        halves[h] = {**bufs, **{f + "_var": np.zeros_like(v) for f, v in bufs.items()}}
    reference = (mu + rng.normal(0.0, 1.0, mu.shape) * mu / np.sqrt(reference_spp)).astype(np.float32)
    attrs = {"split": "test", "scene": "known", "reference": {"kind": "path_traced", "spp": reference_spp}}
    return Item(index, [TOP], halves, reference, attrs), mu


@pytest.mark.parametrize("reference_spp", [64, 256])
@pytest.mark.parametrize("bias", [0.0, 0.05, -0.05])
def test_floor_corrected_relmse_is_unbiased_within_5_percent(reference_spp, bias):
    pairs = [_item(i, reference_spp) for i in range(4)]
    method = Method("scaled", lambda b: b["color"] * (1.0 + bias))  # biased by `bias`, noisy at 64 spp
    rows = score([method], [it for it, _ in pairs], metrics=["relmse"], spps=[2 * TOP])
    true = np.mean([(((it.buffers(2 * TOP)["color"] * (1 + bias) - mu) ** 2) / (mu**2 + EPS)).mean()
                    for it, mu in pairs])
    corrected = np.mean([r.values["relmse_corrected"] for r in rows])
    measured = np.mean([r.values["relmse"] for r in rows])
    floor = np.mean([noise_floor(it).value for it, _ in pairs])
    assert corrected == pytest.approx(true, rel=0.05)
    if reference_spp == 64:  # a floor as large as the error itself: the raw relMSE is far off
        assert measured > 1.5 * true and floor > 0.5 * true


def test_no_floor_for_references_without_a_recorded_spp():
    item, _ = _item(0, 64, size=16)
    item.attrs["reference"] = {"kind": "nfor", "spp": 128}
    (row,) = score([Method("id", lambda b: b["color"])], [item], metrics=["relmse"], spps=[2 * TOP])
    assert "relmse_corrected" not in row.values and row.tiles is not None and len(row.tiles) == 16
    with pytest.raises(ValueError, match="path-traced"):
        noise_floor(item)
