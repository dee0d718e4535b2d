"""`mcdp references`: plan reference images before rendering them (wired in by ``register``).

Human output goes to stderr; the last stdout line is one JSON object.
"""
from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from services.console import err, fail, load_spec

#: Threshold used when neither the option nor the config's ``render.reference`` sets one.
DEFAULT_THRESHOLD = 1e-3


def _targets(model, spec: Path):
    """(space, render settings, [(index, split)]) of a perturbation space or run config."""
    from pipeline.dataset import plan_items
    from schemas.render import RenderSettings
    from schemas.run import RunConfig
    from schemas.spec import PerturbationSpace

    if isinstance(model, PerturbationSpace):
        return model, RenderSettings(), [(i, "train") for i in range(model.count)]
    if isinstance(model, RunConfig):
        return model.dataset.space, model.dataset.render, plan_items(model.dataset)
    fail(f"{spec}: kind: needs a perturbation_space or run_config (got {model.kind})")


def register(app: typer.Typer) -> None:
    """Add the ``references`` command group (``references plan``) to ``app``."""
    group = typer.Typer(help="Reference images: spp, estimated relMSE and cost per item.", no_args_is_help=True)

    @group.command("plan")
    def plan(
        spec: Path = typer.Argument(..., help="perturbation space or run config (YAML/JSON)"),
        threshold: float | None = typer.Option(None, "--threshold", min=1e-12,
                                               help="target relMSE (default: the config's, else 1e-3)"),
        max_spp: int | None = typer.Option(None, "--max-spp", min=2, help="spp cap (default: the config's)"),
        probe_resolution: int | None = typer.Option(None, "--probe-resolution", min=8,
                                                    help="probe width in pixels (default: the config's)"),
        items: int | None = typer.Option(None, "--items", min=1, help="plan only the first N items"),
    ) -> None:
        """Probe every item at low resolution and print, per item, the reference's spp, its
        estimated relMSE and its estimated cost at full resolution; nothing is rendered at
        full size."""
        from pipeline.references import plan_references

        space, render, targets = _targets(load_spec(spec), spec)
        settings = render.reference
        threshold = threshold or settings.rel_mse_threshold or DEFAULT_THRESHOLD
        max_spp = max_spp or settings.max_spp
        probe = probe_resolution or settings.probe_resolution
        plans = plan_references(space, render, threshold, max_spp, probe, targets[:items])
        table = Table("item", "split", "kind", "spp", "est. relMSE", "converged", "Msamples", "est. s", "probe s",
                      title=f"{space.scene} at {render.width}x{render.height}, probes {probe} px wide, "
                            f"threshold {threshold:g}, cap {max_spp}")
        for p in plans:
            table.add_row(str(p.item), p.split, p.kind, str(p.spp), f"{p.rel_mse:.2e}", "yes" if p.converged else "NO",
                          f"{p.samples / 1e6:.2f}", f"{p.seconds:.1f}", f"{p.probe_seconds:.1f}")
        err.print(table)
        print(json.dumps({"spec": str(spec), "scene": space.scene, "threshold": threshold, "max_spp": max_spp,
                          "probe_resolution": probe, "items": [p.to_dict() for p in plans],
                          "total_samples": sum(p.samples for p in plans),
                          "total_seconds": round(sum(p.seconds for p in plans), 3)}))

    app.add_typer(group, name="references")
