"""NFOR-style references for training items: NFOR of two fresh half buffers (by default each at
2x the top rung: ``ReferenceSettings.nfor_spp_factor``)."""
from __future__ import annotations

import time

import torch

from pipeline.nfor import NforParams, nfor
from pipeline.references.result import ItemReference
from pipeline.render.ladder import render_ladder


def nfor_reference(scene, half_spp: int, seed: int, params: NforParams | None = None,
                   device: str | torch.device | None = None) -> ItemReference:
    """Render halves A and B of ``half_spp`` spp each (``seed``: not the item's ladder seed,
    so the reference's noise is independent of the inputs') and denoise them with NFOR.
    ``scene``: a built scene with the item's perturbation applied. Total spp: 2 x ``half_spp``."""
    rendered = render_ladder(scene, [half_spp], seed)
    a, b = ({k: v[0] for k, v in rendered.halves[h].items()} for h in ("A", "B"))
    t0 = time.perf_counter()
    out = nfor(a, b, params, device)
    attrs = {"kind": "nfor", "spp": 2 * half_spp, "half_spp": half_spp, "solver": out.stats["solver"],
             "selection_mean": round(out.stats["selection_mean"], 4), "device": out.stats["device"]}
    return ItemReference(out.color, attrs, sum(rendered.nonfinite.values()),
                         rendered.seconds + time.perf_counter() - t0)
