"""Reference planning from low-resolution probes: per item, the spp an adaptive reference needs,
its estimated relMSE and its estimated cost, before anything is rendered at full size.

Probes render the item's perturbed scene at ``probe_resolution`` pixels wide (same aspect, same
max depth); per-pixel relMSE at a given spp is taken to carry over to the full resolution.
Costs are camera samples at full resolution, and seconds at the probes' own throughput (small
launches carry a fixed overhead, so this errs high)."""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from pipeline.core.seeds import keyed_seed
from pipeline.nfor import nfor
from pipeline.perturb import render_seeds
from pipeline.references.adaptive import adaptive_spp, estimate_rel_mse
from pipeline.render.ladder import render_ladder
from pipeline.render.pruning import sample_valid_perturbation
from pipeline.render.scene import RENDER_LOCK, render_scene
from pipeline.scenes import apply_perturbation
from schemas.perturbation import Perturbation
from schemas.render import RenderSettings
from schemas.spec import PerturbationSpace

PROBE_STREAM = 2  # render_seeds index of the probes: 0 and 1 are the item's ladder and reference


@dataclass
class ReferencePlan:
    """One item's reference plan. ``kind``: 'path_traced' or 'nfor'; ``spp``: total spp;
    ``rel_mse``: estimated relMSE of the path-traced estimate at ``spp`` (for 'nfor', of NFOR's
    input: the output's is lower); ``converged``: below the threshold (always True for 'nfor');
    ``samples``: camera samples at full resolution; ``seconds``: estimated render (+ NFOR) time
    at full resolution; ``ladder_seconds``: estimated time of the item's ladder (both halves);
    ``probe_seconds``: what planning it took."""

    item: int
    split: str
    kind: str
    spp: int
    rel_mse: float
    converged: bool
    samples: int
    seconds: float
    ladder_seconds: float
    probe_seconds: float

    @property
    def reference_share(self) -> float:
        """Share of the item's estimated render time that its reference takes."""
        total = self.seconds + self.ladder_seconds
        return self.seconds / total if total > 0 else 0.0

    def to_dict(self) -> dict:
        return {**asdict(self), "reference_share": round(self.reference_share, 4)}


def probe_settings(render: RenderSettings, probe_resolution: int) -> RenderSettings:
    """``render`` at ``probe_resolution`` pixels wide, the aspect kept (height >= 8)."""
    height = max(8, round(probe_resolution * render.height / render.width))
    return render.model_copy(update={"width": probe_resolution, "height": height})


class _Probe:
    """Renders of one item's probe scene with fresh seeds, counting samples and seconds."""

    def __init__(self, scene, base_seed: int):
        self.scene, self.base_seed = scene, base_seed
        self.calls, self.samples, self.seconds = 0, 0, 0.0

    def halves(self, half_spp: int) -> tuple[dict, dict]:
        """Both halves (name -> (h, w, C)) of ``half_spp`` samples each, from a new seed."""
        seed = keyed_seed(self.base_seed, self.calls)
        self.calls += 1
        result = render_ladder(self.scene, [half_spp], seed)
        a, b = ({k: v[0] for k, v in result.halves[h].items()} for h in ("A", "B"))
        self.samples += 2 * half_spp * a["color"].shape[0] * a["color"].shape[1]
        self.seconds += result.seconds
        return a, b

    def colour_halves(self, spp: int) -> tuple[np.ndarray, np.ndarray]:
        """``adaptive.RenderHalves``: colour of both halves at ``spp`` total samples."""
        a, b = self.halves(spp // 2)
        return a["color"], b["color"]

    def render_seconds(self, samples: int) -> float:
        """Seconds to trace ``samples`` camera samples at the probes' throughput."""
        return samples * self.seconds / max(self.samples, 1)


def probe_item(space: PerturbationSpace, render: RenderSettings, perturbation: Perturbation, split: str,
               threshold: float, max_spp: int, probe_resolution: int, item: int | None = None) -> ReferencePlan:
    """Plan the reference of the item of ``perturbation`` (``item``: its dataset index, default
    the perturbation's index in its space). Renders: call it with
    ``pipeline.render.scene.RENDER_LOCK`` held. Training items of ``render.reference.kind ==
    'nfor'`` get NFOR's fixed spp (``nfor_spp_factor`` x the top rung's full spp; the NFOR time
    measured on the probe, scaled by
    pixels); every other item the adaptive path-traced spp for ``threshold`` / ``max_spp``,
    doubling from 4x the top rung (with ``reference.input_fraction`` set, ``threshold`` is the split's
    ``judged_fraction`` of the probe's own top-rung relMSE, as ``pipeline.references.judged`` renders it)."""
    t0 = time.perf_counter()
    scene = render_scene(space, probe_settings(render, probe_resolution)).scene
    apply_perturbation(scene, perturbation)
    probe = _Probe(scene, render_seeds(space.seed, perturbation.index, PROBE_STREAM + 1)[PROBE_STREAM])
    top = render.spp_ladder[-1]
    pixels = render.width * render.height
    item = perturbation.index if item is None else item
    if split == "train" and render.reference.kind == "nfor":
        half = render.reference.nfor_half_spp(render.spp_ladder)
        a, b = probe.halves(half)
        t = time.perf_counter()
        nfor(a, b, device="cpu")
        nfor_seconds = (time.perf_counter() - t) * pixels / (a["color"].shape[0] * a["color"].shape[1])
        samples = 2 * half * pixels
        return ReferencePlan(item, split, "nfor", 2 * half, estimate_rel_mse(a["color"], b["color"]), True, samples,
                             probe.render_seconds(samples) + nfor_seconds, probe.render_seconds(2 * top * pixels),
                             time.perf_counter() - t0)
    fraction = render.reference.judged_fraction(split)
    if fraction is not None:  # judged references: the threshold is a fraction of the top rung's error
        threshold = fraction * estimate_rel_mse(*probe.colour_halves(2 * top))
        max_spp = min(max_spp, render.reference.judged_max_spp(split))
    found = adaptive_spp(probe.colour_halves, threshold, max_spp, max(2, min(4 * top, max_spp) // 2 * 2))
    samples = found.spp * pixels
    return ReferencePlan(item, split, "path_traced", found.spp, found.rel_mse, found.converged, samples,
                         probe.render_seconds(samples), probe.render_seconds(2 * top * pixels),
                         time.perf_counter() - t0)


def plan_references(targets: list[tuple[PerturbationSpace, int, int, str]], render: RenderSettings, threshold: float,
                    max_spp: int, probe_resolution: int) -> list[ReferencePlan]:
    """``probe_item`` for every (space, dataset index, index in the space, split) of ``targets``,
    each with its pruned perturbation (as the dataset renders it), one render at a time."""
    plans = []
    for space, item, local, split in targets:
        with RENDER_LOCK:
            scene = render_scene(space, probe_settings(render, probe_resolution)).scene
            perturbation, _ = sample_valid_perturbation(space, local, scene)
            plans.append(probe_item(space, render, perturbation, split, threshold, max_spp, probe_resolution, item))
    return plans
