import numpy as np
import pytest

from pipeline.evaluate.methods import NOISY, Method, time_method
from pipeline.evaluate.metrics import relmse
from pipeline.evaluate.run import evaluate


def _box_blur(buffers):
    c = buffers["color"]
    p = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    return sum(p[i : i + c.shape[0], j : j + c.shape[1]] for i in range(3) for j in range(3)) / 9


BLUR = Method("blur", _box_blur)


def test_time_method(items):
    buffers = items[0].buffers(8)
    calls = []
    counting = Method("count", lambda b: calls.append(1) or b["color"] * 2)
    out, spmpx = time_method(counting, buffers, repeats=3)
    assert len(calls) == 4 and spmpx > 0  # one warm-up, three timed
    np.testing.assert_array_equal(out, buffers["color"] * 2)
    out, spmpx = time_method(NOISY, buffers, repeats=3)
    assert out is buffers["color"] and spmpx == 0.0
    with pytest.raises(ValueError):
        time_method(BLUR, buffers, repeats=0)


def test_evaluate_rows_are_item_means(items):
    rows, strips = evaluate(items, [NOISY, BLUR], repeats=1)
    keys = [(r.scene, r.spp, r.method) for r in rows]
    assert keys == [(s, spp, m) for s in ("box", "spheres") for spp in (2, 4, 8) for m in ("noisy", "blur")]
    row = rows[keys.index(("box", 4, "noisy"))]
    expected = np.mean([relmse(it.buffers(4)["color"], it.reference) for it in items[:2]])
    assert row.relmse == pytest.approx(expected) and row.n_items == 2 and row.seconds_per_mpx == 0.0
    noisy = {r.spp: r.relmse for r in rows if r.method == "noisy" and r.scene == "box"}
    assert noisy[2] > noisy[4] > noisy[8]
    assert all(r.nonfinite_items == 0 for r in rows)
    assert [(s.item, s.spp) for s in strips] == [(0, 2), (0, 4), (0, 8)]
    assert list(strips[0].outputs) == ["noisy", "blur"] and strips[0].relmse["blur"] < strips[0].relmse["noisy"]


def test_evaluate_counts_nonfinite_outputs(items):
    def broken(buffers):
        out = buffers["color"].copy()
        out[0, 0] = [np.nan, np.inf, 0.0]
        return out

    rows, strips = evaluate(items[:1], [Method("broken", broken)], spps=[4], repeats=1)
    (row,) = rows
    assert row.nonfinite_values == 2 and row.nonfinite_items == 1 and np.isfinite(row.relmse)
    assert np.isnan(strips[0].outputs["broken"][0, 0, 0])  # strips keep the raw output


def test_evaluate_rejects_training_items_and_bad_outputs(items):
    items[0].attrs["split"] = "train"
    with pytest.raises(ValueError, match="training"):
        evaluate(items, [NOISY], repeats=1)
    with pytest.raises(ValueError, match="shape"):
        evaluate(items[1:], [Method("gray", lambda b: b["depth"])], repeats=1)
