"""Training loop: Adam over random patch batches, phases and learning rate from ``schedule``,
until ``total_steps`` or ``time_budget_s`` (or early stopping), resumable.

Writes into OUT_DIR: ``last.pt`` (resumable checkpoint, every ``checkpoint_every`` steps and at
the end), ``best.pt`` (the best validation so far by ``validate.selection_score``, relMSE with
every scene counted alike; only with validation items, checked every ``validate_every`` steps,
at the end and, fine-tuning, at step 0: a fine-tuned model never scores worse on validation than
the model it started from), ``model.pt`` (the run's result, written at the
end: the best validated model, else the last) and the loss curves (``curves``). With
``ema_decay`` the weights validated, kept and written to ``best.pt`` / ``model.pt`` are the moving
average of the trained ones (``last.pt`` holds both). When OUT_DIR
already holds a ``last.pt`` of the same configuration (up to ``time_budget_s`` and ``device``)
and patch store, the run continues from it: seeded CPU runs then follow exactly the loss curve
of an uninterrupted run. A finished run returns at once.
"""
from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator
from time import monotonic

import numpy as np
import torch
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from pipeline.patches.dataset import PatchChunks
from pipeline.patches.loader import batch_loader
from pipeline.train.checkpoint import Denoiser, read_checkpoint, save_checkpoint
from pipeline.train.curves import write_curves
from pipeline.train.device import resolve_device
from pipeline.train.family import Model, build_model, training_arrays
from pipeline.train.loss import training_loss
from pipeline.train.model import DenoisingNet
from pipeline.train.preprocess import sanitize, to_tensors
from pipeline.train.schedule import phase_at
from pipeline.train.state import RunState, restore, training_payload
from pipeline.train.validate import Validation, selection_score, validate, validation_items
from pipeline.train.warm_start import WarmStart, warm_start
from schemas.run import TrainingConfig

#: Normalisation statistics use at most this many chunks (16 patches each), evenly spaced.
STATS_MAX_CHUNKS = 128
CHECKPOINT_NAME, LAST_NAME, BEST_NAME = "model.pt", "last.pt", "best.pt"
#: Config fields that do not change a run's trajectory: a run may resume under other values.
RESUMABLE_CHANGES = {"time_budget_s", "device", "loader_workers"}
log = logging.getLogger(__name__)

#: progress(step, loss) after each optimiser step.
Progress = Callable[[int, float], None]


def fit_normalizers(model: DenoisingNet, chunks: PatchChunks, method: str, device: torch.device) -> None:
    """Fit every scale's normaliser on (up to ``STATS_MAX_CHUNKS`` chunks of) the patch store."""
    picks = np.unique(np.linspace(0, len(chunks) - 1, min(len(chunks), STATS_MAX_CHUNKS)).round().astype(int))

    for scale, net in enumerate(model.nets):
        def batches(scale: int = scale) -> Iterator[torch.Tensor]:
            for i in picks:
                clean, _ = sanitize(chunks[int(i)])
                yield model.scale_features(to_tensors(clean, model.input_buffers, device))[scale]

        net.normalizer.fit(batches, method)


def _data_signature(chunks: PatchChunks) -> dict:
    return {"count": chunks.count, "items": chunks.attrs.get("items"), "patches": chunks.attrs.get("config")}


def _resumable(path: str, cfg: TrainingConfig, data: dict) -> dict | None:
    """The checkpoint at ``path`` if this run can continue from it."""
    if not os.path.exists(path):
        return None
    try:
        ckpt = read_checkpoint(path)
        saved = TrainingConfig.model_validate(ckpt["config"])
    except ValueError as exc:  # CheckpointError, or a config this code no longer validates
        log.warning("not resuming from %s (%s); training afresh", path, exc)
        return None
    same = saved.model_dump(exclude=RESUMABLE_CHANGES) == cfg.model_dump(exclude=RESUMABLE_CHANGES)
    if "training" not in ckpt or not same or ckpt["training"]["state"]["data"] != data:
        log.warning("%s is from another configuration or patch store; training afresh", path)
        return None
    return ckpt


