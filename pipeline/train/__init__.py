"""KPCN training: pre-processing, model, kernel application, loss, loop and checkpoints."""
from pipeline.train.checkpoint import Denoiser, load_denoiser
from pipeline.train.loop import train

__all__ = ["Denoiser", "load_denoiser", "train"]
