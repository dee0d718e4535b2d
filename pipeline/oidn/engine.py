"""An OIDN model as OIDN runs it: TZA blobs handed to OIDN's own filter (``runtime``).

``OIDNModel`` is the main network's blob with its input slots, plus the blobs of the prefilters
that clean a clean-aux model's albedo and normal first. ``load_model`` resolves what a user
names: ``oidn:<network>`` (OIDN's stock network from the installed library, with OIDN's
prefilters for a clean-aux one), an OIDN-family checkpoint (``.pt``, ``checkpoint``) or a
``.tza`` file (its inputs follow from its first layer: 3 colour, 6 + albedo, 9 + albedo + normal;
``NAME.albedo.tza`` / ``NAME.normal.tza`` beside it are its prefilters, as ``export_files`` writes
them). Colour is HDR (linear, any range) unless the network is one of OIDN's LDR ones.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.oidn.denoiser import OIDNNetwork
from pipeline.oidn.network import size_of, to_weights
from pipeline.oidn.runtime import run_filter
from pipeline.oidn.tza import read_tza, write_tza
from pipeline.oidn.weights import NETWORKS
from schemas.oidn import INPUT_SETS

STOCK_PREFIX = "oidn:"
PREFILTER_SLOTS = ("albedo", "normal")
_SLOTS_BY_CHANNELS = {3 * len(INPUT_SETS[s]): INPUT_SETS[s] for s in ("color", "albedo", "albedo_normal")}


class OIDNModelError(ValueError):
    """A model name or file that cannot be run by OIDN (names it and the fix)."""


@dataclass(frozen=True)
class OIDNModel:
    """``blob``: the main network's TZA; ``slots``: the images it takes; ``prefilters``: slot ->
    TZA of the network run on that image first (its output is passed with ``cleanAux``)."""

    label: str
    blob: bytes
    slots: tuple[str, ...]
    hdr: bool = True
    clean_aux: bool = False
    prefilters: dict[str, bytes] = field(default_factory=dict)

    def denoise(self, images: dict[str, np.ndarray], quality: str = "high", threads: int = 0) -> np.ndarray:
        """OIDN's filter with these weights on ``images`` slot -> (H, W, 3) float32 linear (the
        ``slots``; others are ignored) at ``quality`` on ``threads`` CPU threads (0: all the
        process may use). Returns (H, W, 3) float32."""
        missing = [slot for slot in self.slots if slot not in images]
        if missing:
            raise OIDNModelError(f"{self.label} needs {', '.join(self.slots)}: pass {', '.join(missing)} too")
        inputs = {slot: images[slot] for slot in self.slots}
        for slot, blob in self.prefilters.items():
            inputs[slot] = run_filter({slot: inputs[slot]}, quality, threads, blob)
        return run_filter(inputs, quality, threads, self.blob, hdr=self.hdr,
                          cleanAux=self.clean_aux or bool(self.prefilters))


def export_blobs(network: OIDNNetwork) -> dict[str, bytes]:
    """TZA blobs of ``network``: '' -> the main network, 'albedo' / 'normal' -> its prefilters."""
    return {"": write_tza(to_weights(network.model)),
            **{slot: write_tza(to_weights(net.model)) for slot, net in network.prefilters.items()}}


def from_network(network: OIDNNetwork, label: str) -> OIDNModel:
    """``network`` (torch) as OIDN runs it, under ``label``."""
    blobs = export_blobs(network)
    spec = network.spec
    return OIDNModel(label, blobs.pop(""), spec.buffers, spec.hdr, spec.clean_aux, blobs)


def export_files(network: OIDNNetwork, out: Path) -> list[Path]:
    """Paths of ``network``'s TZA files for ``out`` (``NAME.tza``): ``out`` itself, then
    ``NAME.albedo.tza`` / ``NAME.normal.tza`` for its prefilters, in ``export_blobs`` order."""
    return [out if not slot else out.with_name(f"{out.stem}.{slot}.tza") for slot in export_blobs(network)]


def _from_tza(path: Path) -> OIDNModel:
    try:
        blob = path.read_bytes()
        channels, _ = size_of(read_tza(blob))
        prefilters = {slot: p.read_bytes() for slot in PREFILTER_SLOTS
                      if (p := path.with_name(f"{path.stem}.{slot}.tza")).is_file()}
    except (OSError, ValueError) as exc:
        raise OIDNModelError(f"--model: cannot use {path} as OIDN weights: {exc}") from None
    if channels not in _SLOTS_BY_CHANNELS:
        raise OIDNModelError(f"--model: {path} takes {channels} input channels; OIDN's RT filter takes 3, 6 or 9")
    return OIDNModel(path.name, blob, _SLOTS_BY_CHANNELS[channels], prefilters=prefilters)


def load_network(source: str) -> OIDNNetwork:
    """The torch network ``source`` names: ``oidn:<network>`` or an OIDN-family checkpoint path."""
    from pipeline.oidn.checkpoint import load_oidn_network

    if source.startswith(STOCK_PREFIX):
        name = source[len(STOCK_PREFIX):]
        if name not in NETWORKS:
            raise OIDNModelError(f"unknown OIDN network {name!r}; choose oidn:<one of {', '.join(NETWORKS)}>")
        return OIDNNetwork.stock(name, prefilter=True)
    return load_oidn_network(source)


def load_model(source: str) -> OIDNModel:
    """The model ``source`` names (see the module doc), ready for OIDN."""
    if source.endswith(".tza"):
        return _from_tza(Path(source))
    return from_network(load_network(source), Path(source).name if not source.startswith(STOCK_PREFIX) else source)
