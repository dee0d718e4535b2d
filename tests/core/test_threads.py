"""Thread policy: counts from a config value, MCDP_THREADS or the affinity mask; passive OpenMP waiting
set before torch loads (the CLI entry module does it, child processes inherit it)."""
import os
import subprocess
import sys

import pytest
import torch

from pipeline.core import threads
from pipeline.core.threads import THREADS_ENV, apply_threads, available_cores, configure_openmp, cpu_threads

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_count_comes_from_config_then_env_then_affinity(monkeypatch):
    monkeypatch.delenv(THREADS_ENV, raising=False)
    monkeypatch.setattr(threads, "available_cores", lambda: 6)
    assert cpu_threads() == 6 and cpu_threads(share=4) == 1 and cpu_threads(share=2) == 3
    monkeypatch.setenv(THREADS_ENV, "2")
    assert cpu_threads() == 2 and cpu_threads(share=4) == 2  # an explicit count is not divided
    assert cpu_threads(5) == 5


@pytest.mark.parametrize("value", ["0", "two", "-1"])
def test_bad_env_value_names_the_variable(monkeypatch, value):
    monkeypatch.setenv(THREADS_ENV, value)
    with pytest.raises(ValueError, match=THREADS_ENV):
        cpu_threads()


def test_bad_config_value_and_share_are_refused(monkeypatch):
    monkeypatch.delenv(THREADS_ENV, raising=False)
    with pytest.raises(ValueError, match="threads must be >= 1"):
        cpu_threads(0)
    with pytest.raises(ValueError, match="share"):
        cpu_threads(share=0)


def test_available_cores_is_the_affinity_mask():
    assert available_cores() == len(os.sched_getaffinity(0))


def test_apply_sets_torch_threads_and_returns_the_count(monkeypatch):
    before = torch.get_num_threads()
    monkeypatch.setenv(THREADS_ENV, "1")
    try:
        assert apply_threads() == 1 and torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def _fresh(code: str, **env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "OMP_NUM_THREADS", THREADS_ENV)}
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=base | env, capture_output=True, text=True,
                         check=True)
    return out.stdout.strip()


def test_configure_openmp_sets_passive_wait_and_the_env_count_but_keeps_explicit_settings():
    show = "import os; print(os.environ.get('OMP_WAIT_POLICY'), os.environ.get('OMP_NUM_THREADS'))"
    configure = "from pipeline.core.threads import configure_openmp; configure_openmp(); "
    assert _fresh(configure + show) == "PASSIVE None"
    assert _fresh(configure + show, MCDP_THREADS="3") == "PASSIVE 3"
    assert _fresh(configure + show, OMP_WAIT_POLICY="ACTIVE", OMP_NUM_THREADS="1", MCDP_THREADS="3") == "ACTIVE 1"


def test_the_cli_entry_module_sets_it_before_torch_and_children_inherit_it():
    code = ("import services.cli, subprocess, sys; "
            "print(subprocess.run([sys.executable, '-c', 'import os; print(os.environ[\"OMP_WAIT_POLICY\"])'], "
            "capture_output=True, text=True).stdout.strip())")
    assert _fresh(code) == "PASSIVE"


def test_setting_it_after_torch_was_imported_warns(monkeypatch):
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    with pytest.warns(RuntimeWarning, match="after torch was imported"):
        configure_openmp()
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
