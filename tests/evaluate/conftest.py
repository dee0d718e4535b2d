"""Evaluation test data: synthetic test items, tiny trained checkpoints, and one report of the
whole stage on the real rendered ``tiny_store``."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.evaluate.methods import noisy
from pipeline.store.item import FEATURE_CHANNELS, Item
from schemas.run import PatchConfig, TrainingConfig

#: Tiny and fast: a few seconds of training on 2 CPU cores.
TINY_TRAINING = TrainingConfig(kernel_size=3, blocks=1, channels=8, steps=20, batch_size=4, device="cpu", seed=0)


#: The noisy input, as the registry builds it.
NOISY = noisy("noisy")
#: Total spp the synthetic items' references claim (their noise floor scales with it).
REFERENCE_SPP = 1024


def synthetic_item(index: int, scene: str, ladder: list[int], size: int = 24, seed: int = 0,
                   split: str = "test") -> Item:
    """A ``split`` item of ``scene`` whose colour halves are the reference plus noise of std
    1/sqrt(spp), recording a ``REFERENCE_SPP`` path-traced reference."""
    rng = np.random.default_rng(seed + index)
    yy, xx = np.mgrid[0:size, 0:size] / size
    reference = np.stack([xx, yy, 0.5 * (xx + yy)], axis=-1).astype(np.float32) * 1.5
    halves = {}
    for half in ("A", "B"):
        bufs = {}
        for feature, c in FEATURE_CHANNELS.items():
            base = reference[..., :c] if feature == "color" else rng.random((size, size, c))
            noise = np.stack([rng.normal(0, 1 / np.sqrt(s), (size, size, c)) for s in ladder])
            bufs[feature] = (base + noise).astype(np.float32)
            bufs[feature + "_var"] = np.stack([np.full((size, size, c), 1 / s) for s in ladder]).astype(np.float32)
        halves[half] = bufs
    return Item(index, ladder, halves, reference, {"split": split, "scene": scene,
                                                   "reference": {"kind": "path_traced", "spp": REFERENCE_SPP}})


@pytest.fixture
def items() -> list[Item]:
    return [synthetic_item(0, "box", [1, 2, 4]), synthetic_item(1, "box", [1, 2, 4]),
            synthetic_item(2, "spheres", [1, 2, 4])]


@pytest.fixture(scope="package", autouse=True)
def one_torch_thread():
    """One torch thread: as fast for these tiny networks and immune to oversubscription of the 2
    shared cores. Restored afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="package")
def synthetic_patches(tmp_path_factory) -> str:
    """Patch store from three synthetic 32 x 32 training items."""
    from pipeline.patches.extract import extract_patches
    from pipeline.store.synthetic import synthetic_item as scene_item

    path = str(tmp_path_factory.mktemp("eval-patches") / "patches.zarr")
    extract_patches([scene_item(i, ladder=[1, 2, 4]) for i in range(3)], PatchConfig(size=16, per_item=8), path)
    return path


@pytest.fixture(scope="package")
def tiny_store_patches(tiny_store, tmp_path_factory) -> str:
    """Patch store of the tiny rendered store's training items."""
    from pipeline.patches.extract import extract_patches
    from pipeline.store import DatasetStore

    store = DatasetStore(tiny_store)
    path = str(tmp_path_factory.mktemp("tiny-patches") / "patches.zarr")
    extract_patches([store.read_item(i) for i in store.complete_items("train")], PatchConfig(size=16, per_item=4), path)
    return path


@pytest.fixture(scope="package")
def store_report(tiny_store, tiny_store_patches, tmp_path_factory) -> tuple[str, str]:
    """(html, json) of the evaluation (``pipeline.flows.compose.evaluate_run``, its steps in this
    process) on the tiny store: the run's model, every method (NFOR included), the held-out
    scene, the stability suite and a two-model size sweep; timed at 64 x 64."""
    from pipeline.flows.compose import evaluate_run
    from pipeline.train.loop import train
    from schemas.run import EvaluationConfig, ModelSweepConfig

    out = tmp_path_factory.mktemp("store-report")
    model = train(tiny_store_patches, TINY_TRAINING, str(out / "model"))
    cfg = EvaluationConfig(methods=["*"], timing_size=64, model_sweep=ModelSweepConfig(
        enabled=True, blocks=[1], channels=[4, 8], kernel_sizes=[3], steps=10))
    return evaluate_run(tiny_store, model, cfg, str(out / "report"), TINY_TRAINING, tiny_store_patches)
