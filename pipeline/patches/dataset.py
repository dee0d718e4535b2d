"""Reading a patch store in chunk-aligned blocks (one zarr read per array per 16 patches), as
resumable seeded batches."""
from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np
import torch.utils.data
import zarr

from pipeline.patches.extract import CHUNK, FORMAT, FORMAT_VERSION, image_channels


class PatchChunks(torch.utils.data.Dataset):
    """Element i is chunk i of the store: name -> (n, P, P, C) float32 images for ``names``
    (default: every buffer and ``reference``), n = 16 except maybe for the last chunk; ``attrs`` are
    the store's (extraction stats). Arrays open lazily, so the dataset can be handed to DataLoader
    workers (use a spawn/forkserver context)."""

    def __init__(self, path: str, names: Iterable[str] | None = None):
        self.path = path
        self.names = list(image_channels() if names is None else names)
        self._arrays: dict[str, zarr.Array] | None = None
        self.attrs = dict(zarr.open_group(path, mode="r").attrs)
        if self.attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a patch store (attrs format={self.attrs.get('format')!r})")
        if self.attrs.get("version") != FORMAT_VERSION:
            raise ValueError(f"patch store {path} has format version {self.attrs.get('version')}, this pipeline "
                             f"reads {FORMAT_VERSION}: extract it again (mcdp run CONFIG --until patches)")
        self.count = int(self.attrs["count"])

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


def batch_plan(sizes: list[int], batch_size: int, seed: int, pool_chunks: int = 16) -> Iterator[list[np.ndarray]]:
    """The index plan behind ``iterate_batches``, without reading data: per pool, its batches as
    arrays of global patch indices. ``sizes`` are the chunk lengths (chunk i holds patches
    sum(sizes[:i]) onwards)."""
    rng = np.random.default_rng(seed)
    starts = np.concatenate([[0], np.cumsum(sizes)])
    pool_size = max(pool_chunks * CHUNK, batch_size)
    carry = np.empty(0, dtype=np.int64)
    pool: list[np.ndarray] = []
    pooled = 0
    while True:
        for i in rng.permutation(len(sizes)):
            pool.append(np.arange(starts[i], starts[i + 1]))
            pooled += sizes[i]
            if pooled < pool_size:
                continue
            members = np.concatenate([carry, *pool])
            order = rng.permutation(pooled)
            full = pooled - pooled % batch_size
            yield [members[order[s:s + batch_size]] for s in range(0, full, batch_size)]
            carry, pool, pooled = members[order[full:]], [], pooled - full


def iterate_batches(chunks: PatchChunks, batch_size: int, seed: int, pool_chunks: int = 16,
                    start: int = 0) -> Iterator[dict[str, np.ndarray]]:
    """Endless random batches name -> (batch_size, P, P, C): each epoch visits the chunks in a new
    random order; patches of ``pool_chunks`` consecutive chunks are pooled, shuffled and cut into
    batches (a remainder carries into the next pool). Reads whole chunks only, each once per pool.
    ``start`` skips that many batches without reading them (resuming a run)."""
    if len(chunks) == 0:
        raise ValueError(f"patch store {chunks.path} is empty")
    sizes = [min(CHUNK, chunks.count - i * CHUNK) for i in range(len(chunks))]
    cache: dict[int, dict[str, np.ndarray]] = {}
    for batches in batch_plan(sizes, batch_size, seed, pool_chunks):
        if start >= len(batches):
            start -= len(batches)
            continue
        batches, start = batches[start:], 0
        needed = sorted({int(c) for c in np.concatenate(batches) // CHUNK})
        cache = {c: cache[c] if c in cache else chunks[c] for c in needed}
        merged = {k: np.concatenate([cache[c][k] for c in needed]) for k in chunks.names}
        row = np.empty(chunks.count, dtype=np.int64)  # global patch index -> row of ``merged``
        offset = 0
        for c in needed:
            row[c * CHUNK:c * CHUNK + sizes[c]] = np.arange(offset, offset + sizes[c])
            offset += sizes[c]
        for batch in batches:
            yield {k: v[row[batch]] for k, v in merged.items()}
