"""`mcdp denoise`: denoise EXR buffers with a trained checkpoint (wired in by ``register``).

Inputs follow docs/exr-channels.md: one multi-layer EXR as written by `mcdp export`
(``*_full_spp*.exr``: every layer and its ``_var``) as ``--color``, and/or one file per feature
(``--albedo a.exr`` holding layers ``albedo`` and ``albedo_var``, ...) that replace the layers of
the same names. The output EXR has one ``color`` layer. Human output goes to stderr, the last
stdout line is one JSON object.

Exit codes: 0 written; 2 a malformed option, file or checkpoint, or more than
``--max-nonfinite`` of the input pixels non-finite (nothing written); 3 the output would hold
non-finite values (nothing written).
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import typer

from services.console import fail, say

FEATURE_OPTIONS = ("albedo", "normal", "depth", "visibility")
#: Exit code when the denoised image would hold NaN or infinite values.
EXIT_NONFINITE_OUTPUT = 3


def _layers(path: Path, option: str) -> dict:
    from pipeline.export.exr import read_exr

    if not path.is_file():
        fail(f"{option}: no such file: {path}")
    try:
        return read_exr(str(path))
    except (OSError, ValueError) as exc:
        fail(f"{option}: cannot read {path} as an EXR: {exc}")


def gather_buffers(color: Path, features: dict[str, Path | None]) -> dict:
    """Buffers name -> (H, W, C) from the colour file and the per-feature files."""
    buffers = _layers(color, "--color")
    for name, path in features.items():
        if path is None:
            continue
        layers = _layers(path, f"--{name}")
        found = {k: v for k, v in layers.items() if k in (name, f"{name}_var")}
        if name not in found:
            fail(f"--{name}: {path} has no {name!r} layer (layers: {sorted(layers)})")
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
        max_nonfinite: float = typer.Option(0.01, "--max-nonfinite", min=0.0, max=1.0,
                                            help="largest share of input pixels with NaN/Inf values (zeroed "
                                                 "before denoising) that is accepted; above it exit 2"),
    ) -> None:
        """Denoise an image of any resolution with a trained model, tile by tile."""
        from pipeline.export.exr import read_exr_attrs, write_exr
        from pipeline.train.checkpoint import check_buffers, load_denoiser, nonfinite_pixels

        buffers = gather_buffers(color, dict(zip(FEATURE_OPTIONS, (albedo, normal, depth, visibility))))
        try:
            h, w = check_buffers(buffers)
        except ValueError as exc:
            fail(f"--color: {exc}; pass the missing layers with --albedo/--normal/--depth/--visibility or a full "
                 "multi-layer EXR from `mcdp export`")
        bad = nonfinite_pixels(buffers)
        if bad > max_nonfinite * h * w:
            fail(f"--color: {bad} of {h * w} input pixels ({bad / (h * w):.1%}) hold NaN or infinite values, more "
                 f"than --max-nonfinite {max_nonfinite:g}; fix the render or raise --max-nonfinite")
        if not model.is_file():
            fail(f"--model: no such checkpoint: {model}")
        try:
            denoiser = load_denoiser(str(model), device)
        except ValueError as exc:
            fail(f"--model: cannot use {model}: {exc}")
        start = time.perf_counter()
        result = denoiser.denoise(buffers, tile=tile)
        seconds = time.perf_counter() - start
        nonfinite_out = int((~np.isfinite(result)).any(axis=-1).sum())
        if nonfinite_out:
            fail(f"the denoised image would hold {nonfinite_out} of {h * w} pixels with NaN or infinite values; "
                 f"nothing written to {out} (an input far outside the training range, or a broken model)",
                 EXIT_NONFINITE_OUTPUT)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_exr(str(out), {"color": result}, {**read_exr_attrs(str(color)), "half": "denoised"})
        say("denoised", "green", f"{w}x{h} in {seconds:.2f} s -> {out}"
            + (f" ({bad} non-finite input pixels zeroed)" if bad else ""))
        print(json.dumps({"out": str(out), "width": w, "height": h, "seconds": round(seconds, 4),
                          "model": str(model), "steps": denoiser.steps, "nonfinite_input_pixels": bad}))
