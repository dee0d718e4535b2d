"""The reference of one dataset item, as ``RenderSettings.reference`` asks for it."""
from __future__ import annotations

import numpy as np

from pipeline.references.judged import judged_reference
from pipeline.references.nfor_style import nfor_reference
from pipeline.references.probe import probe_item
from pipeline.references.result import ItemReference
from pipeline.render.ladder import fits_one_launch, render_reference
from schemas.perturbation import Perturbation
from schemas.render import RenderSettings
from schemas.spec import PerturbationSpace


def inline_reference_spp(render: RenderSettings, split: str) -> int:
    """spp of the item's reference when the ladder launch should trace it too (a fixed-spp
    path-traced reference that fits that one launch: its own launch would cost a kernel trace
    and launch more), else 0."""
    settings = render.reference
    if (split == "train" and settings.kind == "nfor") or settings.rel_mse_threshold is not None or \
            settings.judged_fraction(split) is not None:
        return 0
    fits = fits_one_launch(render.width, render.height, list(render.spp_ladder), render.reference_spp)
    return render.reference_spp if fits else 0


def render_item_reference(scene, space: PerturbationSpace, render: RenderSettings, perturbation: Perturbation,
                          split: str, seed: int, inline: tuple[np.ndarray, int] | None = None,
                          top_halves: tuple[np.ndarray, np.ndarray] | None = None) -> ItemReference:
    """The reference of the item of ``perturbation``. ``scene``: its full-resolution scene,
    ``perturbation`` applied; ``seed``: the item's reference seed. Call with
    ``pipeline.render.scene.RENDER_LOCK`` held.
    ``inline``: (image (H, W, 3) float32, non-finite count) of the reference the ladder launch
    traced at ``inline_reference_spp`` spp (then only recorded here: ``seed`` is unused).

    Training items with ``render.reference.kind == 'nfor'``: ``nfor_reference`` with halves of
    ``nfor_spp_factor`` x the top rung.
    Validation and test items with ``input_fraction`` set: ``judged_reference`` to their
    ``judged_fraction`` against ``top_halves``, the item's top-rung colour halves ((H, W, 3) each).
    Otherwise path traced at ``render.reference_spp``, or, with ``rel_mse_threshold`` set, at the
    spp that low-resolution probes find for it (``probe_item``)."""
    settings = render.reference
    if split == "train" and settings.kind == "nfor":
        return nfor_reference(scene, settings.nfor_half_spp(render.spp_ladder), seed)
    fraction = settings.judged_fraction(split)
    if fraction is not None:
        if top_halves is None:
            raise ValueError("reference.input_fraction needs the item's top-rung halves (top_halves)")
        top = render.spp_ladder[-1]
        cap = settings.judged_max_spp(split)
        return judged_reference(scene, top_halves, fraction, cap, max(2, min(4 * top, cap) // 2 * 2), seed)
    attrs: dict = {"kind": "path_traced", "spp": render.reference_spp}
    if inline is not None:
        return ItemReference(inline[0], {**attrs, "seed": "ladder"}, inline[1], 0.0)
    probe_s = 0.0
    if settings.rel_mse_threshold is not None:
        plan = probe_item(space, render, perturbation, split, settings.rel_mse_threshold, settings.max_spp,
                          settings.probe_resolution)
        attrs = {"kind": "path_traced", "spp": plan.spp, "rel_mse_estimate": round(plan.rel_mse, 6),
                 "converged": plan.converged, "threshold": settings.rel_mse_threshold,
                 "probe_resolution": settings.probe_resolution}
        probe_s = plan.probe_seconds
    image, nonfinite, seconds = render_reference(scene, attrs["spp"], seed)
    return ItemReference(image, attrs, nonfinite, seconds + probe_s)
