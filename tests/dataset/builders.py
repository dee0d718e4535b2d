"""A build process for the concurrency test: it builds each store path it is sent, together with
its twin (both wait at a barrier first), and reports "ok", the build's refusal (StoreError) or
any other exception it raised."""
from __future__ import annotations

import multiprocessing


def build_each(cfg_json: str, barrier, jobs: multiprocessing.Queue, results: multiprocessing.Queue) -> None:
    """Until ``jobs`` yields None: wait at ``barrier``, build the store path received, put
    (path, "ok" or the StoreError message or "crashed: TYPE: message") on ``results``."""
    from pipeline.core.threads import configure_openmp

    configure_openmp()
    from pipeline.dataset import build_dataset
    from pipeline.store import StoreError
    from schemas.run import DatasetConfig

    cfg = DatasetConfig.model_validate_json(cfg_json)
    results.put(("ready", "ok"))
    for path in iter(jobs.get, None):
        barrier.wait()
        try:
            build_dataset(path, cfg)
            results.put((path, "ok"))
        except StoreError as exc:
            results.put((path, str(exc)))
        except Exception as exc:  # noqa: BLE001 - reported to the test, which fails on it
            results.put((path, f"crashed: {type(exc).__name__}: {exc}"))
