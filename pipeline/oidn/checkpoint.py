"""OIDN-family checkpoints: an OIDN network (stock or fine-tuned) saved with what it is.

A ``torch.save`` dict of plain types (loadable with ``weights_only=True``), format version 1:

- ``format``: ``"mcdp-oidn"`` (tells it from a KPCN checkpoint, ``pipeline.train.checkpoint``);
- ``version``: 1;
- ``network``: the OIDN network it is or was fine-tuned from (a ``weights.NETWORKS`` key, e.g.
  ``rt_hdr_alb_nrm``), which fixes its U-Net size, input set and transfer;
- ``inputs``: its input set (``NETWORKS[network].inputs``, stored for readers without OIDN);
- ``weights``: OIDN tensor name -> float32 tensor (``network.to_weights``);
- ``prefilters``: slot ('albedo', 'normal') -> {``network``, ``weights``}: the networks that clean
  a clean-aux network's auxiliaries first (empty otherwise);
- ``notice``: the Apache-2.0 notice of OIDN's weights (``NOTICE``), kept with every derivative;
- ``steps``: fine-tuning steps (0 for stock weights); ``extra``: the training summary (free-form
  plain values: the training code adds its fields there);
- ``digest``: ``pipeline.core.digest.content_digest`` of everything else.
"""
from __future__ import annotations

from pathlib import Path

import torch

from pipeline.core.atomic import atomic_path
from pipeline.core.digest import content_digest
from pipeline.oidn.denoiser import OIDNNetwork
from pipeline.oidn.network import from_weights, to_weights
from pipeline.oidn.weights import NETWORKS

FORMAT = "mcdp-oidn"
VERSION = 1
DIGEST_KEY = "digest"
NOTICE = """\
This model is derived from the trained weights of Intel(R) Open Image Denoise
(https://github.com/RenderKit/oidn, weights: https://github.com/RenderKit/oidn-weights),
Copyright 2018 Intel Corporation, licensed under the Apache License, Version 2.0
(http://www.apache.org/licenses/LICENSE-2.0). The weights were modified (fine-tuned) by
mc-denoise-pipeline. Distributed on an "AS IS" BASIS, WITHOUT WARRANTIES OR CONDITIONS OF ANY
KIND, either express or implied. See the License for the specific language governing permissions
and limitations under the License.
"""


class OIDNCheckpointError(ValueError):
    """A file that is not an OIDN-family checkpoint this code can use (names the path and why)."""


def _weights(network: OIDNNetwork) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(v) for k, v in to_weights(network.model).items()}


def save_oidn_checkpoint(path: str | Path, network: OIDNNetwork, steps: int = 0, extra: dict | None = None) -> None:
    """Write ``network`` (with its prefilters) as an OIDN-family checkpoint at ``path``, atomically."""
    payload = {"format": FORMAT, "version": VERSION, "network": network.spec.name, "inputs": network.spec.inputs,
               "weights": _weights(network),
               "prefilters": {slot: {"network": net.spec.name, "weights": _weights(net)}
                              for slot, net in network.prefilters.items()},
               "notice": NOTICE, "steps": int(steps), "extra": extra or {}}
    payload[DIGEST_KEY] = content_digest(payload)
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def is_oidn_checkpoint(path: str | Path) -> bool:
    """Whether ``path`` is a torch file holding an OIDN-family checkpoint (of any version)."""
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - not a torch file, damaged, a pickle payload: not ours
        return False
    return isinstance(ckpt, dict) and ckpt.get("format") == FORMAT


def read_oidn_checkpoint(path: str | Path) -> dict:
    """The checkpoint dict, checked (format, version, digest, network name and input set,
    tensors, notice); an OIDNCheckpointError names the path and the problem."""
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - whatever a damaged file makes torch raise
        raise OIDNCheckpointError(f"{path}: not a torch checkpoint ({type(exc).__name__})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise OIDNCheckpointError(f"{path}: not an OIDN-family checkpoint (format {FORMAT!r})")
    if ckpt.get("version") != VERSION:
        raise OIDNCheckpointError(f"{path}: OIDN checkpoint version {ckpt.get('version')!r:.20}, this code reads "
                                  f"{VERSION}")
    if ckpt.get(DIGEST_KEY) != content_digest({k: v for k, v in ckpt.items() if k != DIGEST_KEY}):
        raise OIDNCheckpointError(f"{path}: its content does not match its digest (altered or damaged); use an "
                                  "intact copy")
    name = ckpt.get("network")
    if name not in NETWORKS or ckpt.get("inputs") != NETWORKS[name].inputs:
        raise OIDNCheckpointError(f"{path}: network {name!r} with inputs {ckpt.get('inputs')!r} is not one of "
                                  f"OIDN's ({', '.join(NETWORKS)})")
    if not ckpt.get("notice"):
        raise OIDNCheckpointError(f"{path}: the Apache-2.0 notice of OIDN's weights is missing; keep it")
    return ckpt


def _network(path: str | Path, name: str, weights: dict, prefilters: dict | None = None) -> OIDNNetwork:
    try:
        model = from_weights({k: v.numpy() for k, v in weights.items()})
        return OIDNNetwork(NETWORKS[name], model, prefilters)
    except (ValueError, AttributeError) as exc:
        raise OIDNCheckpointError(f"{path}: its weights do not fit {name}: {exc}") from None


def load_oidn_network(path: str | Path) -> OIDNNetwork:
    """The ``OIDNNetwork`` saved at ``path`` (CPU; move it with ``.to``)."""
    ckpt = read_oidn_checkpoint(path)
    prefilters = {slot: _network(path, p["network"], p["weights"]) for slot, p in ckpt["prefilters"].items()}
    return _network(path, ckpt["network"], ckpt["weights"], prefilters)
