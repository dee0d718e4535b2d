"""The names of the evaluation's built-in methods and their selection by patterns, importable
without loading any method (``mcdp validate`` checks patterns in well under a second).

``pipeline.evaluate.methods`` and ``pipeline.evaluate.oidn`` build their methods under these
names; ``pipeline.evaluate.catalog`` registers them (a test keeps the two lists equal).
"""
from __future__ import annotations

import fnmatch

NOISY, GAUSSIAN, NLMEANS, NFOR = "noisy", "gaussian", "nlmeans", "nfor"
#: Method name of the run's own model when ``evaluation.models`` is empty.
RUN_MODEL_NAME = "kpcn"
#: OIDN's qualities and input sets (``pipeline.evaluate.oidn``).
OIDN_QUALITIES = ("fast", "balanced", "high")
OIDN_INPUTS = ("color", "aux", "clean")


def oidn_name(quality: str, inputs: str) -> str:
    return f"oidn-{quality}-{inputs}"


#: Every built-in method, in report order: the input, the classical baselines, NFOR, OIDN.
BUILTIN_METHODS = (NOISY, GAUSSIAN, NLMEANS, NFOR, *(oidn_name(q, a) for q in OIDN_QUALITIES for a in OIDN_INPUTS))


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
