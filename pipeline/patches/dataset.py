"""Reading a patch store in chunk-aligned blocks: one zarr read per array per 16 patches."""
from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np
import torch.utils.data
import zarr

from pipeline.patches.extract import CHUNK, FORMAT, image_channels


class PatchChunks(torch.utils.data.Dataset):
    """Element i is chunk i of the store: name -> (n, P, P, C) float32 images for ``names``
    (default: every buffer and ``reference``), n = 16 except maybe for the last chunk. Arrays open
    lazily, so the dataset can be handed to DataLoader workers (use a spawn/forkserver context)."""

    def __init__(self, path: str, names: Iterable[str] | None = None):
        self.path = path
        self.names = list(image_channels() if names is None else names)
        self._arrays: dict[str, zarr.Array] | None = None
        attrs = zarr.open_group(path, mode="r").attrs
        if attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a patch store (attrs format={attrs.get('format')!r})")
        self.count = int(attrs["count"])

    @property
    def arrays(self) -> dict[str, zarr.Array]:
        if self._arrays is None:
            group = zarr.open_group(self.path, mode="r")
            self._arrays = {name: group[name] for name in self.names}
        return self._arrays

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_arrays": None}

    def __len__(self) -> int:
        return -(-self.count // CHUNK)

    def __getitem__(self, i: int) -> dict[str, np.ndarray]:
        if not 0 <= i < len(self):
            raise IndexError(i)
        block = slice(i * CHUNK, min((i + 1) * CHUNK, self.count))
        return {name: arr[block] for name, arr in self.arrays.items()}


def _concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def iterate_batches(chunks: PatchChunks, batch_size: int, seed: int,
                    pool_chunks: int = 16) -> Iterator[dict[str, np.ndarray]]:
    """Endless random batches name -> (batch_size, P, P, C): each epoch visits the chunks in a new
    random order; patches of ``pool_chunks`` consecutive chunks are pooled, shuffled and cut into
    batches (a remainder carries into the next pool)."""
    if len(chunks) == 0:
        raise ValueError(f"patch store {chunks.path} is empty")
    rng = np.random.default_rng(seed)
    pool_size = max(pool_chunks * CHUNK, batch_size)
    pool: list[dict[str, np.ndarray]] = []
    pooled = 0
    while True:
        for i in rng.permutation(len(chunks)):
            block = chunks[int(i)]
            pool.append(block)
            pooled += len(next(iter(block.values())))
            if pooled < pool_size:
                continue
            merged = _concat(pool)
            order = rng.permutation(pooled)
            full = pooled - pooled % batch_size
            for start in range(0, full, batch_size):
                yield {k: v[order[start:start + batch_size]] for k, v in merged.items()}
            pool = [{k: v[order[full:]] for k, v in merged.items()}]
            pooled -= full
