"""The registry of the evaluation's built-in methods, one entry each (name, family, the adapter
that builds it), and the selection of methods by name patterns. Importable without loading any
method: ``mcdp validate`` checks patterns in well under a second; ``pipeline.evaluate.catalog``
builds each entry when an evaluation runs.
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass

#: Method name of the run's own model when ``evaluation.models`` is empty.
RUN_MODEL_NAME = "kpcn"
#: ... when it is OIDN's network fine-tuned.
OIDN_TUNED_NAME = "oidn-tuned"
#: OIDN's qualities and input sets (``pipeline.evaluate.oidn``).
OIDN_QUALITIES = ("fast", "balanced", "high")
OIDN_INPUTS = ("color", "aux", "clean")


@dataclass(frozen=True)
class Builtin:
    """A built-in method: its ``name``, report ``family`` ('input', 'baseline', 'oidn') and
    ``build``, 'module:function' of ``pipeline.evaluate`` called as ``function(name, device=,
    threads=, **params)`` to make its ``pipeline.score.method.Method``."""

    name: str
    family: str
    build: str
    params: tuple[tuple[str, str], ...] = ()


def oidn_name(quality: str, inputs: str) -> str:
    return f"oidn-{quality}-{inputs}"


#: OIDN input set (``schemas.oidn.INPUT_SETS``) -> the evaluation's input mode that runs it.
_MODE_OF_INPUTS = {"color": "color", "albedo_normal": "aux", "clean_aux": "clean"}


def stock_mode(network: str) -> str | None:
    """The evaluation's OIDN mode that runs OIDN's stock ``network`` (the quality that picks its
    size, its input set), e.g. 'oidn-high-aux' for rt_hdr_alb_nrm, 'oidn-fast-aux' for its small
    size; None where no mode runs it (colour + albedo alone)."""
    from schemas.oidn import OIDN_NETWORKS

    spec = OIDN_NETWORKS.get(network)
    if spec is None or not spec.hdr or spec.inputs not in _MODE_OF_INPUTS:
        return None
    return oidn_name(spec.quality, _MODE_OF_INPUTS[spec.inputs])


#: Every built-in method, in report order: the input, the classical baselines, NFOR, OIDN.
BUILTINS: tuple[Builtin, ...] = (
    Builtin("noisy", "input", "methods:noisy"),
    Builtin("gaussian", "baseline", "methods:gaussian"),
    Builtin("nlmeans", "baseline", "methods:nlmeans"),
    Builtin("nfor", "baseline", "methods:nfor_method"),
    *(Builtin(oidn_name(q, a), "oidn", "oidn:oidn_method", (("quality", q), ("aux", a)))
      for q in OIDN_QUALITIES for a in OIDN_INPUTS),
)
BUILTIN_METHODS = tuple(b.name for b in BUILTINS)


def registered_names(model_names: list[str]) -> list[str]:
    """Every method name a selection can match: the built-in methods, then the models."""
    return [*BUILTIN_METHODS, *model_names]


def select_names(names: list[str], patterns: list[str]) -> list[str]:
    """The names selected by the last pattern matching them ('!glob' deselects), in ``names``
    order. A selecting pattern that matches nothing is a ``ValueError`` naming it and every known
    name."""
    if len(set(names)) != len(names):
        raise ValueError(f"method names must be unique, got {names}")
    chosen: set[str] = set()
    for p in patterns:
        glob = p.removeprefix("!")
        hits = set(fnmatch.filter(names, glob))
        if p.startswith("!"):
            chosen -= hits
        elif hits:
            chosen |= hits
        else:
            raise ValueError(f"method pattern {p!r} matches no method; known methods: {', '.join(names)}")
    return [n for n in names if n in chosen]


def run_model_names(init_from: str | None, oidn_network: str | None) -> list[str]:
    """The names the run's own model may take, read from its training config alone (no
    checkpoint is opened): ``OIDN_TUNED_NAME`` for OIDN's network (``init_from: oidn:NAME`` or
    ``oidn_network``), ``RUN_MODEL_NAME`` from scratch, either when it starts from a checkpoint."""
    from schemas.oidn import oidn_network_of

    if oidn_network or (init_from and oidn_network_of(init_from)):
        return [OIDN_TUNED_NAME]
    return [RUN_MODEL_NAME, OIDN_TUNED_NAME] if init_from else [RUN_MODEL_NAME]
