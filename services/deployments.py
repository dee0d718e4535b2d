"""The deployments `mcdp serve` registers: which flow, which work pool, which schedule."""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Literal

from schemas.run import RunConfig

Pool = Literal["cpu", "gpu"]
#: Work pool names by kind; CPU workers poll the first, GPU workers the second.
POOLS: dict[str, str] = {"cpu": "mcdp-cpu", "gpu": "mcdp-gpu"}
NIGHTLY_CRON = "0 2 * * *"
TRAINING_CRON = "0 0 * * *"
DEFAULT_DEPLOYMENT = "full-pipeline"
#: Heartbeat interval of every flow-run process a worker starts (Prefect's minimum).
HEARTBEAT_S = 30
#: A flow run is marked Crashed after this long without a heartbeat (its worker died).
ZOMBIE_AFTER_S = 90
#: Times a crashed run of a resumable deployment is put back in the queue.
RESUBMISSIONS = 3


@dataclass(frozen=True)
class DeploymentSpec:
    name: str
    entrypoint: str  #: module:function of the flow
    pool: Pool | Literal["render"]  #: "render": the pool chosen for rendering (`--render-pool`)
    description: str
    schedule: Literal["nightly", "training"] | None = None  #: which cron option schedules it
    resumable: bool = False  #: a re-run continues where a crashed one stopped: resubmitted after a crash

    def flow(self):
        """The Prefect flow object (imports the flow module)."""
        module, attr = self.entrypoint.split(":")
        return getattr(importlib.import_module(module), attr)

    @property
    def flow_name(self) -> str:
        return self.flow().name

    @property
    def full_name(self) -> str:
        """``flow-name/deployment-name``, as ``run_deployment`` wants it."""
        return f"{self.flow_name}/{self.name}"


DEPLOYMENTS: dict[str, DeploymentSpec] = {d.name: d for d in (
    DeploymentSpec("generate-dataset", "pipeline.flows.dataset:generate_dataset", "render",
                   "Render every missing item of the run's dataset store (resumes).", resumable=True),
    DeploymentSpec("render-references", "pipeline.flows.references:render_references", "render",
                   "Render the store's reference images (with their items).", resumable=True),
    DeploymentSpec("extract-patches", "pipeline.flows.patches:extract_patches", "cpu",
                   "Augmented training patches from the store's training items."),
    DeploymentSpec("train", "pipeline.flows.training:train_model", "gpu",
                   "Train the configured KPCN denoiser on the patch store."),
    DeploymentSpec("scheduled-training", "pipeline.flows.training:train_on_newest", "gpu",
                   "Patches and training from the newest complete dataset (default 00:00 UTC).",
                   schedule="training"),
    DeploymentSpec("evaluate", "pipeline.flows.evaluation:evaluate_model", "cpu",
                   "Evaluate a checkpoint on the held-out items: HTML + JSON report."),
    DeploymentSpec("nightly-evaluation", "pipeline.flows.evaluation:nightly_evaluation", "cpu",
                   "The newest model on the fixed validation set, appended to the nightly history "
                   "(default 02:00 UTC).", schedule="nightly"),
    DeploymentSpec("denoise-store", "pipeline.flows.denoise:denoise_store", "gpu",
                   "Denoise every complete item of a store with a trained model (EXR out)."),
    DeploymentSpec("full-pipeline", "pipeline.flows.pipeline:run_pipeline", "gpu",
                   "Dataset -> patches -> training -> evaluation."),
)}


def lookup(name: str) -> DeploymentSpec:
    """The deployment called ``name`` (short name or ``flow/deployment``); KeyError naming the
    known ones otherwise."""
    short = name.rsplit("/", 1)[-1]
    if short not in DEPLOYMENTS:
        raise KeyError(f"no deployment {name!r}; known: {', '.join(DEPLOYMENTS)}")
    return DEPLOYMENTS[short]


def pool_of(spec: DeploymentSpec, render_pool: Pool) -> str:
    return POOLS[render_pool if spec.pool == "render" else spec.pool]


async def build(defaults: RunConfig | None, *, render_pool: Pool = "cpu", nightly_cron: str = NIGHTLY_CRON,
                training_cron: str = TRAINING_CRON, schedules: bool = False,
                working_dir: str) -> list[tuple[DeploymentSpec, Any]]:
    """(spec, RunnerDeployment) for every entry of ``DEPLOYMENTS``: module entrypoints (the project
    is installed where workers run), typed parameter forms whose ``config`` (where the flow has
    one: the sections it uses) defaults to what ``defaults`` sets of them
    (``services.served.served_config``), parameter schemas enforced by the server, flow runs
    started in ``working_dir``. The schedules are active with ``schedules``, else paused."""
    from prefect.deployments.runner import EntrypointType
    from prefect.schedules import Cron

    from services.served import config_view, served_config

    crons = {"nightly": nightly_cron, "training": training_cron}
    out = []
    for spec in DEPLOYMENTS.values():
        flow = spec.flow()
        view = config_view(flow)
        params = {"config": served_config(defaults, view)} if defaults is not None and view else {}
        schedule = (Cron(crons[spec.schedule], timezone="UTC", active=schedules, slug=spec.schedule)
                    if spec.schedule else None)
        out.append((spec, await flow.ato_deployment(
            name=spec.name, description=spec.description, parameters=params,
            schedules=[schedule] if schedule else None, tags=["mcdp"],
            work_pool_name=pool_of(spec, render_pool), job_variables={"working_dir": working_dir},
            entrypoint_type=EntrypointType.MODULE_PATH, enforce_parameter_schema=True)))
    return out
