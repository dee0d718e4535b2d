"""The model families a training config describes: KPCN (``DenoisingNet``, built from the
architecture fields) and OIDN's U-Net (``OidnNet``, when ``oidn_network`` is set). Both map
buffers name -> (N, C, H, W) to the linear colour (N, 3, H, W), expose ``input_buffers``,
``radius``, ``alignment`` and ``whole_image`` (inputs computed once on the whole image before
tiling), so training, checkpoints, tiled inference and the evaluation treat them alike.
"""
from __future__ import annotations

from pipeline.train.model import DenoisingNet
from pipeline.train.oidn_net import OidnNet
from pipeline.train.preprocess import input_buffers
from schemas.features import feature_layout
from schemas.oidn import OIDN_NETWORKS
from schemas.run import TrainingConfig

Model = DenoisingNet | OidnNet


def build_model(cfg: TrainingConfig) -> Model:
    """The (randomly initialised) network ``cfg`` describes."""
    return OidnNet(cfg.oidn_network) if cfg.oidn_network else DenoisingNet(cfg)


def model_buffers(cfg: TrainingConfig) -> tuple[str, ...]:
    """The raw buffers the network of ``cfg`` reads."""
    return OIDN_NETWORKS[cfg.oidn_network].buffers if cfg.oidn_network else input_buffers(cfg.feature_set)


def training_arrays(cfg: TrainingConfig) -> tuple[str, ...]:
    """The patch store arrays a training step of ``cfg`` reads: the network's buffers, each
    patch's whole-image ``exposure`` (an OIDN network and OIDN's loss scale by it) and the
    ``reference``."""
    return (*model_buffers(cfg), "exposure", "reference")


def model_layout(cfg: TrainingConfig) -> dict[str, int]:
    """Network input name -> channels, in order (a checkpoint's ``features``): KPCN's features,
    or the OIDN network's buffers."""
    if cfg.oidn_network:
        return {name: 3 for name in OIDN_NETWORKS[cfg.oidn_network].buffers}
    return feature_layout(cfg.color_features, cfg.feature_set)
