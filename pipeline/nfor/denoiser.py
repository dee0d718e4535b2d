"""NFOR (Bitterli et al. 2016) end to end: half buffers in, denoised colour out."""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from pipeline.nfor.buffers import to_pair
from pipeline.nfor.params import NforParams
from pipeline.nfor.prefilter import prefilter_features
from pipeline.nfor.second_pass import second_pass
from pipeline.nfor.selection import bandwidth_candidates, blend, mse_estimate, selection_map
from pipeline.nfor.solve import SolveStats
from pipeline.nfor.tiles import balanced_tile
from pipeline.nfor.workers import tile_workers


@dataclass
class NforResult:
    """``color``: (H, W, 3) float32 linear HDR, the final estimate; ``color_a``/``color_b``: the
    first pass's filtered halves (H, W, 3). ``stats``: ``solver`` counts (``windows``,
    ``constant_columns``, ``fallbacks``), ``nonfinite_inputs`` (NaN/Inf input values zeroed),
    ``selection_mean`` (mean weight of the second
    bandwidth), ``depth_scale`` (scene units mapped to 1), ``seconds`` per step, ``device``."""

    color: np.ndarray
    color_a: np.ndarray
    color_b: np.ndarray
    stats: dict = field(default_factory=dict)


def _image(x: torch.Tensor) -> np.ndarray:
    """(C, H, W) tensor -> (H, W, C) float32 array."""
    return x.permute(1, 2, 0).cpu().numpy().astype(np.float32)


def _device(device: str | torch.device | None) -> torch.device:
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def nfor(half_a: dict[str, np.ndarray], half_b: dict[str, np.ndarray], params: NforParams | None = None,
         device: str | torch.device | None = None) -> NforResult:
    """Denoise from two independent half buffers (``Item.half`` dicts: name -> (H, W, C) float32,
    colour, albedo, normal, depth, visibility and each ``_var``, the variance of that half's
    pixel mean). ``device``: torch device (default CUDA when available, else CPU). On the CPU the
    image's blocks go to ``torch.get_num_threads()`` worker threads, each running torch with one
    thread (``workers.tile_workers``: torch's thread count is 1 while this runs, then restored);
    the tile shrinks until there are at least as many blocks as threads (``tiles.balanced_tile``;
    the result does not depend on it)."""
    params = params or NforParams()
    dev = _device(device)
    threads = torch.get_num_threads() if dev.type == "cpu" else 1
    height, width = half_a["color"].shape[:2]
    params = replace(params, tile=balanced_tile(height, width, params.tile, threads))
    seconds: dict[str, float] = {}
    solver = SolveStats()
    clock = time.perf_counter()

    def lap(step: str) -> None:
        nonlocal clock
        if dev.type == "cuda":
            torch.cuda.synchronize(dev)
        now = time.perf_counter()
        seconds[step] = round(now - clock, 4)
        clock = now

    with torch.no_grad(), tile_workers(threads):
        pair = to_pair(half_a, half_b, dev)
        features = prefilter_features(pair, params)
        lap("prefilter")
        candidates, s = bandwidth_candidates(pair, features, params)
        solver += s
        lap("regression")
        selection = selection_map([mse_estimate(pair, c) for c in candidates], pair, params)
        first = blend(candidates, selection)
        lap("selection")
        final, s = second_pass(first, features, params)
        solver += s
        lap("second_pass")
    stats = {"solver": vars(solver), "selection_mean": float(selection.mean()), "depth_scale": pair.depth_scale,
             "nonfinite_inputs": pair.nonfinite,
             "seconds": seconds, "device": str(dev)}
    return NforResult(_image(final[0]), _image(first[0]), _image(first[1]), stats)
