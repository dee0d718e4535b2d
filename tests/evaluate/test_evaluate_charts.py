import numpy as np

from pipeline.evaluate.charts import pareto_front
from pipeline.evaluate.crops import worst_window


def test_pareto_front_lower_and_higher_is_better():
    xs = [1.0, 2.0, 3.0, 4.0, 2.0, 0.5]
    ys = [0.5, 0.3, 0.4, 0.1, 0.2, 0.9]
    assert pareto_front(xs, ys) == [5, 0, 4, 3]  # (2, 0.3) loses to (2, 0.2); (3, 0.4) to both
    assert pareto_front(xs, [-y for y in ys], higher_is_better=True) == [5, 0, 4, 3]
    assert pareto_front([1.0], [1.0]) == [0] and pareto_front([], []) == []


def test_worst_window_finds_the_noisiest_region():
    ref = np.ones((20, 30, 3), np.float32)
    noisy = ref.copy()
    noisy[12:16, 20:24] = 5.0
    noisy[0, 0] = np.nan  # non-finite error counts as the largest finite one, not more
    y0, y1, x0, x1 = worst_window(noisy, ref, 8)
    assert y1 - y0 == 8 and x1 - x0 == 8 and y0 <= 12 and y1 >= 16 and x0 <= 20 and x1 >= 24
    assert worst_window(noisy, ref, 64) == (0, 20, 0, 30)
