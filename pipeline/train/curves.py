"""Loss curves of a run: ``loss.json`` (per-step training loss and phase, validations, summary)
and ``loss.png`` (training loss with a rolling mean of 10, as in the KPCN thesis' plots (Vogels 2016), and validation
relMSE; with validation items of several scenes a second panel: each scene's validation relMSE over
its first, so a fine-tune shows per scene whether it is still better than where it started)."""
from __future__ import annotations

import json
import os

import numpy as np

from pipeline.core import atomic

JSON_NAME, PNG_NAME = "loss.json", "loss.png"
ROLLING = 10


def write_json(path: str, data: dict) -> None:
    """Atomically."""
    atomic.write_text(path, json.dumps(data))


def plot_curves(path: str, losses: list[float], validations: list[dict]) -> None:
    """PNG of the training loss per step and validation relMSE (log scale) per validation (and
    per scene, relative to the first validation, where validations carry ``by_scene``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_scene = [v for v in validations if "by_scene" in v]
    fig, axes = plt.subplots(1, 2 if per_scene else 1, figsize=(12 if per_scene else 7, 4), dpi=100, squeeze=False)
    ax = axes[0, 0]
    steps = np.arange(1, len(losses) + 1)
    ax.plot(steps, losses, color="0.75", lw=0.8, label="training loss")
    if len(losses) >= ROLLING:
        rolling = np.convolve(losses, np.ones(ROLLING) / ROLLING, mode="valid")
        ax.plot(steps[ROLLING - 1:], rolling, color="C0", label=f"rolling mean ({ROLLING})")
    ax.set_xlabel("step")
    ax.set_ylabel("training loss")
    ax.set_yscale("log")
    if validations:
        other = ax.twinx()
        other.plot([v["step"] for v in validations], [v["relmse"] for v in validations], "o-", color="C3",
                   label="validation relMSE")
        other.set_ylabel("validation relMSE")
        other.set_yscale("log")
        other.legend(loc="lower left")
    ax.legend(loc="upper right")
    if per_scene:
        _plot_scenes(axes[0, 1], per_scene)
    fig.tight_layout()
    with atomic.atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def _plot_scenes(ax, validations: list[dict]) -> None:
    """Each scene's validation relMSE over its value at the first of ``validations``."""
    first = validations[0]["by_scene"]
    steps = [v["step"] for v in validations]
    for scene, start in first.items():
        ax.plot(steps, [v["by_scene"].get(scene, np.nan) / start for v in validations], "o-", ms=3, label=scene)
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("step")
    ax.set_ylabel(f"validation relMSE / step {steps[0]}'s")
    ax.set_title("per scene (below 1: better than at the start)")
    ax.legend(fontsize=8)


def write_curves(out_dir: str, losses: list[float], validations: list[dict], data: dict) -> None:
    """``loss.json`` = {'loss', 'validations', **data} and ``loss.png`` in ``out_dir``."""
    write_json(os.path.join(out_dir, JSON_NAME), {"loss": losses, "validations": validations, **data})
    plot_curves(os.path.join(out_dir, PNG_NAME), losses, validations)
