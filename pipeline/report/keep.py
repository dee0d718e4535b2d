"""Keeping a result file in the results directory (``docs/results/``) that docs/results.md is
written from: evaluation reports without their per-item rows (the page does not read them; the
library's would be megabytes), study and benchmark outputs as they are."""
from __future__ import annotations

import shutil
from pathlib import Path

from pipeline.core import atomic
from schemas.report import EvaluationReport

#: What docs/results.md is written from: role -> file name in the results directory (each optional).
RESULT_FILES = {"library": "library.json", "quickstart": "quickstart.json", "loso": "loso.json",
                "ablation": "ablation.json", "inference": "inference.json"}
#: Roles whose file is an evaluation report.
REPORTS = ("library", "quickstart")


def keep_result(role: str, source: str | Path, results_dir: str | Path) -> str:
    """Copy ``source`` into ``results_dir`` under the role's name (``RESULT_FILES``); returns the
    kept path."""
    if role not in RESULT_FILES:
        raise ValueError(f"unknown result role {role!r}; known: {', '.join(RESULT_FILES)}")
    target = Path(results_dir) / RESULT_FILES[role]
    target.parent.mkdir(parents=True, exist_ok=True)
    if role in REPORTS:
        report = EvaluationReport.model_validate_json(Path(source).read_text())
        atomic.write_text(target, report.model_dump_json(indent=1, exclude={"per_item"}) + "\n")
    else:
        shutil.copyfile(source, target)
    return str(target)
