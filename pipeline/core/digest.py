"""The digest of a checkpoint: SHA-256 over its whole content, every tensor's name, dtype, shape
and bytes and every plain value, in key order. Any format of named tensors (torch checkpoints,
OIDN weights read into arrays) gets the same kind of digest, so a card can vouch for a file and a
file for itself: a changed byte in a weight, a statistic or the config changes the digest."""
from __future__ import annotations

import hashlib
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

#: Plain value types a checkpoint may hold besides tensors and containers.
_PLAIN = (str, int, float, bool, type(None))


def _feed(h: hashlib._Hash, value: Any) -> None:
    """Feed ``value`` into ``h`` unambiguously (every item is tagged with its kind and length)."""
    if isinstance(value, torch.Tensor):
        t = value.detach().cpu().contiguous()
        _feed(h, ("tensor", str(t.dtype), list(t.shape)))
        h.update(t.reshape(-1).view(torch.uint8).numpy().data if t.numel() else b"")
    elif isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        _feed(h, ("array", a.dtype.str, list(a.shape)))
        h.update(a.view(np.uint8).data if a.size else b"")
    elif isinstance(value, Mapping):
        keys = sorted(value, key=repr)
        h.update(f"dict{len(keys)}:".encode())
        for key in keys:
            _feed(h, key)
            _feed(h, value[key])
    elif isinstance(value, list | tuple | torch.Size):
        h.update(f"{type(value).__name__}{len(value)}:".encode())
        for v in value:
            _feed(h, v)
    elif isinstance(value, _PLAIN):
        text = f"{type(value).__name__}:{value!r}".encode()
        h.update(f"{len(text)}:".encode() + text)
    else:
        raise TypeError(f"a {type(value).__name__} has no digest (checkpoints hold tensors, arrays, dicts, lists "
                        "and plain values)")


def content_digest(content: Mapping[str, Any]) -> str:
    """Hex SHA-256 of ``content`` (a checkpoint dict: tensors, numpy arrays, dicts, lists and
    plain values, nested); TypeError for any other value."""
    h = hashlib.sha256()
    _feed(h, content)
    return h.hexdigest()
