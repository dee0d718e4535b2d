"""Evaluation of denoisers on test and held-out items: metrics, noise floors, timing, stability
verdicts, model size, HTML/JSON reports and their nightly history. ``stage.evaluate_store`` scores;
``stage.prepare_and_evaluate`` also makes its inputs (held-out items, sweep models)."""
from pipeline.core.tonemap import metric_tonemap, to_srgb8
from pipeline.evaluate.history import append_night
from pipeline.evaluate.methods import NOISY, Method
from pipeline.evaluate.metrics import flip, mape, mse, psnr, relmse, ssim, trimmed_mean
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import Strip, evaluate
from pipeline.evaluate.summary import headline_markdown

__all__ = [
    "NOISY",
    "Method",
    "Strip",
    "append_night",
    "evaluate",
    "flip",
    "headline_markdown",
    "mape",
    "metric_tonemap",
    "mse",
    "psnr",
    "relmse",
    "ssim",
    "to_srgb8",
    "trimmed_mean",
    "write_report",
]
