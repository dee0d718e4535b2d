"""Items get the reference their render settings ask for: NFOR-style for training items,
path traced (fixed or adaptive spp) for validation and test items, recorded in the item's attrs."""
import numpy as np

from pipeline.dataset import build_dataset
from pipeline.store import DatasetStore
from tests.conftest import tiny_config


def _tiny(tmp_path, **reference):
    cfg = tiny_config(tmp_path).dataset
    items = cfg.spaces[0]
    items.train_count, items.validation_count, items.test_count = 1, 1, 0
    cfg.render.spp_ladder = [1, 2, 4]
    cfg.render.reference = cfg.render.reference.model_copy(update=reference)
    return cfg


def test_nfor_style_references_for_training_items_path_traced_for_validation(tmp_path):
    path = build_dataset(str(tmp_path / "nfor.zarr"), _tiny(tmp_path, kind="nfor"))
    store = DatasetStore(path)
    (train,), (val,) = store.complete_items("train"), store.complete_items("validation")
    t, v = store.item_attrs(train)["reference"], store.item_attrs(val)["reference"]
    assert t["kind"] == "nfor" and t["spp"] == 16 and t["half_spp"] == 8  # 2 x the top rung per half
    assert v == {"kind": "path_traced", "spp": 256, "seed": "ladder"}  # traced in the ladder launch
    ref = store.read_item(train).reference
    assert ref.shape == (32, 32, 3) and np.isfinite(ref).all() and ref.mean() > 0


def test_adaptive_references_record_their_spp_and_estimate(tmp_path):
    path = build_dataset(str(tmp_path / "adaptive.zarr"), _tiny(tmp_path, rel_mse_threshold=0.05, max_spp=512))
    store = DatasetStore(path)
    for i in store.complete_items():
        ref = store.item_attrs(i)["reference"]
        assert ref["kind"] == "path_traced" and 16 <= ref["spp"] <= 512
        assert ref["converged"] == (ref["rel_mse_estimate"] <= 0.05)


def test_validation_references_stop_at_their_own_fraction_of_the_input_error(tmp_path):
    cfg = _tiny(tmp_path, input_fraction=0.02, validation_fraction=0.3, max_spp=4096)
    cfg.spaces[0].test_count = 1
    store = DatasetStore(build_dataset(str(tmp_path / "judged.zarr"), cfg))
    (val,), (test,) = store.complete_items("validation"), store.complete_items("test")
    v, t = store.item_attrs(val)["reference"], store.item_attrs(test)["reference"]
    assert v["input_fraction"] == 0.3 and t["input_fraction"] == 0.02
    assert v["spp"] < t["spp"]  # a looser target stops sooner
    capped = _tiny(tmp_path, input_fraction=0.02, validation_max_spp=32, max_spp=4096)
    store = DatasetStore(build_dataset(str(tmp_path / "capped.zarr"), capped))
    assert store.item_attrs(store.complete_items("validation")[0])["reference"]["spp"] == 32
