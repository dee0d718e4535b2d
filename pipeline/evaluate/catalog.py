"""Every method the evaluation can run, and the selection by name patterns.

The built-in methods are the registry's entries (``pipeline.evaluate.names.BUILTINS``: the noisy
input, the classical baselines and NFOR in ``methods``, OIDN in ``oidn``), each built by its
adapter; models are the configured checkpoints. Adding a method is one registry entry and its
adapter function. Selection patterns are globs applied in order; a leading '!' removes matches.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from pipeline.evaluate.models import device_name, kernel_split
from pipeline.evaluate.names import BUILTINS, Builtin, select_names, stock_mode
from pipeline.oidn.engine import OIDNModel, from_network
from pipeline.score.method import Buffers, Method
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.cost import model_cost
from pipeline.train.oidn_export import network_of
from schemas.io import repo_path
from schemas.report import MethodInfo, TrainingSummary
from schemas.run import ModelSpec


@dataclass(frozen=True)
class Entry:
    """A method with what the report says about it."""

    method: Method
    info: MethodInfo


def builtin_entry(builtin: Builtin, device: str = "cpu", threads: int = 0) -> Entry:
    """``builtin`` made by its adapter, on ``device`` ('auto': CUDA when available) where it
    runs on torch, on ``threads`` CPU threads where it takes a count (0: its own choice)."""
    module, function = builtin.build.split(":")
    make = getattr(importlib.import_module(f"pipeline.evaluate.{module}"), function)
    method = make(builtin.name, device=device, threads=threads, **dict(builtin.params))
    return Entry(method, MethodInfo(name=builtin.name, family=builtin.family, device=method.device))


def model_entry(spec: ModelSpec, device: str = "cpu", threads: int = 0) -> Entry:
    """The checkpoint at ``spec.path`` on ``device``, with its size and compute. A fine-tuned
    OIDN network on the CPU runs inside OIDN itself (its weights handed to OIDN's filter, at
    quality high on ``threads`` threads: how a renderer would run it, and at OIDN's speed)."""
    path = str(repo_path(spec.path))
    denoiser = load_denoiser(path, device)
    cost = model_cost(denoiser.cfg)
    extra = denoiser.extra
    training = TrainingSummary(steps_planned=extra.get("steps_planned"), steps_done=extra.get("steps"),
                               stopped_by=extra.get("stopped_by"), feature_set=denoiser.cfg.feature_set,
                               init_from=(extra.get("init_from") or {}).get("path"))
    device_label = device_name(denoiser.device)
    info = MethodInfo(name=spec.name, family="model", device=device_label, source=spec.path,
                      params=cost.params, flops_per_mpx=cost.flops_per_mpx, training=training,
                      stock=stock_mode(denoiser.cfg.oidn_network) if denoiser.cfg.oidn_network else None)
    if denoiser.cfg.oidn_network and denoiser.device.type == "cpu":
        label = f"cpu (in OIDN{f', {threads} threads' if threads else ''})"
        model = from_network(network_of(denoiser.model), Path(path).name)  # the weights already loaded
        method = Method(spec.name, partial(_in_oidn, model, threads), device=label)
        return Entry(method, info.model_copy(update={"device": label}))
    return Entry(Method(spec.name, denoiser.denoise, split=partial(kernel_split, denoiser), device=device_label), info)


def _in_oidn(model: OIDNModel, threads: int, buffers: Buffers) -> np.ndarray:
    """``model`` run by OIDN at quality high on ``buffers`` (its input slots); (H, W, 3) float32."""
    return model.denoise({slot: buffers[slot] for slot in model.slots}, "high", threads)


def available(models: list[ModelSpec], device: str = "cpu", oidn_threads: int = 0) -> list[Entry]:
    """Every method, in report order: the built-in ones (OIDN on ``oidn_threads`` CPU threads,
    0: OIDN's choice), then the models (models and NFOR on ``device``; OIDN fine-tunes on the CPU
    inside OIDN on ``oidn_threads``)."""
    return [*(builtin_entry(b, device, oidn_threads) for b in BUILTINS),
            *(model_entry(s, device, oidn_threads) for s in models)]


def select(entries: list[Entry], patterns: list[str]) -> list[Entry]:
    """The entries ``select_names`` picks by their method names."""
    chosen = set(select_names([e.method.name for e in entries], patterns))
    return [e for e in entries if e.method.name in chosen]
