"""NFOR reference denoiser (Bitterli et al. 2016) in vectorised, tiled torch (CPU or CUDA)."""
from pipeline.nfor.denoiser import NforResult, nfor
from pipeline.nfor.params import NforParams, NlMeansParams

__all__ = ["NforParams", "NforResult", "NlMeansParams", "nfor"]
