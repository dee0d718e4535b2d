"""Methods that are one method: modes whose outputs agree on every input (e.g. OIDN's balanced and
high qualities, which run the same network on a CPU), so the report shows them once."""
from __future__ import annotations

import numpy as np

#: Outputs agree when ``np.allclose`` with these tolerances (NaN equal to NaN).
RTOL, ATOL = 1e-6, 1e-7


class IdenticalOutputs:
    """Which of ``names`` produced the same output on every input given to ``observe``."""

    def __init__(self, names: list[str]):
        self.names = list(names)
        self._same = {(a, b) for i, a in enumerate(self.names) for b in self.names[i + 1:]}

    def observe(self, outputs: dict[str, np.ndarray]) -> None:
        """One input's outputs, method name -> (H, W, 3); a method absent here (it did not run)
        agrees only with methods also absent."""
        for a, b in list(self._same):
            x, y = outputs.get(a), outputs.get(b)
            if (x is None) != (y is None) or (x is not None and not _agree(x, y)):
                self._same.discard((a, b))

    def groups(self) -> dict[str, list[str]]:
        """Name -> the later names identical to it, for every name that is not itself identical to
        an earlier one (the name that stands for the group), in ``names`` order."""
        out: dict[str, list[str]] = {}
        for b in self.names:
            first = next((a for a in out if (a, b) in self._same), None)
            if first is None:
                out[b] = []
            else:
                out[first].append(b)
        return out


def _agree(x: np.ndarray, y: np.ndarray) -> bool:
    x, y = np.asarray(x), np.asarray(y)
    return x.shape == y.shape and bool(np.allclose(x, y, rtol=RTOL, atol=ATOL, equal_nan=True))