class _Run:
    """One training session: the model, its optimiser, the moving average of its weights (with
    ``ema_decay``: what is validated, kept as ``best.pt`` and shipped) and where it writes."""

    def __init__(self, cfg: TrainingConfig, out_dir: str, model: Model):
        self.cfg, self.model, self.state = cfg, model, RunState()
        self.device = torch.device("cpu")
        self.optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
        self.ema: AveragedModel | None = None
        self.last, self.best = os.path.join(out_dir, LAST_NAME), os.path.join(out_dir, BEST_NAME)

    def start_average(self) -> None:
        """Start the moving average at the model's present weights (a fine-tune's: stock)."""
        if self.cfg.ema_decay is not None:
            self.ema = AveragedModel(self.model, multi_avg_fn=get_ema_multi_avg_fn(self.cfg.ema_decay),
                                     use_buffers=True)
            self.ema.n_averaged.fill_(1)  # the start counts as averaged: the first update blends into it

    @property
    def kept(self) -> Model:
        """The weights validated and kept: the moving average, else the model."""
        return self.model if self.ema is None else self.ema.module

    def save_last(self, summary: dict) -> None:
        payload = training_payload(self.state, self.optimizer)
        if self.ema is not None:
            payload["ema"] = {"state_dict": self.ema.module.state_dict(), "n_averaged": int(self.ema.n_averaged)}
        save_checkpoint(self.last, self.model, self.cfg, self.state.step, summary, payload)

    def validate(self, denoiser: Denoiser, items: list) -> bool:
        """Validate, keep ``best.pt``; True when early stopping says stop."""
        s = self.state
        entry = {"step": s.step, **validate(denoiser, items)}
        self.model.train()
        s.validations.append(entry)
        if s.best is None or selection_score(entry) < selection_score(s.best):
            s.best, s.stale = entry, 0
            save_checkpoint(self.best, self.kept, self.cfg, s.step, {"validation": entry})
        else:
            s.stale += 1
        patience = self.cfg.early_stopping_patience
        return patience is not None and s.stale >= patience


def _open(patch_store: str, cfg: TrainingConfig, out_dir: str) -> tuple[_Run, PatchChunks, WarmStart, dict]:
    """The session's run (model, optimiser; resumed from ``last.pt`` of the same configuration
    and patches, else started: from ``init_from``'s weights or with fitted normalisers), its
    patches, its warm start and the patches' signature."""
    start = warm_start(cfg)
    cfg = start.cfg
    device = resolve_device(cfg.device)
    os.makedirs(out_dir, exist_ok=True)
    chunks = PatchChunks(patch_store, training_arrays(cfg))
    data = _data_signature(chunks)
    torch.manual_seed(cfg.seed)
    model = build_model(cfg).to(device)
    run = _Run(cfg, out_dir, model)
    run.device = device
    ckpt = _resumable(run.last, cfg, data)
    if ckpt:
        model.load_state_dict(ckpt["state_dict"])
        run.state = restore(ckpt, run.optimizer)
        run.start_average()
        if run.ema is not None:
            run.ema.module.load_state_dict(ckpt["training"]["ema"]["state_dict"])
            run.ema.n_averaged.fill_(ckpt["training"]["ema"]["n_averaged"])
        log.info("resuming %s at step %d", out_dir, run.state.step)
    else:
        if start.state_dict is not None:
            model.load_state_dict(start.state_dict)
        elif isinstance(model, DenoisingNet):  # OIDN's network has no normalisers
            fit_normalizers(model, chunks, cfg.normalization, device)
        run.state = RunState(data=data)
        run.start_average()
    return run, chunks, start, data


def _step(run: _Run, arrays: dict, names: tuple[str, ...], loss_name: str, lr: float, autocast) -> float:
    """One optimiser step at ``lr`` on the sanitised batch ``arrays`` (name -> numpy); its loss."""
    for group in run.optimizer.param_groups:
        group["lr"] = lr
    batch = to_tensors(arrays, names, run.device)
    with autocast:
        out = run.model(batch)
    loss = training_loss(loss_name, out.float(), batch)
    run.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    run.optimizer.step()
    if run.ema is not None:
        run.ema.update_parameters(run.model)
    return loss.item()


