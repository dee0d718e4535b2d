import pytest

from pipeline.evaluate.selection import select_fastest, select_smallest
from pipeline.evaluate.sweep import sweep_configs
from schemas.report import ModelChoiceRow, ModelSelectionRow
from schemas.run import ModelSweepConfig, TrainingConfig


def _row(scene: str, model: str, flops: float, err: float, params: int = 100) -> ModelSelectionRow:
    return ModelSelectionRow(scene=scene, model=model, blocks=1, channels=8, kernel_size=3, params=params,
                             flops_per_mpx=flops, val_relmse=err)


def _chosen(rows):
    return {r.scene: r.model for r in rows if r.chosen}


def test_smallest_model_within_tolerance_of_the_best_per_scene():
    rows = [
        _row("room", "big", 9e9, 0.0100), _row("room", "mid", 4e9, 0.0101), _row("room", "tiny", 1e9, 0.0110),
        _row("hall", "big", 9e9, 0.0200), _row("hall", "mid", 4e9, 0.0300), _row("hall", "tiny", 1e9, 0.0500),
    ]
    out = select_smallest(rows, 0.02)
    assert _chosen(out) == {"room": "mid", "hall": "big"}  # 1.01 x best is in, 1.10 x is out
    assert [(r.scene, r.model) for r in out] == [(r.scene, r.model) for r in rows] and not any(r.chosen for r in rows)
    assert _chosen(select_smallest(rows, 0.10)) == {"room": "tiny", "hall": "big"}  # boundary included
    assert _chosen(select_smallest(rows, 0.0)) == {"room": "big", "hall": "big"}
    assert _chosen(select_smallest(rows, 10.0)) == {"room": "tiny", "hall": "tiny"}


def test_ties_break_by_params_then_name_and_bad_tolerance_fails():
    rows = [_row("s", "b", 1e9, 0.01, params=50), _row("s", "a", 1e9, 0.01, params=60), _row("s", "c", 1e9, 0.01, 50)]
    assert _chosen(select_smallest(rows, 0.02)) == {"s": "b"}
    with pytest.raises(ValueError):
        select_smallest(rows, -0.1)


def test_sweep_grid_keeps_the_base_training_settings():
    base = TrainingConfig(learning_rate=5e-4, time_budget_s=60, batch_size=4, loss="relmse")
    grid = ModelSweepConfig(enabled=True, blocks=[1, 3], channels=[8], kernel_sizes=[3, 5], steps=7)
    cfgs = sweep_configs(base, grid)
    assert list(cfgs) == ["b1-c8-k3", "b1-c8-k5", "b3-c8-k3", "b3-c8-k5"]
    for cfg in cfgs.values():
        assert cfg.steps == 7 and cfg.time_budget_s is None and cfg.learning_rate == 5e-4 and cfg.loss == "relmse"
    assert (cfgs["b3-c8-k5"].blocks, cfgs["b3-c8-k5"].channels, cfgs["b3-c8-k5"].kernel_size) == (3, 8, 5)


def _choice(scene: str, model: str, seconds: float, err: float) -> ModelChoiceRow:
    return ModelChoiceRow(scene=scene, model=model, val_relmse=err, s_per_mpx=seconds)


def test_the_fastest_trained_model_within_five_percent_of_the_best_is_chosen_per_scene():
    rows = [_choice("room", "large", 9.0, 0.0100), _choice("room", "default", 2.0, 0.0104),
            _choice("room", "small", 0.8, 0.0110), _choice("hall", "large", 9.0, 0.0200),
            _choice("hall", "default", 2.0, 0.0220), _choice("hall", "small", 0.8, 0.0300)]
    assert _chosen(select_fastest(rows)) == {"room": "default", "hall": "large"}  # 1.04x is in, 1.10x is out
    assert _chosen(select_fastest(rows, 0.2)) == {"room": "small", "hall": "default"}
