"""The stability matrix: every method on every stress case, failures recorded, never dropped."""
from __future__ import annotations

import numpy as np

from pipeline.evaluate.methods import Method
from pipeline.evaluate.metrics import relmse
from pipeline.evaluate.run import finite
from pipeline.evaluate.stress import StressCase
from pipeline.evaluate.timing import Timer
from schemas.report import StabilityRow

#: Longest exception message kept in a row.
ERROR_CHARS = 300


def stability_row(method: Method, case: StressCase, timer: Timer, trim: float) -> StabilityRow:
    """``method`` on ``case``: relMSE (non-finite outputs counted, then zeroed), warm time, or the
    exception it raised (also a wrong output shape counts as a crash)."""
    try:
        out, seconds = timer.run(method, case.inputs(method))
        out = np.asarray(out)
        if out.shape != case.reference.shape:
            raise ValueError(f"returned shape {out.shape}, expected {case.reference.shape}")
    except Exception as exc:  # a failing method is a result here, not an error
        return StabilityRow(method=method.name, case=case.name, crashed=True,
                            error=f"{type(exc).__name__}: {exc}"[:ERROR_CHARS])
    return StabilityRow(method=method.name, case=case.name, relmse=relmse(finite(out), case.reference, trim),
                        nonfinite=int(np.count_nonzero(~np.isfinite(out))), seconds_per_mpx=seconds)


def stability_matrix(methods: list[Method], cases: list[StressCase], repeats: int = 1, budget_s: float = 0.0,
                     trim: float = 0.0) -> list[StabilityRow]:
    """Rows for every (case, method), cases outermost, in the given orders; each method warmed
    once per input shape, then ``repeats`` timed runs per case at most (``Timer``)."""
    timer = Timer(repeats, budget_s)
    return [stability_row(m, c, timer, trim) for c in cases for m in methods]
