import numpy as np
import pytest
from matplotlib.text import Text

from pipeline.evaluate.run import evaluate
from pipeline.report.charts import (
    OKABE_ITO,
    WORSE_LABEL,
    error_spp_figure,
    method_styles,
    paired_figure,
    pareto_front,
    speed_accuracy_figure,
    trend_figure,
)
from pipeline.report.crops import error_map, worst_window
from pipeline.score.aggregate import aggregate
from pipeline.score.floor import noise_floor
from pipeline.score.method import Method
from schemas.report import MethodInfo, MethodTiming, Night, NightSummary
from tests.evaluate.conftest import NOISY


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


def test_error_map_is_dark_where_right_and_bright_where_wrong():
    ref = np.ones((4, 4, 3), np.float32)
    out = ref.copy()
    out[0, 0] = 3.0
    out[1, 1] = np.nan
    heat = error_map(out, ref)
    assert heat.shape == (4, 4, 3) and heat.dtype == np.uint8
    assert heat[2, 2].sum() < 20 and heat[0, 0].sum() > 400 and (heat[1, 1] == heat[0, 0]).all()


@pytest.fixture
def rows_and_styles(items):
    methods = [NOISY, Method("blur", lambda b: 0.5 * (b["color"] + b["color"][::-1])),
               Method("kpcn", lambda b: b["color"] * 0.9)]
    per_item, _ = evaluate(items, methods)
    floors = {(False, it.attrs["scene"], it.index): noise_floor(it).value for it in items}
    rows = aggregate(per_item, floors, {"blur": MethodTiming(median=0.2, q1=0.2, q3=0.2, runs=5),
                                        "kpcn": MethodTiming(median=3.0, q1=2.9, q3=3.1, runs=5)},
                     noisy="noisy", references=["blur"])
    infos = [MethodInfo(name="noisy", family="input", device="cpu"),
             MethodInfo(name="blur", family="baseline", device="cpu"),
             MethodInfo(name="kpcn", family="model", device="cpu")]
    return rows, method_styles(infos)


def _texts_inside(fig) -> list[str]:
    """Every visible, non-empty text of ``fig`` after drawing; fails unless the figure's tight
    bounding box (every artist drawn: tick labels, axis labels, titles, legend) lies inside the
    image."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    tight = fig.get_tightbbox(renderer)  # inches
    width, height = fig.get_size_inches()
    eps = 1.0 / fig.dpi
    assert tight.x0 >= -eps and tight.y0 >= -eps and tight.x1 <= width + eps and tight.y1 <= height + eps, (
        f"drawn content {tight} leaves the {width} x {height} in figure")
    return [t.get_text() for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def test_charts_keep_every_label_inside_the_image(rows_and_styles):
    rows, styles = rows_and_styles
    texts = _texts_inside(speed_accuracy_figure(rows, 4, styles))
    for label in ("relMSE", "SSIM", "FLIP (HDR)", "seconds per megapixel", "relMSE at 4 spp", "kpcn",
                  "noisy (untimed)", "reference noise floor"):
        assert label in texts, label
    texts = _texts_inside(error_spp_figure(rows, styles))
    assert {"spp", "relMSE", "box", "spheres", "all test scenes", "reference noise floor"} <= set(texts)
    assert any(t.startswith("$\\mathdefault{10^") for t in texts)  # log tick labels drawn whole
    texts = _texts_inside(paired_figure(rows, styles))
    assert {"relMSE / best stock OIDN", "box: best methods", "kpcn"} <= set(texts)
    nights = [Night(date=f"2026-01-0{d}", report_json="r.json", summary=[
        NightSummary(method="noisy", spp=4, relmse=0.1 * d, ssim=0.5, flip=0.2, seconds_per_mpx=0.0)])
        for d in (1, 2)]
    assert "2026-01-02" in _texts_inside(trend_figure(nights))


def test_families_have_their_own_markers_and_models_stand_out(rows_and_styles):
    _, styles = rows_and_styles
    assert len({styles[m].marker for m in ("noisy", "blur", "kpcn")}) == 3
    assert styles["kpcn"].size > styles["blur"].size and styles["kpcn"].zorder > styles["blur"].zorder
    assert styles["kpcn"].linewidth > styles["noisy"].linewidth


def test_oidn_modes_are_told_apart_without_colour_and_failures_are_circled(rows_and_styles):
    modes = [f"oidn-{q}-{a}" for q in ("fast", "balanced", "high") for a in ("color", "aux", "clean")]
    styles = method_styles([MethodInfo(name="noisy", family="input", device="cpu"),
                            *(MethodInfo(name=m, family="oidn", device="cpu") for m in modes),
                            MethodInfo(name="kpcn", family="model", device="cpu")])
    looks = {(styles[m].marker, styles[m].filled, styles[m].linestyle) for m in modes}
    assert len(looks) == len(modes)  # marker x fill x line: every mode its own, in greyscale too
    assert all(styles[m].color in OKABE_ITO for m in [*modes, "kpcn"])
    rows, base = rows_and_styles
    bad = [r.model_copy(update={"worse_than_noisy": r.method == "kpcn"}) for r in rows]
    assert WORSE_LABEL in _texts_inside(error_spp_figure(bad, base))
    clean = [r.model_copy(update={"worse_than_noisy": False}) for r in rows]
    assert WORSE_LABEL not in _texts_inside(error_spp_figure(clean, base))
