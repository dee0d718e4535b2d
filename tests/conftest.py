"""Shared fixtures: Prefect kept inside a temp home; one tiny real dataset rendered once."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from pipeline.core.threads import configure_openmp

configure_openmp()  # before anything imports torch: passive OpenMP waiting, as the CLI sets it
REPO = Path(__file__).resolve().parents[1]
_PREFECT_HOME = tempfile.mkdtemp(prefix="mcdp-prefect-")
os.environ.setdefault("PREFECT_HOME", _PREFECT_HOME)
os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
os.environ.setdefault("PREFECT_LOGGING_LEVEL", "WARNING")
os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "90")
os.environ.setdefault("MCDP_RENDER_WORKERS", "1")  # tests render in-process unless one asks for workers


@pytest.fixture(scope="session", autouse=True)
def scene_cache(tmp_path_factory) -> str:
    """Built-in scenes are authored into a temporary cache (never the user's); the Mitsuba
    variant is chosen once."""
    from pipeline.core.variant import select_variant

    old = os.environ.get("MCDP_SCENE_CACHE")
    os.environ["MCDP_SCENE_CACHE"] = str(tmp_path_factory.mktemp("scene_cache"))
    select_variant()
    yield os.environ["MCDP_SCENE_CACHE"]
    if old is None:
        os.environ.pop("MCDP_SCENE_CACHE")
    else:
        os.environ["MCDP_SCENE_CACHE"] = old


@pytest.fixture(scope="session", autouse=True)
def oidn_cache(tmp_path_factory) -> str:
    """OIDN's networks are identified in the installed library once per session, into a
    temporary cache (never the user's)."""
    old = os.environ.get("MCDP_OIDN_CACHE")
    os.environ["MCDP_OIDN_CACHE"] = str(tmp_path_factory.mktemp("oidn_cache"))
    yield os.environ["MCDP_OIDN_CACHE"]
    if old is None:
        os.environ.pop("MCDP_OIDN_CACHE")
    else:
        os.environ["MCDP_OIDN_CACHE"] = old


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "pipeline_data: uses the real rendered `tiny_store`")


def tiny_config(work_dir: str | Path, name: str = "tiny"):
    """The quickstart run config shrunk for tests: 32x32, ladder 1..8, 3 train + 1 validation +
    1 test item with fixed 256-spp path-traced references, 30 training steps, a two-model size
    sweep of 10 steps each."""
    from schemas.io import load
    from schemas.run import TrainingConfig

    cfg = load(REPO / "configs" / "quickstart.yaml")
    cfg.name = name
    cfg.work_dir = str(work_dir)
    cfg.dataset.render.width = cfg.dataset.render.height = 32
    cfg.dataset.render.spp_ladder = [1, 2, 4, 8]
    cfg.dataset.render.reference_spp = 256  # fixed, traced in the ladder launch: cheap
    cfg.dataset.render.reference = cfg.dataset.render.reference.model_copy(
        update={"kind": "path_traced", "rel_mse_threshold": None, "input_fraction": None})
    items = cfg.dataset.spaces[0]
    items.train_count, items.validation_count, items.test_count = 3, 1, 1
    cfg.patches.size = 16
    cfg.patches.per_item = 8
    # from scratch and small (the quickstart fine-tunes the shipped model: tests/train/test_shipped.py)
    cfg.training = TrainingConfig(kernel_size=5, blocks=2, channels=32, steps=30, batch_size=16, device="auto")
    cfg.evaluation.timing_size = None  # every method timed on the 32x32 item itself, not a 256x256 tiling
    sweep = cfg.evaluation.model_sweep
    sweep.blocks, sweep.channels, sweep.kernel_sizes, sweep.steps = [1], [4, 8], [3], 10
    return cfg


@pytest.fixture(scope="session")
def tiny_run_config(tmp_path_factory):
    return tiny_config(tmp_path_factory.mktemp("tiny-run"))


@pytest.fixture(scope="session")
def tiny_store(tiny_run_config) -> str:
    """Path of a complete, real dataset store rendered by the pipeline (no Prefect)."""
    from pipeline.dataset import build_dataset
    from pipeline.paths import RunPaths

    return build_dataset(RunPaths.of(tiny_run_config).store, tiny_run_config.dataset)


@pytest.fixture(scope="session")
def prefect_harness():
    """One ephemeral Prefect server for every test that needs it."""
    from prefect.testing.utilities import prefect_test_harness

    with prefect_test_harness(server_startup_timeout=90):
        yield
