"""Stages are composed in one place, ``pipeline/flows``: a module elsewhere (a stage, a service, a
benchmark) that calls the entry points of two or more stages is a second composition that can
drift from the flows'; it must call ``pipeline.flows.compose`` (or a flow) instead."""
import ast

import pytest

from tests.conftest import REPO

#: Each stage's entry points: what a composition calls.
ENTRY_POINTS = {
    "dataset": {"build_dataset", "render_item"},
    "patches": {"extract_patches", "extract_store"},
    "train": {"train"},
    "evaluate": {"evaluate_store"},
}


def _stages_called(path) -> set[str]:
    """The stages whose entry points the module at ``path`` imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("pipeline."):
            stage = node.module.split(".")[1]
            if {a.name for a in node.names} & ENTRY_POINTS.get(stage, set()):
                out.add(stage)
    return out


def _modules() -> list:
    files = [*(REPO / "pipeline").rglob("*.py"), *(REPO / "services").rglob("*.py"),
             *(REPO / "benchmarks").glob("*.py")]
    return sorted(p for p in files if "flows" not in p.relative_to(REPO).parts)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_only_the_flows_compose_stages(path):
    stages = _stages_called(path)
    assert len(stages) <= 1, (f"{path.relative_to(REPO)} composes {sorted(stages)} itself; call "
                              "pipeline.flows.compose (evaluate_run, run_study) or a flow")


def test_the_check_sees_a_composition():
    sample = REPO / "pipeline" / "flows" / "compose.py"
    assert _stages_called(sample) == set(ENTRY_POINTS)
