"""Where things are: the repository's own folders (shipped configs and models) and one run's
outputs, WORK_DIR/NAME/{dataset.zarr, patches.zarr, model/, report/}.

Input paths in a loaded config are absolute or repository-relative (``schemas.io.load``);
``schemas.io.repo_path`` turns either into a path here.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from schemas.io import CONFIGS_DIR, REPO
from schemas.run import RunView

#: ``CONFIGS_DIR`` (defined beside the config loader, which reads it): the shipped run configs
#: and the built-in scenes' perturbation spaces (``perturbations/``).
__all__ = ["CONFIGS_DIR", "MODELS_DIR", "RunPaths"]
#: The shipped library models, each with its JSON card.
MODELS_DIR = REPO / "models"


@dataclass(frozen=True)
class RunPaths:
    root: Path

    @classmethod
    def of(cls, config: RunView) -> RunPaths:
        """The outputs of the run ``config`` (a run config or a view of one) describes."""
        return cls(Path(config.work_dir) / config.name)

    @property
    def store(self) -> str:
        return str(self.root / "dataset.zarr")

    @property
    def patches(self) -> str:
        return str(self.root / "patches.zarr")

    @property
    def model_dir(self) -> str:
        return str(self.root / "model")

    @property
    def report_dir(self) -> str:
        return str(self.root / "report")

    @property
    def denoised_dir(self) -> str:
        return str(self.root / "denoised")

    @property
    def prefect_home(self) -> str:
        return str(self.root.parent / ".prefect")
