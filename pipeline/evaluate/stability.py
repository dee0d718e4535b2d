"""The stability matrix: every method on every stress case, each cell judged, none dropped.

Verdicts, checked in this order (``schemas.report.StabilityRow``):

- ``not applicable``: the case cannot give the method its input (``StressCase.unsupported``); not run;
- ``crashed``: it raised, or returned a wrong shape;
- ``non-finite``: NaN or inf anywhere in the output;
- ``degraded``: the output is black or constant where the reference is not, or its relMSE is
  above the noisy input's on the same case (beyond float tolerance): the method made it worse;
  or its relMSE is above ``NORMAL_FACTOR`` x the method's own mean relMSE on normal items at the
  case's spp (the test items; the held-out items for a held-out case; no such check where the
  evaluation has no items at that spp, e.g. the 1-spp case): it broke on this input;
- ``ok``.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pipeline.evaluate.identical import IdenticalOutputs
from pipeline.evaluate.stress import StressCase
from pipeline.score.method import Method, finite
from pipeline.score.metrics import relmse
from schemas.report import NORMAL_FACTOR, StabilityRow

#: (method, held out, total spp) -> the method's mean relMSE on normal items there.
NormalErrors = Mapping[tuple[str, bool, int], float]

#: Longest exception message kept in a row.
ERROR_CHARS = 300
#: A relMSE counts as above the input's when it exceeds ``input * (1 + RTOL) + ATOL`` (1e-6: an error of
#: 1e-4 on a black pixel, invisible even in HDR).
WORSE_RTOL, WORSE_ATOL = 1e-6, 1e-6
#: An image is constant when its range is at most this fraction of the reference's peak.
CONSTANT_FRACTION = 1e-6


def _constant(img: np.ndarray, scale: float) -> bool:
    return float(np.ptp(img)) <= CONSTANT_FRACTION * scale


def judge(out: np.ndarray, reference: np.ndarray, error: float, input_error: float,
          normal_error: float | None = None, spp: int = 0) -> tuple[str, str | None]:
    """(verdict, detail) of a finite-shaped output ``out`` (H, W, 3) whose relMSE (non-finite
    values zeroed) is ``error``, on a case at ``spp`` whose noisy input scores ``input_error``;
    ``normal_error``: the method's own mean relMSE on normal items at that spp (None: unknown)."""
    bad = int(np.count_nonzero(~np.isfinite(out)))
    if bad:
        return "non-finite", f"{bad} NaN/inf values in the output"
    scale = max(float(np.abs(reference).max()), 1e-12)
    if _constant(out, scale) and not _constant(reference, scale):
        what = "black" if not np.any(out) else f"constant ({float(out.flat[0]):.3g})"
        return "degraded", f"{what} output where the reference is not"
    if error > input_error * (1.0 + WORSE_RTOL) + WORSE_ATOL:
        return "degraded", f"relMSE {error:.3g} is above the noisy input's {input_error:.3g}"
    if normal_error is not None and error > NORMAL_FACTOR * normal_error:
        return "degraded", (f"relMSE {error:.3g} is {error / normal_error:.3g}x its own {normal_error:.3g} on normal "
                            f"items at {spp} spp (over {NORMAL_FACTOR:g}x)")
    return "ok", None


def stability_row(method: Method, case: StressCase, trim: float, input_error: float,
                  normal_error: float | None = None) -> tuple[StabilityRow, np.ndarray | None]:
    """``method`` on ``case``, judged (module doc), and its output (None where it did not run or
    crashed)."""
    base = {"method": method.name, "case": case.name, "input_relmse": input_error, "normal_relmse": normal_error}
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
    verdict, detail = judge(out, case.reference, error, input_error, normal_error, case.spp)
    return StabilityRow(**base, verdict=verdict, detail=detail, relmse=error,
                        nonfinite=int(np.count_nonzero(~np.isfinite(out)))), out


def stability_matrix(methods: list[Method], cases: list[StressCase], trim: float = 0.0,
                     identical: IdenticalOutputs | None = None, normal: NormalErrors | None = None
                     ) -> list[StabilityRow]:
    """Rows for every (case, method), cases outermost, in the given orders; ``identical``
    observes each case's outputs; ``normal``: the methods' errors on normal items (a method
    absent from it, e.g. the noisy input, is not compared with its own)."""
    normal = normal or {}
    rows = []
    for case in cases:
        input_error = relmse(finite(case.noisy_color()), case.reference, trim)
        outputs = {}
        for method in methods:
            own = normal.get((method.name, case.held_out, case.spp))
            row, out = stability_row(method, case, trim, input_error, own)
            rows.append(row)
            if out is not None:
                outputs[method.name] = out
        if identical is not None:
            identical.observe(outputs)
    return rows
