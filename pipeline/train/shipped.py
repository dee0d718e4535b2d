"""The shipped library models (``models/`` in the repository), each a checkpoint with a JSON card
beside it (training config, data fingerprint, steps, validation scores, the command that
retrains it): one KPCN model per feature set, trained on the library dataset
(configs/library.yaml), and OIDN's own networks fine-tuned on it (configs/library-oidn.yaml)."""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from pipeline.paths import MODELS_DIR
from schemas.features import FEATURE_SETS

#: Feature set -> shipped KPCN checkpoint file (``library-NAME.pt``, '_' as '-').
SHIPPED: dict[str, str] = {fs: f"library-{fs.replace('_', '-')}.pt" for fs in FEATURE_SETS}


#: OIDN network -> its shipped fine-tune (``library-NETWORK.pt``, '_' as '-'), the richest inputs
#: first: colour + albedo + normal in the default and the small size, colour alone.
SHIPPED_OIDN: dict[str, str] = {n: f"library-{n.replace('_', '-')}.pt"
                                for n in ("rt_hdr_alb_nrm", "rt_hdr_alb_nrm_small", "rt_hdr")}
#: Layers -> the OIDN network ``mcdp denoise`` runs for them by default, the richest first.
OIDN_FOR_LAYERS: dict[tuple[str, ...], str] = {("albedo", "normal"): "rt_hdr_alb_nrm", ("albedo",): "rt_hdr_alb",
                                               (): "rt_hdr"}


def shipped_model(feature_set: str) -> Path:
    """Path of the shipped model of ``feature_set``."""
    return MODELS_DIR / SHIPPED[feature_set]


def shipped_oidn(network: str) -> Path:
    """Path of the shipped fine-tune of OIDN's ``network`` (a ``SHIPPED_OIDN`` key)."""
    return MODELS_DIR / SHIPPED_OIDN[network]


def default_model(layers: Iterable[str]) -> str:
    """What ``mcdp denoise`` runs on ``layers`` without ``--model``: the shipped fine-tune of the
    OIDN network for the richest auxiliaries among them (a path), or OIDN's stock network for
    them (``oidn:NETWORK``) where that fine-tune is not in ``models/``."""
    have = set(layers)
    network = next(n for aux, n in OIDN_FOR_LAYERS.items() if set(aux) <= have)
    path = shipped_oidn(network) if network in SHIPPED_OIDN else None
    return str(path) if path is not None and path.is_file() else f"oidn:{network}"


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
