import numpy as np
import pytest

from pipeline.patches.extract import extract_patches
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.loop import train
from schemas.run import PatchConfig, TrainingConfig


@pytest.mark.pipeline_data
def test_patches_training_and_denoising_on_a_rendered_store(tiny_store, tmp_path):
    from pipeline.store import DatasetStore

    store = DatasetStore(tiny_store)
    items = [store.read_item(i) for i in store.complete_items()]
    train_items = [it for it in items if it.split == "train"]
    assert train_items, "the tiny store has no train items"
    height, width = train_items[0].reference.shape[:2]
    cfg = PatchConfig(size=min(16, height, width), per_item=2, seed=0)
    stats = extract_patches(items, cfg, str(tmp_path / "patches.zarr"))
    assert stats["count"] == cfg.per_item * sum(len(it.total_spps) for it in train_items)
    assert stats["items"] == sorted(it.index for it in train_items) and stats["nonfinite"] == 0
    ckpt = train(stats["path"], TrainingConfig(kernel_size=3, blocks=1, channels=8, steps=10, batch_size=4,
                                               device="cpu"), str(tmp_path / "run"))
    denoiser = load_denoiser(ckpt)
    for item in items:
        buffers = item.buffers(item.total_spps[0])
        out = denoiser.denoise(buffers)
        assert out.shape == buffers["color"].shape and out.dtype == np.float32 and np.isfinite(out).all()
