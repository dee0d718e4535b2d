"""Denoiser training: pre-processing, the model family, losses, the resumable loop, checkpoints."""
from pipeline.train.checkpoint import Denoiser, load_denoiser
from pipeline.train.cost import Cost, model_cost
from pipeline.train.loop import train
from pipeline.train.model import DenoisingNet

__all__ = ["Cost", "Denoiser", "DenoisingNet", "load_denoiser", "model_cost", "train"]
