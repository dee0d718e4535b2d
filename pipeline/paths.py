"""Where one run's outputs live: WORK_DIR/NAME/{dataset.zarr, patches.zarr, model/, report/}."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from schemas.run import RunView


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
