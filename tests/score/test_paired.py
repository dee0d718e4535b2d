"""The paired bootstrap: a real difference is called, a difference within the spread is not
(the per-cell calls: tests/evaluate/test_evaluate_run.py)."""
import numpy as np
import pytest

from pipeline.score.paired import paired_bootstrap


def test_paired_bootstrap_calls_only_differences_larger_than_the_spread():
    rng = np.random.default_rng(1)
    content = rng.lognormal(-4, 1, (8, 16))  # items x tiles: error varies 10x with the content
    better = paired_bootstrap(content * 0.9, content)
    assert better.diff < 0 and better.diff_ci[1] < 0 and better.ratio == pytest.approx(0.9)
    assert better.ratio_ci[0] <= 0.9 <= better.ratio_ci[1] + 1e-12
    noise = rng.permuted(content, axis=1)  # the same errors on other tiles: large differences, mean 0
    tie = paired_bootstrap(noise, content)
    assert tie.diff == pytest.approx(0.0, abs=1e-12) and tie.diff_ci[0] < 0 < tie.diff_ci[1]
    assert paired_bootstrap(noise, content) == tie  # seeded
    one = paired_bootstrap(content[:1] * 1.2, content[:1])  # one item: its tiles still resample
    assert one.diff_ci[0] > 0
    with pytest.raises(ValueError, match="items, tiles"):
        paired_bootstrap(content, content[:2])
