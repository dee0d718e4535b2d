"""`mcdp denoise`: denoise EXR buffers with a trained checkpoint (wired in by ``register``).

Inputs follow docs/exr-channels.md: one multi-layer EXR as written by `mcdp export`
(``*_full_spp*.exr``: every layer and its ``_var``) as ``--color``, and/or one file per feature
(``--albedo a.exr`` holding layers ``albedo`` and ``albedo_var``, ...) that replace the layers of
the same names. The output EXR has one ``color`` layer. Human output goes to stderr, the last
stdout line is one JSON object.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import typer

FEATURE_OPTIONS = ("albedo", "normal", "depth", "visibility")


def _layers(path: Path, option: str) -> dict:
    from pipeline.export.exr import read_exr

    if not path.is_file():
        raise typer.BadParameter(f"no such file: {path}", param_hint=option)
    try:
        return read_exr(str(path))
    except (OSError, ValueError) as exc:
        raise typer.BadParameter(f"cannot read {path} as an EXR: {exc}", param_hint=option) from None


def gather_buffers(color: Path, features: dict[str, Path | None]) -> dict:
    """Buffers name -> (H, W, C) from the colour file and the per-feature files."""
    buffers = _layers(color, "--color")
    for name, path in features.items():
        if path is None:
            continue
        layers = _layers(path, f"--{name}")
        found = {k: v for k, v in layers.items() if k in (name, f"{name}_var")}
        if name not in found:
            raise typer.BadParameter(f"{path} has no {name!r} layer (layers: {sorted(layers)})", param_hint=f"--{name}")
        buffers.update(found)
    return buffers


def register(app: typer.Typer) -> None:
    """Add the ``denoise`` command to ``app``."""

    @app.command()
    def denoise(
        model: Path = typer.Option(..., "--model", help="checkpoint (last.pt or best.pt of a training run)"),
        color: Path = typer.Option(..., "--color", help="EXR with the color layer (and color_var, or all layers)"),
        albedo: Path | None = typer.Option(None, "--albedo", help="EXR with layers albedo, albedo_var"),
        normal: Path | None = typer.Option(None, "--normal", help="EXR with layers normal, normal_var"),
        depth: Path | None = typer.Option(None, "--depth", help="EXR with layer depth"),
        visibility: Path | None = typer.Option(None, "--visibility", help="EXR with layers visibility, visibility_var"),
        out: Path = typer.Option(..., "--out", help="denoised EXR to write"),
        tile: int = typer.Option(512, "--tile", min=16, help="tile side in pixels (bounds memory)"),
        device: str = typer.Option("cpu", "--device", help="cpu, cuda or auto"),
    ) -> None:
        """Denoise an image of any resolution with a trained model, tile by tile."""
        from pipeline.export.exr import read_exr_attrs, write_exr
        from pipeline.train.checkpoint import check_buffers, load_denoiser

        buffers = gather_buffers(color, dict(zip(FEATURE_OPTIONS, (albedo, normal, depth, visibility))))
        try:
            h, w = check_buffers(buffers)
        except ValueError as exc:
            raise typer.BadParameter(f"{exc}; pass the missing layers with --albedo/--normal/--depth/"
                                     "--visibility or a full multi-layer EXR from `mcdp export`",
                                     param_hint="--color") from None
        if not model.is_file():
            raise typer.BadParameter(f"no such checkpoint: {model}", param_hint="--model")
        try:
            denoiser = load_denoiser(str(model), device)
        except (ValueError, RuntimeError, KeyError) as exc:
            raise typer.BadParameter(f"cannot load {model}: {exc}", param_hint="--model") from None
        start = time.perf_counter()
        result = denoiser.denoise(buffers, tile=tile)
        seconds = time.perf_counter() - start
        out.parent.mkdir(parents=True, exist_ok=True)
        write_exr(str(out), {"color": result}, {**read_exr_attrs(str(color)), "half": "denoised"})
        typer.echo(f"denoised {w}x{h} in {seconds:.2f} s -> {out}", err=True)
        print(json.dumps({"out": str(out), "width": w, "height": h, "seconds": round(seconds, 4),
                          "model": str(model), "steps": denoiser.steps}))
