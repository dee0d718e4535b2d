"""Training batches through a torch ``DataLoader``: worker processes read patch chunks and augment
every patch again as it is loaded (as OIDN's training does), in a fixed order.

Batch ``b`` of a run is a pure function of (patch store, batch size, seed, b): the index plan is
``dataset.batch_plan``'s and the load-time augmentation of patch j of batch b draws from
``seeds.keyed(seed, b, j)``, so a run with 0 or 4 workers, or resumed at any step, sees the same
batches. With ``workers`` > 0, worker w produces batches w, w + workers, ...; the DataLoader
returns them round-robin, i.e. in order.
"""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch.utils.data

from pipeline.core import seeds
from pipeline.patches.augment import apply_augmentation, sample_augmentation
from pipeline.patches.dataset import PatchChunks, batch_plan
from pipeline.patches.extract import CHUNK


def _augmented(batch: dict[str, np.ndarray], seed: int, number: int) -> dict[str, np.ndarray]:
    """Each patch of ``batch`` (name -> (B, P, P, C)) under its own random dihedral transform and
    colour / normal channel permutation."""
    patches = [apply_augmentation({k: v[j] for k, v in batch.items()},
                                  sample_augmentation(seeds.keyed(seed, number, j), rotate=True))
               for j in range(len(batch[next(iter(batch))]))]
    return {k: np.stack([p[k] for p in patches]) for k in batch}


class BatchStream(torch.utils.data.IterableDataset):
    """Endless batches name -> (batch_size, P, P, C) float32 from batch ``start`` on; a worker of
    ``n`` yields only the batches whose number is its id modulo ``n``."""

    def __init__(self, chunks: PatchChunks, batch_size: int, seed: int, start: int = 0, augment: bool = True,
                 pool_chunks: int = 16):
        if len(chunks) == 0:
            raise ValueError(f"patch store {chunks.path} is empty")
        self.chunks, self.batch_size, self.seed, self.start = chunks, batch_size, seed, start
        self.augment, self.pool_chunks = augment, pool_chunks

    def __iter__(self) -> Iterator[dict[str, np.ndarray]]:
        info = torch.utils.data.get_worker_info()
        me, n = (info.id, info.num_workers) if info is not None else (0, 1)
        sizes = [min(CHUNK, self.chunks.count - i * CHUNK) for i in range(len(self.chunks))]
        number = 0
        for pool in batch_plan(sizes, self.batch_size, self.seed, self.pool_chunks):
            mine = [(number + k, b) for k, b in enumerate(pool) if number + k >= self.start and (number + k) % n == me]
            number += len(pool)
            if not mine:
                continue
            cache: dict[int, dict[str, np.ndarray]] = {}
            for b, indices in mine:
                for c in {int(i) // CHUNK for i in indices} - set(cache):
                    cache[c] = self.chunks[c]
                batch = {k: np.stack([cache[int(i) // CHUNK][k][int(i) % CHUNK] for i in indices])
                         for k in self.chunks.names}
                yield _augmented(batch, self.seed, b) if self.augment else batch


def _as_is(batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return batch


def batch_loader(chunks: PatchChunks, batch_size: int, seed: int, start: int = 0, augment: bool = True,
                 workers: int = 0) -> Iterator[dict[str, np.ndarray]]:
    """The batches of ``BatchStream`` (numpy), through a DataLoader of ``workers`` processes
    (spawned: zarr's threads make forking unsafe) when ``workers`` > 0."""
    stream = BatchStream(chunks, batch_size, seed, start, augment)
    if workers == 0:
        return iter(stream)
    return iter(torch.utils.data.DataLoader(stream, batch_size=None, num_workers=workers, collate_fn=_as_is,
                                            multiprocessing_context="spawn", prefetch_factor=4))
