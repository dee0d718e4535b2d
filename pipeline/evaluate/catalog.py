"""Every method the evaluation can run, by family, and the selection by name patterns.

Families: ``input`` and ``baseline`` (every ``Method`` instance defined in
``pipeline.evaluate.methods``: the noisy input and the classical filters, plus its
``nfor_method()``), ``oidn`` (``pipeline.evaluate.oidn``) and ``model`` (the configured
checkpoints). Adding a method is one adapter returning ``Method`` objects plus one line in
``available``. Selection patterns are globs applied in order; a leading '!' removes matches.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from pipeline.evaluate import methods as method_module
from pipeline.evaluate.methods import NOISY, Method, nfor_method
from pipeline.evaluate.models import device_name, kernel_split
from pipeline.evaluate.names import NFOR, select_names
from pipeline.evaluate.oidn import DEVICE as OIDN_DEVICE
from pipeline.evaluate.oidn import oidn_methods
from pipeline.evaluate.run import Split
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.cost import model_cost
from pipeline.train.device import resolve_device
from schemas.io import repo_path
from schemas.report import MethodInfo, TrainingSummary
from schemas.run import ModelSpec


@dataclass(frozen=True)
class Entry:
    """A method with what the report says about it; ``split`` for kernel predictors."""

    method: Method
    info: MethodInfo
    split: Split | None = None


def baseline_entries(device: str = "cpu") -> list[Entry]:
    """The noisy input, every other ``Method`` defined in ``pipeline.evaluate.methods``, and NFOR
    on ``device`` ('auto': CUDA when available)."""
    found = [v for v in vars(method_module).values() if isinstance(v, Method) and v is not NOISY]
    nfor_device = None if device == "auto" else device
    entries = [Entry(m, MethodInfo(name=m.name, family="input" if m is NOISY else "baseline", device="cpu"))
               for m in [NOISY, *found]]
    return entries + [Entry(nfor_method(device=nfor_device),
                            MethodInfo(name=NFOR, family="baseline", device=device_name(resolve_device(device))))]


def oidn_entries(threads: int = 0) -> list[Entry]:
    device = OIDN_DEVICE + (f", {threads} threads" if threads else "")
    return [Entry(m, MethodInfo(name=m.name, family="oidn", device=device)) for m in oidn_methods(threads)]


def model_entry(spec: ModelSpec, device: str = "cpu") -> Entry:
    """The checkpoint at ``spec.path`` on ``device``, with its size and compute."""
    denoiser = load_denoiser(str(repo_path(spec.path)), device)
    cost = model_cost(denoiser.cfg)
    extra = denoiser.extra
    training = TrainingSummary(steps_planned=extra.get("steps_planned"), steps_done=extra.get("steps"),
                               stopped_by=extra.get("stopped_by"), feature_set=denoiser.cfg.feature_set,
                               init_from=(extra.get("init_from") or {}).get("path"))
    info = MethodInfo(name=spec.name, family="model", device=device_name(denoiser.device), source=spec.path,
                      params=cost.params, flops_per_mpx=cost.flops_per_mpx, training=training)
    return Entry(Method(spec.name, denoiser.denoise), info, partial(kernel_split, denoiser))


def available(models: list[ModelSpec], device: str = "cpu", oidn_threads: int = 0) -> list[Entry]:
    """Every method, in report order: input, baselines, OIDN (on ``oidn_threads`` CPU threads, 0:
    OIDN's choice), models (models and NFOR on ``device``)."""
    return [*baseline_entries(device), *oidn_entries(oidn_threads), *(model_entry(s, device) for s in models)]


def select(entries: list[Entry], patterns: list[str]) -> list[Entry]:
    """The entries ``select_names`` picks by their method names."""
    chosen = set(select_names([e.method.name for e in entries], patterns))
    return [e for e in entries if e.method.name in chosen]
