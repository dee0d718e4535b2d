"""Patch loader throughput vs what a training step of the default model consumes.

Delivered: chunk-aligned seeded batches (``iterate_batches``) turned into sanitised tensors, as the
training loop takes them. Consumed: forward, backward and Adam step of the default
``TrainingConfig`` model on batches of its default size. The patch store is extracted with the
default ``PatchConfig`` from the training items of runs/quickstart/dataset.zarr when present,
else from synthetic 64 x 64 items.

    .venv/bin/python benchmarks/loader.py [--quick]
Last stdout line: {"ratio", "delivered_patches_s", "consumed_patches_s", ...}; target ratio >= 3.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
QUICKSTART_STORE = REPO / "runs" / "quickstart" / "dataset.zarr"


def _items() -> tuple[list, str]:
    from pipeline.store import DatasetStore

    if QUICKSTART_STORE.exists():
        store = DatasetStore(str(QUICKSTART_STORE))
        return [store.read_item(i) for i in store.complete_items("train")], str(QUICKSTART_STORE)
    from pipeline.store.synthetic import synthetic_item

    return [synthetic_item(i, height=64, width=64, ladder=[1, 2, 4, 8]) for i in range(6)], "synthetic"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer batches and steps")
    args = ap.parse_args()

    import torch

    from pipeline.patches.dataset import PatchChunks, iterate_batches
    from pipeline.patches.extract import extract_patches
    from pipeline.train.loop import fit_normalizers
    from pipeline.train.loss import LOSSES
    from pipeline.train.model import DenoisingNet
    from pipeline.train.preprocess import INPUT_BUFFERS, sanitize, to_tensors
    from schemas.run import PatchConfig, TrainingConfig

    cfg, patch_cfg = TrainingConfig(device="cpu"), PatchConfig()
    rounds, per_round = (3, 4) if args.quick else (5, 8)
    items, source = _items()
    with tempfile.TemporaryDirectory() as tmp:
        store = extract_patches(items, patch_cfg, f"{tmp}/patches.zarr")["path"]
        chunks = PatchChunks(store, (*INPUT_BUFFERS, "reference"))
        batches = iterate_batches(chunks, cfg.batch_size, cfg.seed)
        torch.manual_seed(0)
        model = DenoisingNet(cfg)
        fit_normalizers(model, chunks, cfg.normalization, torch.device("cpu"))
        optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)

        def deliver() -> dict:
            return to_tensors(sanitize(next(batches))[0], chunks.names)

        def step(batch: dict) -> None:
            loss = LOSSES[cfg.loss](model(batch), batch["reference"])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()

        batch = deliver()
        step(batch)  # warm-up
        deliver_s, step_s = [], []
        for _ in range(rounds):  # alternate, so both see the same machine load
            t = time.perf_counter()
            for _ in range(16 * per_round):  # several pools: chunk reads included
                deliver()
            deliver_s.append((time.perf_counter() - t) / (16 * per_round))
            t = time.perf_counter()
            for _ in range(per_round):
                step(batch)
            step_s.append((time.perf_counter() - t) / per_round)
    delivered = cfg.batch_size / statistics.median(deliver_s)
    consumed = cfg.batch_size / statistics.median(step_s)
    print(f"patch store from {source}: {chunks.count} patches of {patch_cfg.size}^2, batch {cfg.batch_size}, "
          f"torch threads {torch.get_num_threads()}", file=sys.stderr)
    print(f"delivered {delivered:9.1f} patches/s", file=sys.stderr)
    print(f"consumed  {consumed:9.1f} patches/s (default model training step)", file=sys.stderr)
    print(json.dumps({"ratio": round(delivered / consumed, 2), "delivered_patches_s": round(delivered, 1),
                      "consumed_patches_s": round(consumed, 1), "batch_size": cfg.batch_size,
                      "patch_size": patch_cfg.size, "patches": chunks.count, "source": source,
                      "torch_threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
