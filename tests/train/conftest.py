import pytest
import torch

from pipeline.patches.extract import extract_patches
from pipeline.store.synthetic import synthetic_item
from pipeline.train.loop import train
from schemas.run import PatchConfig, TrainingConfig


@pytest.fixture(scope="package", autouse=True)
def one_torch_thread():
    """One thread in this package: as fast as two for these tiny convolutions, and immune to
    OpenMP oversubscription when other processes share the 2 cores. Restored afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="package")
def tiny_cfg() -> TrainingConfig:
    """Small and fast: 100 steps take a few seconds on 2 CPU cores."""
    return TrainingConfig(kernel_size=5, blocks=1, channels=16, steps=100, batch_size=8, learning_rate=3e-3,
                          device="cpu", seed=0)


@pytest.fixture(scope="package")
def synthetic_store(tmp_path_factory) -> str:
    """Patch store of 16 x 16 patches from four 32 x 32 synthetic train items (total spp 2, 4, 8)."""
    items = [synthetic_item(i, height=32, width=32, ladder=[1, 2, 4]) for i in range(4)]
    path = str(tmp_path_factory.mktemp("train") / "patches.zarr")
    extract_patches(items, PatchConfig(size=16, per_item=16, seed=0), path)
    return path


@pytest.fixture(scope="package")
def held_out():
    """Validation items unseen in training, other sizes than the patches."""
    return [synthetic_item(100 + i, height=32, width=40, ladder=[1, 2, 4], split="validation") for i in range(3)]


@pytest.fixture(scope="package")
def trained(synthetic_store, tiny_cfg, tmp_path_factory) -> str:
    """Checkpoint of a 100-step run on the synthetic store."""
    return train(synthetic_store, tiny_cfg, str(tmp_path_factory.mktemp("run")))


@pytest.fixture(scope="package")
def trained_albedo_normal(synthetic_store, tiny_cfg, tmp_path_factory) -> str:
    """Checkpoint of a 40-step colour + albedo + normal run on the synthetic store."""
    cfg = tiny_cfg.model_copy(update={"feature_set": "albedo_normal", "steps": 40})
    return train(synthetic_store, cfg, str(tmp_path_factory.mktemp("run-an")))
