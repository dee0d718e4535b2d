"""A killed run resumes and follows the uninterrupted run's loss curve exactly (seeded, CPU)."""
import json
import os
import signal
import subprocess
import sys

import pytest
import torch

from pipeline.train.loop import train
from tests.conftest import REPO

STEPS, EVERY = 12, 5


@pytest.fixture(scope="module")
def resume_cfg(tiny_cfg):
    return tiny_cfg.model_copy(update={"steps": STEPS, "checkpoint_every": EVERY, "validate_every": 4})


@pytest.fixture(scope="module")
def uninterrupted(synthetic_store, resume_cfg, held_out, tmp_path_factory) -> str:
    return train(synthetic_store, resume_cfg, str(tmp_path_factory.mktemp("whole")), validation=held_out[:1])


def _same_run(a: str, b: str) -> None:
    log_a, log_b = (json.load(open(os.path.join(os.path.dirname(p), "loss.json"))) for p in (a, b))
    assert log_a["loss"] == log_b["loss"] and len(log_a["loss"]) == STEPS
    assert log_a["validations"] == log_b["validations"] and log_a["best"] == log_b["best"]
    for name in ("best.pt", "last.pt", "model.pt"):
        sa, sb = (torch.load(os.path.join(os.path.dirname(p), name), weights_only=True) for p in (a, b))
        assert all(torch.equal(sa["state_dict"][k], sb["state_dict"][k]) for k in sa["state_dict"])


class _Crash(Exception):
    pass


def test_stopped_run_resumes_on_the_same_curve(synthetic_store, resume_cfg, held_out, uninterrupted, tmp_path):
    def crash(step: int, _loss: float) -> None:
        if step == 8:
            raise _Crash

    with pytest.raises(_Crash):
        train(synthetic_store, resume_cfg, str(tmp_path), validation=held_out[:1], progress=crash)
    assert torch.load(tmp_path / "last.pt", weights_only=True)["steps"] == EVERY
    seen = []
    resumed = train(synthetic_store, resume_cfg, str(tmp_path), validation=held_out[:1],
                    progress=lambda step, _loss: seen.append(step))
    assert seen == list(range(EVERY + 1, STEPS + 1))
    _same_run(uninterrupted, resumed)
    assert train(synthetic_store, resume_cfg, str(tmp_path), validation=held_out[:1]) == resumed  # done: no-op


def test_a_resumed_run_keeps_the_moving_average(synthetic_store, resume_cfg, held_out, tmp_path):
    """With ``ema_decay`` the average is part of last.pt: stopped at step 8 and resumed from step
    5, the run validates, keeps and writes the same averaged weights as one never stopped."""
    cfg = resume_cfg.model_copy(update={"ema_decay": 0.8})
    whole = train(synthetic_store, cfg, str(tmp_path / "whole"), validation=held_out[:1])

    def crash(step: int, _loss: float) -> None:
        if step == 8:
            raise _Crash

    with pytest.raises(_Crash):
        train(synthetic_store, cfg, str(tmp_path / "cut"), validation=held_out[:1], progress=crash)
    _same_run(whole, train(synthetic_store, cfg, str(tmp_path / "cut"), validation=held_out[:1]))
    plain = torch.load(os.path.join(os.path.dirname(whole), "model.pt"), weights_only=True)["state_dict"]
    raw = torch.load(os.path.join(os.path.dirname(whole), "last.pt"), weights_only=True)["state_dict"]
    assert any(not torch.equal(plain[k], raw[k]) for k in plain)  # model.pt is not the trained weights


_KILLED = """
import os, signal, sys, torch
torch.set_num_threads(1)
from pipeline.train.loop import train
from schemas.run import TrainingConfig
from pipeline.store.synthetic import synthetic_item
cfg = TrainingConfig.model_validate_json(sys.argv[3])
held = [synthetic_item(100, height=32, width=40, ladder=[1, 2, 4], split="validation")]
def die(step, _loss):
    if step == 9:
        os.kill(os.getpid(), signal.SIGKILL)
train(sys.argv[1], cfg, sys.argv[2], progress=die, validation=held)
"""


def test_sigkilled_process_resumes_on_the_same_curve(synthetic_store, resume_cfg, held_out, uninterrupted, tmp_path):
    proc = subprocess.run([sys.executable, "-c", _KILLED, synthetic_store, str(tmp_path), resume_cfg.model_dump_json()],
                          cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()[-2000:]
    assert torch.load(tmp_path / "last.pt", weights_only=True)["steps"] == EVERY
    _same_run(uninterrupted, train(synthetic_store, resume_cfg, str(tmp_path), validation=held_out[:1]))


def test_changed_configuration_trains_afresh(synthetic_store, resume_cfg, tmp_path, caplog):
    train(synthetic_store, resume_cfg.model_copy(update={"steps": 3}), str(tmp_path))
    first = json.load(open(tmp_path / "loss.json"))["loss"]
    train(synthetic_store, resume_cfg.model_copy(update={"steps": 4}), str(tmp_path))
    assert "training afresh" in caplog.text
    log = json.load(open(tmp_path / "loss.json"))
    assert log["steps"] == 4 and log["loss"][:2] == first[:2] and log["loss"][2] != first[2]  # new schedule


def test_rng_states_round_trip_through_a_checkpoint(tmp_path):
    import random

    import numpy as np

    from pipeline.train.state import rng_state, set_rng_state

    torch.manual_seed(1), np.random.seed(2), random.seed(3)
    path = tmp_path / "rng.pt"
    torch.save(rng_state(), path)
    first = (torch.rand(3), np.random.rand(3), [random.random() for _ in range(3)])
    set_rng_state(torch.load(path, weights_only=True))
    again = (torch.rand(3), np.random.rand(3), [random.random() for _ in range(3)])
    assert torch.equal(first[0], again[0]) and np.array_equal(first[1], again[1]) and first[2] == again[2]
