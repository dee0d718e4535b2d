"""OIDN's trained networks, named as OIDN names their weights (``rt_hdr_alb_nrm``, ...): the one
table of every network the installed OIDN ships (``OIDN_NETWORKS``: what each reads, its U-Net
size, whether its colour is HDR, the quality at which OIDN's RT filter runs it), and the HDR
ray-tracing networks a pipeline model can start from (``TRAINABLE_NETWORKS``, ``training.init_from:
oidn:NAME``). The names are vocabulary only: the weights are read from the installed OIDN library
at run time (``pipeline.oidn.weights``).
"""
from __future__ import annotations

from dataclasses import dataclass

#: init_from prefix that names an OIDN network instead of a checkpoint file.
OIDN_PREFIX = "oidn:"
#: OIDN input set -> the pipeline buffers (name -> (H, W, 3)) the network reads, in channel order
#: (OIDN's filter image slots): the RT filter's colour sets, and the networks that prefilter an
#: auxiliary image for the clean-aux set.
INPUT_SETS: dict[str, tuple[str, ...]] = {
    "color": ("color",),
    "albedo": ("color", "albedo"),
    "albedo_normal": ("color", "albedo", "normal"),
    "clean_aux": ("color", "albedo", "normal"),
    "prefilter_albedo": ("albedo",),
    "prefilter_normal": ("normal",),
}
#: The RT filter's input sets whose networks denoise colour (the others clean an auxiliary image).
COLOR_SETS = ("color", "albedo", "albedo_normal", "clean_aux")


@dataclass(frozen=True)
class OidnNetwork:
    """One network OIDN ships: its weight file's ``name``, its ``inputs`` (an ``INPUT_SETS``
    key), its U-Net ``size`` ('small', 'default', 'large') and whether its colour is ``hdr``."""

    name: str
    inputs: str
    size: str
    hdr: bool = True

    @property
    def buffers(self) -> tuple[str, ...]:
        """The images it reads, in channel order (OIDN's filter slots)."""
        return INPUT_SETS[self.inputs]

    @property
    def in_channels(self) -> int:
        return 3 * len(self.buffers)

    @property
    def clean_aux(self) -> bool:
        """Whether the network expects noise-free albedo and normal (OIDN's ``cleanAux``)."""
        return self.inputs == "clean_aux"

    @property
    def quality(self) -> str:
        """The RT filter quality that runs this size: fast the small one, high the large one
        (or the default one where there is no large), balanced the default one beside a large."""
        has_large = any(n.size == "large" and n.inputs == self.inputs and n.hdr == self.hdr
                        for n in OIDN_NETWORKS.values())
        return {"small": "fast", "large": "high"}.get(self.size, "balanced" if has_large else "high")


def _family(stem: str, inputs: str, sizes: tuple[str, ...], hdr: bool = True) -> list[OidnNetwork]:
    suffix = {"small": "_small", "default": "", "large": "_large"}
    return [OidnNetwork(stem + suffix[size], inputs, size, hdr) for size in sizes]


def _registry() -> dict[str, OidnNetwork]:
    nets = []
    for dyn, hdr in (("hdr", True), ("ldr", False)):
        nets += _family(f"rt_{dyn}", "color", ("small", "default"), hdr)
        nets += _family(f"rt_{dyn}_alb", "albedo", ("small", "default"), hdr)
        nets += _family(f"rt_{dyn}_alb_nrm", "albedo_normal", ("small", "default"), hdr)
        nets += _family(f"rt_{dyn}_calb_cnrm", "clean_aux", ("small", "default", "large")[:3 if hdr else 2], hdr)
    nets += _family("rt_alb", "prefilter_albedo", ("default", "large"), False)
    nets += _family("rt_nrm", "prefilter_normal", ("default", "large"), False)
    return {n.name: n for n in nets}


#: Every RT network the installed OIDN library ships (the two RTLightmap ones aside), by name.
OIDN_NETWORKS: dict[str, OidnNetwork] = _registry()
#: The networks training may start from: HDR colour denoisers (``training.init_from: oidn:NAME``).
TRAINABLE_NETWORKS: dict[str, OidnNetwork] = {n: s for n, s in OIDN_NETWORKS.items()
                                              if s.hdr and s.inputs in COLOR_SETS}
#: The network ``make demo`` fine-tunes: colour + albedo + normal, default size.
DEFAULT_NETWORK = "rt_hdr_alb_nrm"


def oidn_network_of(init_from: str | None) -> str | None:
    """The network name of an ``init_from`` of the form 'oidn:NAME' (None for a checkpoint
    path or None); a ValueError names the valid networks for an unknown NAME."""
    if init_from is None or not init_from.startswith(OIDN_PREFIX):
        return None
    name = init_from.removeprefix(OIDN_PREFIX)
    if name not in TRAINABLE_NETWORKS:
        valid = ", ".join(OIDN_PREFIX + n for n in TRAINABLE_NETWORKS)
        raise ValueError(f"unknown OIDN network {name!r}; valid: {valid}")
    return name
