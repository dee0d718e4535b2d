"""Evaluation of denoisers on held-out items: metrics, timing, stability, model size, HTML/JSON
reports and their nightly history. ``stage.evaluate_store`` is the entry point."""
from pipeline.core.tonemap import metric_tonemap, to_srgb8
from pipeline.evaluate.history import append_night
from pipeline.evaluate.methods import NOISY, Method, time_method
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
    "time_method",
    "to_srgb8",
    "trimmed_mean",
    "write_report",
]
