"""`python -m pipeline.dataset CONFIG [STORE]`: render a run config's dataset serially, without
Prefect (a worker-less fallback and what the crash tests kill)."""
from __future__ import annotations

import sys

from pipeline.dataset import build_dataset
from pipeline.paths import RunPaths
from pipeline.store import StoreError
from schemas.io import SpecError, load
from schemas.run import RunConfig


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    try:
        cfg = load(argv[0], RunConfig)
        print(build_dataset(argv[1] if len(argv) > 1 else RunPaths.of(cfg).store, cfg.dataset))
    except (SpecError, StoreError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
