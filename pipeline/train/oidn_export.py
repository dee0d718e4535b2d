"""A model of the OIDN family handed back to OIDN, to run in OIDN's own filter (at OIDN's speed)
or to write as TZA weights: ``oidn:NETWORK``, a ``.tza`` file, an OIDN-family checkpoint
(``pipeline.oidn.checkpoint``) or what fine-tuning writes (a pipeline checkpoint of an OIDN network,
``training.init_from: oidn:NETWORK``)."""
from __future__ import annotations

from pathlib import Path

from pipeline.oidn.checkpoint import is_oidn_checkpoint
from pipeline.oidn.denoiser import OIDNNetwork
from pipeline.oidn.engine import OIDNModel, OIDNModelError, from_network, load_model, load_network
from pipeline.oidn.weights import NETWORKS
from pipeline.train.checkpoint import CheckpointError, read_checkpoint
from pipeline.train.oidn_net import OidnNet
from schemas.oidn import OIDN_PREFIX


def is_oidn_model(source: str | Path) -> bool:
    """Whether ``source`` names a model OIDN can run: ``oidn:NETWORK``, a ``.tza`` file, an
    OIDN-family checkpoint or a pipeline checkpoint of a fine-tuned OIDN network."""
    text = str(source)
    if text.startswith(OIDN_PREFIX) or text.endswith(".tza") or is_oidn_checkpoint(text):
        return True
    try:
        return bool(read_checkpoint(text)["config"].get("oidn_network"))
    except CheckpointError:
        return False


def oidn_network(source: str) -> OIDNNetwork:
    """The OIDN network ``source`` names, to run inside OIDN or export as TZA: a pipeline
    checkpoint of a fine-tuned OIDN network (what ``training.init_from: oidn:NETWORK`` writes; no
    prefilters: it was trained on the noisy auxiliaries), else ``oidn:NETWORK`` or an
    OIDN-family checkpoint (``pipeline.oidn.engine.load_network``). An OIDNModelError names a
    file of another kind."""
    if source.startswith(OIDN_PREFIX) or is_oidn_checkpoint(source):
        return load_network(source)
    try:
        ckpt = read_checkpoint(source)
    except CheckpointError as exc:
        raise OIDNModelError(str(exc)) from None
    name = ckpt["config"].get("oidn_network")
    if not name:
        raise OIDNModelError(f"{source} is a KPCN checkpoint; OIDN runs oidn:NETWORK, a fine-tune of one or a .tza")
    net = OidnNet(name)
    net.load_state_dict(ckpt["state_dict"])
    return network_of(net)


def network_of(net: OidnNet) -> OIDNNetwork:
    """A trained ``OidnNet`` (its U-Net, no prefilters) as the OIDN network OIDN runs."""
    return OIDNNetwork(NETWORKS[net.name], net.unet)


def oidn_model(source: str) -> OIDNModel:
    """``oidn_network(source)`` as OIDN runs it (a ``.tza`` file as it is)."""
    if source.endswith(".tza"):
        return load_model(source)
    return from_network(oidn_network(source), source if source.startswith(OIDN_PREFIX) else Path(source).name)
