"""Loss curves of a run: ``loss.json`` (per-step training loss and phase, validations, summary)
and ``loss.png`` (training loss with a rolling mean of 10, as in the KPCN thesis' plots (Vogels 2016), and validation
relMSE)."""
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
    """PNG of the training loss per step and validation relMSE (log scale) per validation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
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
        other.legend(loc="upper center")
    ax.legend(loc="upper right")
    fig.tight_layout()
    with atomic.atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def write_curves(out_dir: str, losses: list[float], validations: list[dict], data: dict) -> None:
    """``loss.json`` = {'loss', 'validations', **data} and ``loss.png`` in ``out_dir``."""
    write_json(os.path.join(out_dir, JSON_NAME), {"loss": losses, "validations": validations, **data})
    plot_curves(os.path.join(out_dir, PNG_NAME), losses, validations)
