"""`python -m pipeline.dataset CONFIG [STORE] [--splits train,validation]`: render a run config's
dataset serially, without Prefect (a worker-less fallback and what the crash tests kill), every
split or those named. Bad input (config, store, scene, split) and unwritable targets exit 2 with
one line."""
from __future__ import annotations

import sys

from pipeline.core.errors import input_error_line
from pipeline.dataset import build_dataset
from pipeline.paths import RunPaths
from schemas.io import load
from schemas.run import SPLITS, RunConfig


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    splits: tuple[str, ...] = SPLITS
    if "--splits" in argv:
        at = argv.index("--splits")
        splits, argv = tuple(argv[at + 1].split(",")) if at + 1 < len(argv) else (), argv[:at] + argv[at + 2:]
        if not splits or not set(splits) <= set(SPLITS):
            print(f"error: --splits: give a comma-separated subset of {','.join(SPLITS)}", file=sys.stderr)
            return 2
    try:
        cfg = load(argv[0], RunConfig)
        store = argv[1] if len(argv) > 1 else RunPaths.of(cfg).store
        print(build_dataset(store, cfg.dataset, splits=splits))
    except Exception as exc:
        line = input_error_line(exc)
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
