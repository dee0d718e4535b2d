"""OIDN's trained networks a pipeline model can start from (``training.init_from: oidn:NAME``),
named as OIDN names their weights (``rt_hdr_alb_nrm``, ...): the HDR ray-tracing filter's U-Nets
for each input set, in the sizes OIDN ships. The names are vocabulary only: the weights are read
from the installed OIDN library at run time (``pipeline.oidn``).
"""
from __future__ import annotations

from dataclasses import dataclass

#: init_from prefix that names an OIDN network instead of a checkpoint file.
OIDN_PREFIX = "oidn:"
#: OIDN input set -> the pipeline buffers (name -> (H, W, 3)) the network reads, in channel order.
INPUT_SETS: dict[str, tuple[str, ...]] = {
    "color": ("color",),
    "albedo": ("color", "albedo"),
    "albedo_normal": ("color", "albedo", "normal"),
    "clean_aux": ("color", "albedo", "normal"),
}
#: OIDN's weight-name stem of each input set (HDR).
_STEMS = {"color": "rt_hdr", "albedo": "rt_hdr_alb", "albedo_normal": "rt_hdr_alb_nrm",
          "clean_aux": "rt_hdr_calb_cnrm"}
#: Sizes OIDN ships per input set (only the clean-aux pipeline has a large HDR network).
_SIZES = {"color": ("small", "default"), "albedo": ("small", "default"), "albedo_normal": ("small", "default"),
          "clean_aux": ("small", "default", "large")}


@dataclass(frozen=True)
class OidnNetwork:
    """An OIDN HDR network: its ``inputs`` (an ``INPUT_SETS`` key) and U-Net ``size``
    ('small', 'default', 'large')."""

    inputs: str
    size: str

    @property
    def buffers(self) -> tuple[str, ...]:
        return INPUT_SETS[self.inputs]

    @property
    def clean_aux(self) -> bool:
        """Whether the network expects noise-free albedo and normal (OIDN's ``cleanAux``)."""
        return self.inputs == "clean_aux"


#: Network name (OIDN's) -> what it reads and its size.
OIDN_NETWORKS: dict[str, OidnNetwork] = {
    _STEMS[inputs] + ("" if size == "default" else f"_{size}"): OidnNetwork(inputs, size)
    for inputs in INPUT_SETS for size in _SIZES[inputs]
}
#: The network ``make demo`` fine-tunes: colour + albedo + normal, default size.
DEFAULT_NETWORK = "rt_hdr_alb_nrm"


def oidn_network_of(init_from: str | None) -> str | None:
    """The network name of an ``init_from`` of the form 'oidn:NAME' (None for a checkpoint
    path or None); a ValueError names the valid networks for an unknown NAME."""
    if init_from is None or not init_from.startswith(OIDN_PREFIX):
        return None
    name = init_from.removeprefix(OIDN_PREFIX)
    if name not in OIDN_NETWORKS:
        valid = ", ".join(OIDN_PREFIX + n for n in OIDN_NETWORKS)
        raise ValueError(f"unknown OIDN network {name!r}; valid: {valid}")
    return name
