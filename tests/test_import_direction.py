"""Stage imports go one way (docs/architecture.md): a stage imports only earlier stages,
``pipeline.core`` and ``schemas``; only ``pipeline/flows`` imports prefect; ``schemas`` imports
no stage. Every import counts, function-level ones included."""
import ast
from pathlib import Path

import pytest

from tests.conftest import REPO

#: The stages in flow order; a package may import its own rank and lower ranks only.
#: The store (the data contract, its item layout included) comes before the stages that write it;
#: scoring before training (validation scores as the evaluation does) and the report before the
#: evaluation (the report reads only its schema and the image strips); OIDN's bindings and network
#: family (which import only ``core``) before every stage: patch extraction records OIDN's
#: autoexposure of each patch's image, training fine-tunes OIDN's networks, the evaluation runs them.
ORDER = ["core", "paths", "oidn", "store", "perturb", "scenes", "render", "nfor", "references", "dataset", "patches",
         "score", "report", "train", "evaluate", "export", "catalog", "flows"]
RANK = {name: rank for rank, name in enumerate(ORDER)}


def _stage(module: str) -> str | None:
    """'pipeline.render.scene' -> 'render'; None for modules outside pipeline."""
    parts = module.split(".")
    return parts[1] if parts[0] == "pipeline" and len(parts) > 1 else None


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported module) of every import statement in the file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
            out += [(node.lineno, f"{node.module}.{alias.name}") for alias in node.names if node.module == "pipeline"]
    return out


def _modules(package: str) -> list[Path]:
    return sorted((REPO / package).rglob("*.py"))


def test_every_stage_is_ranked():
    stages = {p.relative_to(REPO / "pipeline").parts[0].removesuffix(".py") for p in _modules("pipeline")}
    assert stages - {"__init__"} <= set(ORDER), f"rank these stages in ORDER: {stages - set(ORDER) - {'__init__'}}"


@pytest.mark.parametrize("path", _modules("pipeline"), ids=lambda p: str(p.relative_to(REPO)))
def test_pipeline_imports_go_one_way(path):
    own = path.relative_to(REPO / "pipeline").parts[0].removesuffix(".py")
    if own == "__init__":
        return
    backward = [f"line {line}: {mod} ({_stage(mod)} comes after {own})" for line, mod in _imports(path)
                if _stage(mod) in RANK and RANK[_stage(mod)] > RANK[own]]
    assert not backward, f"{path.relative_to(REPO)} imports a later stage:\n" + "\n".join(backward)
    if own != "flows":
        prefect = [f"line {line}: {mod}" for line, mod in _imports(path)
                   if mod.split(".")[0] in ("prefect", "prefect_dask")]
        assert not prefect, f"{path.relative_to(REPO)} imports prefect outside pipeline/flows:\n" + "\n".join(prefect)


@pytest.mark.parametrize("path", _modules("schemas"), ids=lambda p: str(p.relative_to(REPO)))
def test_schemas_import_no_stage(path):
    staged = [f"line {line}: {mod}" for line, mod in _imports(path) if mod.split(".")[0] in ("pipeline", "services")]
    assert not staged, f"{path.relative_to(REPO)} imports code of a stage:\n" + "\n".join(staged)


@pytest.mark.parametrize("path", sorted((REPO / "benchmarks").glob("*.py")), ids=lambda p: p.name)
def test_benchmarks_import_no_tests(path):
    """What a benchmark needs is in the package (e.g. ``pipeline.store.synthetic``), not in tests/."""
    found = [f"line {line}: {mod}" for line, mod in _imports(path) if mod.split(".")[0] == "tests"]
    assert not found, f"{path.relative_to(REPO)} imports tests:\n" + "\n".join(found)
