"""References that can judge: a validation or test item's path-traced reference rendered at the
item's full size in two independent halves, doubling its spp, until its relMSE estimated from
those halves (``adaptive.estimate_rel_mse``) is below ``input_fraction`` x what the item will be
judged on: its own top-rung input's relMSE, estimated the same way from the item's halves. The
reference is the mean of its halves; its estimate, spp and threshold are recorded. A denoiser
reduces the top rung's error by a roughly constant factor per scene (the library: 9x to 35x at
64 spp), so a fraction of 0.1 / 35 keeps the reference's error near 10% of the best method's;
the evaluation checks that per cell and marks the cells that miss it ("at floor")."""
from __future__ import annotations

import numpy as np

from pipeline.core.seeds import keyed_seed
from pipeline.references.adaptive import adaptive_spp, estimate_rel_mse
from pipeline.references.result import ItemReference
from pipeline.render.ladder import render_reference


class _Halves:
    """``adaptive.RenderHalves`` of a full-size scene: both halves from fresh seeds, with the
    non-finite values and seconds they took."""

    def __init__(self, scene, seed: int):
        self.scene, self.seed = scene, seed
        self.calls, self.nonfinite, self.seconds = 0, 0, 0.0

    def __call__(self, spp: int) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for _ in range(2):
            image, bad, seconds = render_reference(self.scene, max(1, spp // 2), keyed_seed(self.seed, self.calls))
            self.calls += 1
            self.nonfinite, self.seconds = self.nonfinite + bad, self.seconds + seconds
            out.append(image)
        return out[0], out[1]


def judged_reference(scene, top_halves: tuple[np.ndarray, np.ndarray], fraction: float, max_spp: int,
                     start_spp: int, seed: int) -> ItemReference:
    """The reference of an item whose top-rung colour halves are ``top_halves`` ((H, W, 3) each):
    path traced in halves from ``start_spp`` total spp, doubling, until its estimated relMSE is
    at most ``fraction`` x the top rung's, or ``max_spp`` (module doc). ``scene``: the item's
    full-size scene, perturbation applied (``RENDER_LOCK`` held); ``seed``: the item's
    reference seed."""
    input_rel_mse = estimate_rel_mse(*top_halves)
    threshold = max(fraction * input_rel_mse, 1e-12)
    render = _Halves(scene, seed)
    found = adaptive_spp(render, threshold, max_spp, start_spp)
    a, b = found.halves
    attrs = {"kind": "path_traced", "spp": found.spp, "rel_mse_estimate": float(f"{found.rel_mse:.4g}"),
             "converged": found.converged, "threshold": float(f"{threshold:.4g}"), "input_fraction": fraction,
             "input_rel_mse": float(f"{input_rel_mse:.4g}"), "estimated_from": "its own halves at full size"}
    return ItemReference((0.5 * (a + b)).astype(np.float32), attrs, render.nonfinite, render.seconds)
