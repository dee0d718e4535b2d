"""Judgements per cell (scene, held out, spp) of the aggregated rows: whether the reference is
clean enough to judge (``at_floor``), which methods failed (worse than the noisy input) and the
paired comparison of every method against the cell's best stock OIDN mode."""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence

import numpy as np

from pipeline.score.paired import paired_bootstrap
from schemas.report import FLOOR_FRACTION, Call, ItemResultRow, PairedComparison, ResultRow

#: A relMSE counts as above the noisy input's when it exceeds it by this relative margin.
WORSE_RTOL = 1e-6
#: (scene, held out, spp, method) -> that row's per-item rows.
Groups = Mapping[tuple[str, bool, int, str], list[ItemResultRow]]


def error(row: ResultRow) -> float:
    """The row's best estimate of its true error: floor-corrected relMSE where known, else relMSE."""
    return row.relmse if row.relmse_corrected is None else row.relmse_corrected


def _tiles(group: list[ItemResultRow]) -> dict[tuple[bool, str, int], list[float]] | None:
    if any(r.tiles is None for r in group):
        return None
    return {(r.held_out, r.scene, r.item): r.tiles for r in group}


def _call(method: str, reference: str, low: float, high: float, at_floor: bool) -> Call:
    if method == reference:
        return "reference"
    if at_floor:
        return "at floor"
    return "win" if high < 0 else "loss" if low > 0 else "tie"


def paired(row: ResultRow, reference: ResultRow, groups: Groups, at_floor: bool) -> PairedComparison | None:
    """``row`` against ``reference`` (a row of the same cell) on their items' tiles; None where
    either has no tiles or the reference's mean is 0."""
    mine = _tiles(groups[(row.scene, row.held_out, row.spp, row.method)])
    theirs = _tiles(groups[(row.scene, row.held_out, row.spp, reference.method)])
    if mine is None or theirs is None or set(mine) != set(theirs):
        return None
    keys = sorted(mine)
    m, r = np.array([mine[k] for k in keys]), np.array([theirs[k] for k in keys])
    if r.mean() <= 0:
        return None
    p = paired_bootstrap(m, r)
    return PairedComparison(reference=reference.method, diff=p.diff, diff_ci95=p.diff_ci, ratio=p.ratio,
                            ratio_ci95=p.ratio_ci, call=_call(row.method, reference.method, *p.diff_ci, at_floor))


def _mark(rows: list[ResultRow], groups: Groups, noisy: str | None, references: Sequence[str]) -> None:
    best = min(error(r) for r in rows)
    at_floor = best <= 0 or rows[0].noise_floor > FLOOR_FRACTION * best
    base = next((r for r in rows if r.method == noisy), None)
    stock = [r for r in rows if r.method in references]
    reference = min(stock, key=lambda r: r.relmse) if stock else None
    for r in rows:
        r.at_floor = at_floor
        r.worse_than_noisy = base is not None and r is not base and r.relmse > base.relmse * (1 + WORSE_RTOL)
        r.paired = paired(r, reference, groups, at_floor) if reference is not None else None


def mark_cells(rows: list[ResultRow], groups: Groups, noisy: str | None = None, references: Sequence[str] = ()
               ) -> None:
    """Set ``at_floor``, ``worse_than_noisy`` (against method ``noisy``) and ``paired`` (against
    the lowest-relMSE method of ``references``, the stock OIDN modes) on every row, in place.
    A cell is at floor when its mean reference floor exceeds ``FLOOR_FRACTION`` of its best
    method's ``error``."""
    cells: dict[tuple[str, bool, int], list[ResultRow]] = defaultdict(list)
    for r in rows:
        cells[(r.scene, r.held_out, r.spp)].append(r)
    for cell_rows in cells.values():
        _mark(cell_rows, groups, noisy, references)
