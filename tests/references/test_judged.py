"""References that can judge, rendered for real: a test item's reference is traced in halves
until its own estimated error is a set fraction of the item's top-rung input error (or the cap);
training items keep their NFOR-style reference."""
import numpy as np
import pytest

from pipeline.dataset import build_dataset
from pipeline.references.adaptive import estimate_rel_mse
from pipeline.score.floor import noise_floor
from pipeline.store import DatasetStore
from schemas.io import load
from schemas.render import ReferenceSettings, RenderSettings
from schemas.run import DatasetConfig, SpaceItems
from tests.conftest import REPO

pytestmark = pytest.mark.pipeline_data


@pytest.mark.parametrize("fraction, max_spp", [(0.1, 4096), (1e-4, 64)])
def test_test_references_stop_at_a_fraction_of_the_input_error(tmp_path, fraction, max_spp):
    render = RenderSettings(width=16, height=16, spp_ladder=[1, 4], max_depth=3,
                            reference=ReferenceSettings(input_fraction=fraction, max_spp=max_spp))
    space = SpaceItems(space=load(REPO / "configs" / "perturbations" / "living_room.yaml"), train_count=1,
                       validation_count=0, test_count=1)
    store = DatasetStore(build_dataset(str(tmp_path / "d.zarr"), DatasetConfig(spaces=[space], render=render)))
    (train,), (test,) = store.complete_items("train"), store.complete_items("test")
    assert store.item_attrs(train)["reference"]["kind"] == "nfor"  # training items: untouched
    item = store.read_item(test)
    ref = item.attrs["reference"]
    top = estimate_rel_mse(item.half("A", 4)["color"], item.half("B", 4)["color"])
    assert ref["estimated_from"] == "its own halves at full size" and ref["input_fraction"] == fraction
    assert ref["input_rel_mse"] == pytest.approx(top, rel=1e-3) and ref["threshold"] == pytest.approx(fraction * top,
                                                                                                      rel=1e-3)
    if ref["converged"]:
        assert ref["rel_mse_estimate"] <= ref["threshold"] and 16 <= ref["spp"] <= max_spp
        # the floor the evaluation estimates from the item's halves agrees with the reference's own
        assert noise_floor(item).value == pytest.approx(ref["rel_mse_estimate"], rel=0.6)
    else:
        assert ref["spp"] == max_spp and ref["rel_mse_estimate"] > ref["threshold"]
    assert fraction == 1e-4 or ref["converged"]
    assert np.isfinite(item.reference).all() and item.reference.shape == (16, 16, 3)
