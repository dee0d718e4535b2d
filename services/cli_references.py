"""`mcdp references`: plan reference images before rendering them (wired in by ``register``).

Human output goes to stderr; the last stdout line is one JSON object.
"""
from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from services.console import err, fail, load_spec, print_table

#: Threshold used when neither the option nor the config's ``render.reference`` sets one.
DEFAULT_THRESHOLD = 1e-3


def _targets(model, spec: Path):
    """(render settings, [(space, dataset index, index in the space, split)]) of every item of a
    run config's dataset, or of a bare perturbation space's default dataset (as `mcdp submit`
    runs it)."""
    from pipeline.dataset import plan_items, space_of
    from schemas.run import DatasetConfig, RunConfig
    from schemas.spec import PerturbationSpace

    if isinstance(model, PerturbationSpace | RunConfig):
        cfg = model.dataset if isinstance(model, RunConfig) else DatasetConfig(space=model)
        return cfg.render, [(space_of(cfg, it.space), it.index, it.local, it.split) for it in plan_items(cfg)]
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

        render, targets = _targets(load_spec(spec), spec)
        settings = render.reference
        threshold = threshold or settings.rel_mse_threshold or DEFAULT_THRESHOLD
        max_spp = max_spp or settings.max_spp
        probe = probe_resolution or settings.probe_resolution
        targets = targets[:items]
        plans = plan_references(targets, render, threshold, max_spp, probe)
        scenes = [space.scene for space, *_ in targets]
        table = Table("item", "scene", "split", "kind", "spp", "est. relMSE", "converged", "Msamples", "est. s",
                      "ref. share", "probe s",
                      title=f"{render.width}x{render.height}, probes {probe} px wide, threshold {threshold:g}, "
                            f"cap {max_spp}")
        for scene, p in zip(scenes, plans):
            table.add_row(str(p.item), scene, p.split, p.kind, str(p.spp), f"{p.rel_mse:.2e}",
                          "yes" if p.converged else "NO", f"{p.samples / 1e6:.2f}", f"{p.seconds:.1f}",
                          f"{p.reference_share:.0%}", f"{p.probe_seconds:.1f}")
        print_table(table)
        reference_s = sum(p.seconds for p in plans)
        total_s = reference_s + sum(p.ladder_seconds for p in plans)
        share = reference_s / total_s if total_s > 0 else 0.0
        err.print(f"references take an estimated {share:.0%} of the render time ({reference_s:.0f} of {total_s:.0f} s)")
        rows = [{**p.to_dict(), "scene": sc} for sc, p in zip(scenes, plans)]
        print(json.dumps({"spec": str(spec), "scenes": sorted(set(scenes)), "threshold": threshold, "max_spp": max_spp,
                          "probe_resolution": probe, "items": rows,
                          "total_samples": sum(p.samples for p in plans), "total_seconds": round(total_s, 3),
                          "reference_seconds": round(reference_s, 3), "reference_share": round(share, 4)}))

    app.add_typer(group, name="references")
