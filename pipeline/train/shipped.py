"""The shipped library models (``models/`` in the repository): one per feature set, trained on
the library dataset (configs/library.yaml), each a checkpoint with a JSON card beside it
(training config, data fingerprint, steps, validation scores, the command that retrains it)."""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from pipeline.paths import MODELS_DIR
from schemas.features import FEATURE_SETS

#: Feature set -> shipped checkpoint file (``library-NAME.pt``, '_' as '-'), the richest first
#: (the one chosen when several fit).
SHIPPED: dict[str, str] = {fs: f"library-{fs.replace('_', '-')}.pt" for fs in FEATURE_SETS}


def shipped_model(feature_set: str) -> Path:
    """Path of the shipped model of ``feature_set``."""
    return MODELS_DIR / SHIPPED[feature_set]


def feature_set_for(layers: Iterable[str]) -> str | None:
    """The richest feature set whose buffers are all among ``layers`` (None when none is)."""
    have = set(layers)
    return next((fs for fs in SHIPPED if set(FEATURE_SETS[fs].buffers) <= have), None)


def needed_layers() -> str:
    """What ``mcdp denoise`` needs, in words: one line per feature set."""
    return "; or ".join(f"{', '.join(FEATURE_SETS[fs].buffers)} ({fs})" for fs in reversed(list(SHIPPED)))


def card_path(model: Path) -> Path:
    """The JSON card beside a shipped checkpoint."""
    return model.with_suffix(".json")


def write_card(model: Path, card: dict) -> None:
    """Write ``card`` (what the model is, what it was trained on, how to retrain it) beside it."""
    import json

    from pipeline.core import atomic

    atomic.write_text(card_path(model), json.dumps(card, indent=2, sort_keys=True) + "\n")


def read_card(model: Path) -> dict | None:
    """The card of a shipped checkpoint, or None when it has none."""
    import json

    path = card_path(model)
    return json.loads(path.read_text()) if path.is_file() else None
