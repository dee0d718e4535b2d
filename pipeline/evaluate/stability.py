"""The stability matrix: every method on every stress case, each cell judged, none dropped.

Verdicts, checked in this order (``schemas.report.StabilityRow``):

- ``not applicable``: the case cannot give the method its input (``StressCase.unsupported``); not run;
- ``crashed``: it raised, or returned a wrong shape;
- ``non-finite``: NaN or inf anywhere in the output;
- ``degraded``: the output is black or constant where the reference is not, or its relMSE is
  above the noisy input's on the same case (beyond float tolerance): the method made it worse;
- ``ok``.
"""
from __future__ import annotations

import numpy as np

from pipeline.evaluate.identical import IdenticalOutputs
from pipeline.evaluate.stress import StressCase
from pipeline.score.method import Method, finite
from pipeline.score.metrics import relmse
from schemas.report import StabilityRow

#: Longest exception message kept in a row.
ERROR_CHARS = 300
#: A relMSE counts as above the input's when it exceeds ``input * (1 + RTOL) + ATOL`` (1e-6: an error of
#: 1e-4 on a black pixel, invisible even in HDR).
WORSE_RTOL, WORSE_ATOL = 1e-6, 1e-6
#: An image is constant when its range is at most this fraction of the reference's peak.
CONSTANT_FRACTION = 1e-6


def _constant(img: np.ndarray, scale: float) -> bool:
    return float(np.ptp(img)) <= CONSTANT_FRACTION * scale


def judge(out: np.ndarray, reference: np.ndarray, error: float, input_error: float) -> tuple[str, str | None]:
    """(verdict, detail) of a finite-shaped output ``out`` (H, W, 3) whose relMSE (non-finite
    values zeroed) is ``error``, on a case whose noisy input scores ``input_error``."""
    bad = int(np.count_nonzero(~np.isfinite(out)))
    if bad:
        return "non-finite", f"{bad} NaN/inf values in the output"
    scale = max(float(np.abs(reference).max()), 1e-12)
    if _constant(out, scale) and not _constant(reference, scale):
        what = "black" if not np.any(out) else f"constant ({float(out.flat[0]):.3g})"
        return "degraded", f"{what} output where the reference is not"
    if error > input_error * (1.0 + WORSE_RTOL) + WORSE_ATOL:
        return "degraded", f"relMSE {error:.3g} is above the noisy input's {input_error:.3g}"
    return "ok", None


def stability_row(method: Method, case: StressCase, trim: float, input_error: float
                  ) -> tuple[StabilityRow, np.ndarray | None]:
    """``method`` on ``case``, judged (module doc), and its output (None where it did not run or
    crashed)."""
    base = {"method": method.name, "case": case.name, "input_relmse": input_error}
    reason = case.unsupported(method)
    if reason is not None:
        return StabilityRow(**base, verdict="not applicable", detail=reason), None
    try:
        out = np.asarray(method.fn(case.inputs(method)))
        if out.shape != case.reference.shape:
            raise ValueError(f"returned shape {out.shape}, expected {case.reference.shape}")
    except Exception as exc:  # a failing method is a result here, not an error
        return StabilityRow(**base, verdict="crashed", detail=f"{type(exc).__name__}: {exc}"[:ERROR_CHARS]), None
    error = relmse(finite(out), case.reference, trim)
    verdict, detail = judge(out, case.reference, error, input_error)
    return StabilityRow(**base, verdict=verdict, detail=detail, relmse=error,
                        nonfinite=int(np.count_nonzero(~np.isfinite(out)))), out


def stability_matrix(methods: list[Method], cases: list[StressCase], trim: float = 0.0,
                     identical: IdenticalOutputs | None = None) -> list[StabilityRow]:
    """Rows for every (case, method), cases outermost, in the given orders; ``identical``
    observes each case's outputs."""
    rows = []
    for case in cases:
        input_error = relmse(finite(case.noisy_color()), case.reference, trim)
        outputs = {}
        for method in methods:
            row, out = stability_row(method, case, trim, input_error)
            rows.append(row)
            if out is not None:
                outputs[method.name] = out
        if identical is not None:
            identical.observe(outputs)
    return rows
