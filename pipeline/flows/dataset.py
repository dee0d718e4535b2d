"""Flow ``generate-dataset``: one task per missing item, with retries; re-running resumes.

At most as many render tasks are submitted as can render at once (a window), so a task run the
UI shows Running is rendering and its duration is its render time. Without a Dask cluster the
items render on ``workers`` local processes (``pipeline.dataset.workers``; default 1: in the
flow's process, whose renderer uses every core); with ``MCDP_DASK_ADDRESS`` set they run on that cluster, and
with a CUDA variant each needs a Dask ``GPU`` resource and a slot of the ``gpu`` concurrency
limit."""
from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from typing import Annotated

from prefect import flow, task
from prefect.futures import PrefectFuture, as_completed
from pydantic.json_schema import SkipJsonSchema

from pipeline.core.errors import input_error_line
from pipeline.dataset import PlannedItem, build_dataset, open_store
from pipeline.dataset import workers as render_workers
from pipeline.flows.scaling import dask_address, gpu_placement, gpu_slot, is_cuda, task_runner
from pipeline.paths import RunPaths
from schemas.io import REPO, load, space_file
from schemas.run import SPLITS, DatasetConfig, DatasetRun, Split
from schemas.spec import PerturbationSpace

#: Render tasks in flight on a Dask cluster (its workers pull them as they free up).
DASK_WINDOW = 64


def retry_unless_input_error(task, task_run, state) -> bool:
    """Retry a failed render (a worker that died, a passing fault) unless it failed on input the
    user must fix (``pipeline.core.errors``): that fails again, and its one line should reach
    the run at once."""
    try:
        state.result()
    except Exception as exc:  # noqa: BLE001 - the render's own failure, whatever it is
        return input_error_line(exc) is None
    return True


@task(retries=2, retry_delay_seconds=1, retry_condition_fn=retry_unless_input_error,
      task_run_name="render-{kind}-{item.index}")
def render_item_task(store_path: str, cfg: DatasetConfig, item: PlannedItem, gpu: bool = False,
                     kind: str = "item") -> int:
    with gpu_slot(gpu):
        render_workers.render(store_path, cfg, item)
    return item.index


def _loaded(cfg: DatasetConfig) -> DatasetConfig:
    """``cfg`` with every space given by name or path (a form's choice: a built-in scene's name,
    an absolute or a repository-relative path) loaded where the flow runs."""
    spaces = [e if isinstance(e.space, PerturbationSpace)
              else e.model_copy(update={"space": load(space_file(e.space, REPO), PerturbationSpace)})
              for e in cfg.spaces]
    return cfg.model_copy(update={"spaces": spaces})


def _windowed(window: int, gpu: bool, kind: str):
    """An item runner submitting at most ``window`` render tasks (``render-KIND-N``) at a time."""
    def run(path: str, cfg: DatasetConfig, items: list[PlannedItem]) -> Iterator[int]:
        pending, running = deque(items), set[PrefectFuture]()
        while pending or running:
            with gpu_placement(gpu):
                while pending and len(running) < window:
                    running.add(render_item_task.submit(path, cfg, pending.popleft(), gpu, kind))
            done = next(as_completed(list(running)))
            running.discard(done)
            yield done.result()

    return run


@flow(name="generate-dataset", log_prints=True, task_runner=task_runner())
def generate_dataset(config: DatasetRun, store_path: str | None = None, workers: int | None = None,
                     splits: Annotated[list[Split] | None, SkipJsonSchema()] = None) -> str:
    """Render every missing item of ``config.dataset`` in ``splits`` (default: all; set by the
    flows that need only some, never on the form) into the store (default
    WORK_DIR/NAME/dataset.zarr, or any fsspec URL) on ``workers`` local processes (default:
    ``$MCDP_RENDER_WORKERS``, else 1; always 1 with a CUDA variant or a Dask cluster); returns
    its path."""
    return render_store(store_path or RunPaths.of(config).store, _loaded(config.dataset), "item", workers,
                        tuple(splits or SPLITS))


def render_store(path: str, cfg: DatasetConfig, kind: str = "item", workers: int | None = None,
                 splits: tuple[Split, ...] = SPLITS) -> str:
    """Render every missing item of ``cfg`` in ``splits`` into the store at ``path`` as
    ``render-KIND-N`` tasks (the step ``render`` of ``pipeline.flows.compose``), on ``workers``
    local processes (as ``generate_dataset``); returns the path."""
    gpu = is_cuda(str(open_store(path, cfg).attrs["variant"]))
    local = 1 if gpu or dask_address() else (workers or render_workers.default_workers())
    with render_workers.local_workers(local) as window:
        return build_dataset(path, cfg, _windowed(DASK_WINDOW if dask_address() else window, gpu, kind), splits)
