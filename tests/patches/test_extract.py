import os

import numpy as np
import pytest
import zarr

from pipeline.patches.extract import extract_patches, image_channels, whole_exposure
from pipeline.patches.importance import importance_map, window_means
from schemas.run import PatchConfig

CFG = PatchConfig(size=16, per_item=5, seed=3)


def _read(path: str) -> dict[str, np.ndarray]:
    group = zarr.open_group(path, mode="r")
    return {name: group[name][:] for name in group.array_keys()}


def _by_item(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    order = np.argsort(arrays["item"], kind="stable")
    return {k: v[order] for k, v in arrays.items()}


def test_layout_and_attrs(patch_items, tmp_path):
    out = str(tmp_path / "patches.zarr")
    stats = extract_patches(patch_items, CFG, out)
    n = 3 * 3 * CFG.per_item  # three train items, total spp 2, 4, 8
    assert stats["count"] == n and stats["items"] == [0, 1, 2] and stats["skipped_items"] == [3]
    assert stats["spps"] == [2, 4, 8] and stats["augment"]["count"] == n and stats["nonfinite"] == 0
    group = zarr.open_group(out, mode="r")
    assert group.attrs["count"] == n and group.attrs["config"] == CFG.model_dump()
    for name, c in image_channels().items():
        arr = group[name]
        assert arr.shape == (n, 16, 16, c) and arr.chunks == (16, 16, 16, c) and arr.dtype == np.float32
    assert group["spp"].dtype == np.int32 and group["item"].dtype == np.int32
    assert sorted(np.unique(group["spp"][:])) == [2, 4, 8]
    assert not [p for p in os.listdir(tmp_path) if p != "patches.zarr"]
    uniform = int(CFG.uniform_fraction * CFG.per_item + 0.5) * 9
    sampling = stats["sampling"]
    assert sampling["uniform"]["count"] == uniform and sampling["importance"]["count"] == n - uniform
    assert sampling["darts"]["accepted"] == n - uniform and group.attrs["sampling"] == sampling
    by_importance, importance = group["by_importance"][:], group["importance"][:]
    assert by_importance.dtype == bool and by_importance.sum() == n - uniform
    assert np.mean(importance[by_importance]) == pytest.approx(sampling["importance"]["mean_importance"], rel=1e-5)


def test_each_patch_carries_its_whole_image_exposure(patch_items, tmp_path):
    """An OIDN network is scaled by the autoexposure of the whole image it denoises; each patch
    carries that of its item's whole noisy colour at its spp, not the patch's own."""
    out = str(tmp_path / "patches.zarr")
    extract_patches(patch_items, CFG, out)
    arrays = _read(out)
    by_index = {it.index: it for it in patch_items}
    own = []
    for k in range(len(arrays["item"])):
        item, spp = by_index[int(arrays["item"][k])], int(arrays["spp"][k])
        assert arrays["exposure"][k] == pytest.approx(float(whole_exposure(item.buffers(spp)["color"])), rel=1e-6)
        own.append(float(whole_exposure(arrays["color"][k])))
    assert arrays["exposure"].dtype == np.float32 and len(set(arrays["exposure"].tolist())) == 9  # 3 items x 3 spp
    assert np.max(np.abs(np.log(np.array(own) / arrays["exposure"]))) > 0.1  # a patch's own differs


def test_importance_sampling_keeps_more_important_patches(patch_items, tmp_path):
    cfg = PatchConfig(size=8, per_item=40, seed=0, uniform_fraction=0.25, spacing=0.0)
    stats = extract_patches(patch_items, cfg, str(tmp_path / "p.zarr"))["sampling"]
    # without a distance limit, origins are drawn in proportion to r = score / mean score, so their
    # mean r is E[r^2] over each image's positions; uniform origins average E[r] = 1
    maps = [window_means(importance_map(it.buffers(spp)), 8) for it in patch_items[:3] for spp in it.total_spps]
    expected = np.mean([np.mean((m / m.mean()) ** 2) for m in maps])
    assert expected > 1.02
    assert stats["importance"]["mean_importance"] == pytest.approx(expected, abs=0.05)
    assert stats["uniform"]["mean_importance"] == pytest.approx(1.0, abs=0.15)
    few = cfg.model_copy(update={"per_item": 4, "uniform_fraction": 1.0})
    only_uniform = extract_patches(patch_items, few, str(tmp_path / "u.zarr"))["sampling"]
    assert only_uniform["importance"]["count"] == 0 and only_uniform["darts"]["darts"] == 0
    rotated = extract_patches(patch_items, few.model_copy(update={"rotate": True}), str(tmp_path / "r.zarr"))
    assert rotated["augment"]["rotated"] > 0


def test_patches_are_augmented_crops_of_their_item(patch_items, tmp_path):
    extract_patches(patch_items, CFG, str(tmp_path / "p.zarr"))
    arrays = _read(str(tmp_path / "p.zarr"))
    items = {it.index: it for it in patch_items}
    for k in range(len(arrays["item"])):
        item = items[int(arrays["item"][k])]
        y, x = arrays["origin"][k]
        buffers = item.buffers(int(arrays["spp"][k]))
        crop = {"reference": item.reference, "color": buffers["color"], "depth": buffers["depth"]}
        for name, img in crop.items():
            window = img[y:y + 16, x:x + 16]
            # channel permutation and mirroring keep the multiset of values
            assert np.array_equal(np.sort(arrays[name][k], axis=None), np.sort(window, axis=None)), name


def test_deterministic_and_order_independent(patch_items, tmp_path):
    a = _read(extract_patches(patch_items, CFG, str(tmp_path / "a.zarr"))["path"])
    b = _read(extract_patches(patch_items, CFG, str(tmp_path / "b.zarr"))["path"])
    c = _read(extract_patches(list(reversed(patch_items)), CFG, str(tmp_path / "c.zarr"))["path"])
    d = _read(extract_patches(patch_items[:1], CFG, str(tmp_path / "d.zarr"))["path"])
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(a["item"], c["item"])
    a, c = _by_item(a), _by_item(c)
    assert all(np.array_equal(a[k], c[k]) for k in a)
    first = a["item"] == patch_items[0].index
    assert all(np.array_equal(a[k][first], d[k]) for k in a)
    reseeded = CFG.model_copy(update={"seed": 4})
    other_seed = _read(extract_patches(patch_items, reseeded, str(tmp_path / "e.zarr"))["path"])
    assert not np.array_equal(a["origin"], _by_item(other_seed)["origin"])


def test_failure_leaves_previous_store_and_no_temporaries(patch_items, tmp_path):
    out = str(tmp_path / "patches.zarr")
    extract_patches(patch_items[:1], CFG, out)
    before = _read(out)

    def broken():
        yield patch_items[1]
        raise RuntimeError("render store went away")

    with pytest.raises(RuntimeError):
        extract_patches(broken(), CFG, out)
    after = _read(out)
    assert all(np.array_equal(before[k], after[k]) for k in before)
    assert os.listdir(tmp_path) == ["patches.zarr"]
    extract_patches(patch_items, CFG, out)
    assert zarr.open_group(out, mode="r").attrs["items"] == [0, 1, 2]
    assert os.listdir(tmp_path) == ["patches.zarr"]


def test_rejects_oversized_patches_and_empty_inputs(patch_items, tmp_path):
    with pytest.raises(ValueError, match="exceeds"):
        extract_patches(patch_items, PatchConfig(size=32, per_item=1), str(tmp_path / "x.zarr"))
    with pytest.raises(ValueError, match="no training items"):
        extract_patches(patch_items[3:], CFG, str(tmp_path / "y.zarr"))
    assert os.listdir(tmp_path) == []


def test_a_store_s_patches_are_kept_when_nothing_changed(tiny_store, tmp_path):
    from pipeline.patches.extract import extract_store
    from pipeline.store import DatasetStore

    store = DatasetStore(tiny_store)
    cfg = PatchConfig(size=8, per_item=2)
    seen = []
    first = extract_store(store, cfg, str(tmp_path / "p.zarr"), on_item=lambda done, total: seen.append((done, total)))
    assert "reused" not in first and seen[-1] == (3, 3) and first["source"]["items"] == [0, 1, 2]
    again = extract_store(store, cfg, str(tmp_path / "p.zarr"))
    assert again["reused"] and again["count"] == first["count"]
    other = extract_store(store, cfg.model_copy(update={"per_item": 3}), str(tmp_path / "p.zarr"))
    assert "reused" not in other and other["count"] > first["count"]


def _damage(item: str, kind: str) -> None:
    """Damage the item group at ``item`` as a hard user would."""
    import json
    import shutil

    meta = os.path.join(item, "zarr.json")
    doc = json.loads(open(meta).read())
    if kind == "attributes":
        doc["attributes"] = {}
    elif kind == "checksums":
        del doc["attributes"]["checksums"]
    elif kind == "zarr.json":
        os.remove(meta)
        return
    else:
        shutil.rmtree(os.path.join(item, "A"))
        return
    open(meta, "w").write(json.dumps(doc))


@pytest.mark.parametrize("kind", ["attributes", "checksums", "zarr.json", "array"])
def test_a_damaged_training_item_stops_extraction_naming_it(tiny_store, tmp_path, kind):
    import shutil

    from pipeline.patches.extract import extract_store
    from pipeline.store import DatasetStore, StoreError

    copy = str(tmp_path / "d.zarr")
    shutil.copytree(tiny_store, copy)
    _damage(os.path.join(copy, "items", "000001"), kind)
    with pytest.raises(StoreError, match=r"item 1\b.*re-run of the dataset") as caught:
        extract_store(DatasetStore(copy), PatchConfig(size=8, per_item=2), str(tmp_path / "p.zarr"))
    assert "\n" not in str(caught.value)
    assert not os.path.exists(tmp_path / "p.zarr") and os.listdir(tmp_path) == ["d.zarr"]
