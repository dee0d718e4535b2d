"""`python -m pipeline.dataset CONFIG [STORE]`: render a run config's dataset serially, without
Prefect (a worker-less fallback and what the crash tests kill). Bad input (config, store, scene)
and unwritable targets exit 2 with one line."""
from __future__ import annotations

import sys

from pipeline.core.errors import input_error_line
from pipeline.dataset import build_dataset
from pipeline.paths import RunPaths
from schemas.io import load
from schemas.run import RunConfig


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    try:
        cfg = load(argv[0], RunConfig)
        print(build_dataset(argv[1] if len(argv) > 1 else RunPaths.of(cfg).store, cfg.dataset))
    except Exception as exc:
        line = input_error_line(exc)
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