def _finish(run: _Run, out_dir: str, items: list, summary: dict) -> str:
    """Write ``model.pt`` (the best validated model, else the last) and the curves; its path."""
    result = os.path.join(out_dir, CHECKPOINT_NAME)
    if items:
        best = read_checkpoint(run.best)
        run.model.load_state_dict(best["state_dict"])
        save_checkpoint(result, run.model, run.cfg, best["steps"], {**summary, **best["extra"]})
    else:
        save_checkpoint(result, run.kept, run.cfg, run.state.step, summary)
    write_curves(out_dir, run.state.losses, run.state.validations, summary)
    return result


def train(patch_store: str, cfg: TrainingConfig, out_dir: str, progress: Progress | None = None,
          validation: Validation = None) -> str:
    """Train on the patch store at ``patch_store``; ``validation`` is a list of held-out Items or a
    dataset store path (its complete 'validation' items). Returns the path of ``model.pt``."""
    session_start = monotonic()
    run, chunks, start, data = _open(patch_store, cfg, out_dir)
    cfg, state = run.cfg, run.state
    items = validation_items(validation)
    if state.stopped and os.path.exists(os.path.join(out_dir, CHECKPOINT_NAME)):
        return os.path.join(out_dir, CHECKPOINT_NAME)
    device = run.device
    denoiser = Denoiser(run.kept, cfg, 0, device) if items else None
    batches = batch_loader(chunks, cfg.batch_size, cfg.seed, start=state.step, augment=cfg.augment,
                           workers=cfg.loader_workers)
    autocast = torch.autocast("cuda", dtype=torch.bfloat16, enabled=device.type == "cuda" and cfg.mixed_precision)
    first_step, elapsed_before = state.step, state.elapsed_s
    if denoiser is not None and start.source and not state.validations:  # step 0: the start's own score
        run.validate(denoiser, items)
    run.model.train()
    train_start = monotonic()

    def summary() -> dict:
        train_s = monotonic() - train_start
        return {"steps": state.step, "total_s": state.elapsed_s, "train_s": train_s,
                "steps_per_s": (state.step - first_step) / train_s if train_s > 0 else 0.0,
                "device": str(device), "patches": chunks.count, "nonfinite_replaced": state.nonfinite,
                "final_loss": float(np.mean(state.losses[-20:])) if state.losses else None,
                "phases": state.phases, "best": state.best, "steps_planned": cfg.total_steps,
                "stopped_by": state.stopped, "data": data, "data_source": chunks.attrs.get("source"),
                **({"init_from": start.source} if start.source else {}), **({"oidn": start.oidn} if start.oidn else {})}

    while not state.stopped:  # a run killed after it stopped only needs finishing
        state.elapsed_s = elapsed_before + monotonic() - session_start
        phase = phase_at(cfg, state.step, state.elapsed_s)
        if phase.done:
            state.stopped = "steps" if state.step >= cfg.total_steps else "time_budget"
            continue
        if not state.phases or state.phases[-1][0] != phase.name:
            state.phases.append([phase.name, state.step])
        arrays, bad = sanitize(next(batches))
        state.losses.append(_step(run, arrays, chunks.names, phase.loss, phase.lr, autocast))
        state.step += 1
        state.nonfinite += bad
        if progress is not None:
            progress(state.step, state.losses[-1])
        if denoiser is not None and cfg.validate_every and state.step % cfg.validate_every == 0:
            if run.validate(denoiser, items):
                state.stopped = "early_stopping"
                break
        if cfg.checkpoint_every and state.step % cfg.checkpoint_every == 0:
            state.elapsed_s = elapsed_before + monotonic() - session_start
            run.save_last(summary())
    state.elapsed_s = elapsed_before + monotonic() - session_start
    if state.stopped != "steps":
        log.warning("training stopped by %s after %d of %d steps", state.stopped.replace("_", " "), state.step,
                    cfg.total_steps)
    if denoiser is not None and (not state.validations or state.validations[-1]["step"] != state.step):
        run.validate(denoiser, items)
    run.save_last(summary())
    return _finish(run, out_dir, items, summary())
