"""Evaluation of denoisers on held-out items: metrics, timing, HTML/JSON reports."""
from pipeline.evaluate.methods import NOISY, Method, time_method
from pipeline.evaluate.metrics import mape, psnr, relmse, ssim
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import Strip, evaluate
from pipeline.evaluate.tonemap import metric_tonemap, to_srgb8

__all__ = [
    "NOISY",
    "Method",
    "Strip",
    "evaluate",
    "mape",
    "metric_tonemap",
    "psnr",
    "relmse",
    "ssim",
    "time_method",
    "to_srgb8",
    "write_report",
]
