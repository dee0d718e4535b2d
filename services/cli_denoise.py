"""`mcdp denoise`: denoise EXR buffers with a trained checkpoint (wired in by ``register``).

Inputs follow docs/exr-channels.md: one multi-layer EXR as written by `mcdp export`
(``*_full_spp*.exr``: every layer and its ``_var``) as ``--color``, and/or one file per feature
(``--albedo a.exr`` holding layers ``albedo`` and ``albedo_var``, ...) that replace the layers of
the same names. The output EXR has one ``color`` layer. Human output goes to stderr, the last
stdout line is one JSON object.

Exit codes: 0 written; 2 a malformed option, file or checkpoint, an output path that is one of
the inputs, or more than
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


def _layers(path: Path, option: str, layer: str) -> dict:
    """The layers of the EXR at ``path``; a plain RGB(A) image is read as ``layer``."""
    from pipeline.export.exr import read_exr

    if not path.is_file():
        fail(f"{option}: no such file: {path}")
    try:
        return read_exr(str(path), bare_layer=layer if layer in ("color", "albedo", "normal") else None)
    except (OSError, ValueError) as exc:
        fail(f"{option}: cannot read {path} as an EXR: {exc}")


def check_output(out: Path, inputs: dict[str, Path | None]) -> None:
    """Exit 2 when ``out`` is one of the inputs (option -> path; the same file by any name,
    symlinks and hard links included): denoising must never overwrite what it reads."""
    target = out.resolve()
    for option, path in inputs.items():
        if path is None:
            continue
        same = path.resolve() == target or (out.exists() and path.exists() and out.samefile(path))
        if same:
            fail(f"--out: {out} is the {option} input; write the denoised image to another path")


def gather_buffers(color: Path, features: dict[str, Path | None]) -> dict:
    """Buffers name -> (H, W, C) from the colour file and the per-feature files."""
    buffers = _layers(color, "--color", "color")
    for name, path in features.items():
        if path is None:
            continue
        layers = _layers(path, f"--{name}", name)
        found = {k: v for k, v in layers.items() if k in (name, f"{name}_var")}
        if name not in found:
            fail(f"--{name}: {path} has no {name!r} layer (layers: {sorted(layers)})")
        buffers.update(found)
    return buffers


def register(app: typer.Typer) -> None:
    """Add the ``denoise`` command to ``app``."""

    @app.command()
    def denoise(
        model: Path | None = typer.Option(None, "--model", help="checkpoint (default: the shipped library model "
                                                                "for the layers given: models/)"),
        color: Path = typer.Option(..., "--color", help="EXR: a plain RGB(A) render, or the color layer (and "
                                                        "color_var, or every layer: `mcdp export`)"),
        albedo: Path | None = typer.Option(None, "--albedo", help="EXR: a plain RGB albedo AOV, or layers albedo "
                                                                  "(, albedo_var)"),
        normal: Path | None = typer.Option(None, "--normal", help="EXR: a plain RGB/XYZ normal AOV, or layers "
                                                                  "normal (, normal_var)"),
        depth: Path | None = typer.Option(None, "--depth", help="EXR with layer depth"),
        visibility: Path | None = typer.Option(None, "--visibility", help="EXR with layers visibility, visibility_var"),
        out: Path = typer.Option(..., "--out", help="denoised EXR to write"),
        tile: int = typer.Option(512, "--tile", min=16, help="tile side in pixels (bounds memory)"),
        device: str = typer.Option("cpu", "--device", help="cpu, cuda or auto"),
        max_nonfinite: float = typer.Option(0.01, "--max-nonfinite", min=0.0, max=1.0,
                                            help="largest share of input pixels with NaN/Inf values (zeroed "
                                                 "before denoising) that is accepted; above it exit 2"),
    ) -> None:
        """Denoise an image of any resolution with a trained model, tile by tile. Without --model
        the shipped library model for the layers given is used: every pipeline buffer with
        variances (`mcdp export` files) -> the full model; colour + albedo + normal (what any
        renderer writes) -> the albedo_normal model."""
        from pipeline.export.exr import read_exr_attrs, write_exr
        from pipeline.train.checkpoint import check_buffers, load_denoiser, nonfinite_pixels
        from pipeline.train.shipped import feature_set_for, needed_layers, shipped_model

        features = dict(zip(FEATURE_OPTIONS, (albedo, normal, depth, visibility)))
        buffers = gather_buffers(color, features)
        if model is None:
            feature_set = feature_set_for(buffers)
            if feature_set is None:
                fail(f"--color: got layers {', '.join(sorted(buffers))}; the shipped models need {needed_layers()}: "
                     "pass --albedo and --normal (or --model)")
            model = shipped_model(feature_set)
        check_output(out, {"--color": color, **{f"--{k}": v for k, v in features.items()}, "--model": model})
        if not model.is_file():
            fail(f"--model: no such checkpoint: {model}")
        try:
            denoiser = load_denoiser(str(model), device)
        except ValueError as exc:
            fail(f"--model: cannot use {model}: {exc}")
        names = denoiser.model.input_buffers
        try:
            h, w = check_buffers(buffers, names)
        except ValueError as exc:
            fail(f"--color: {exc} for model {model.name} ({denoiser.cfg.feature_set}); pass the missing layers with "
                 "--albedo/--normal/--depth/--visibility or a full multi-layer EXR from `mcdp export`")
        buffers = {k: buffers[k] for k in names}
        bad = nonfinite_pixels(buffers)
        if bad > max_nonfinite * h * w:
            fail(f"--color: {bad} of {h * w} input pixels ({bad / (h * w):.1%}) hold NaN or infinite values, more "
                 f"than --max-nonfinite {max_nonfinite:g}; fix the render or raise --max-nonfinite")
        start = time.perf_counter()
        result = denoiser.denoise(buffers, tile=tile)
        seconds = time.perf_counter() - start
        nonfinite_out = int((~np.isfinite(result)).any(axis=-1).sum())
        if nonfinite_out:
            fail(f"the denoised image would hold {nonfinite_out} of {h * w} pixels with NaN or infinite values; "
                 f"nothing written to {out} (an input far outside the training range, or a broken model)",
                 EXIT_NONFINITE_OUTPUT)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            write_exr(str(out), {"color": result}, {**read_exr_attrs(str(color)), "half": "denoised"})
        except OSError as exc:
            fail(f"--out: cannot write {out} ({exc.strerror or exc}); give a path in a folder you can write")
        say("denoised", "green", f"{w}x{h} in {seconds:.2f} s with {model.name} (inputs: "
            f"{denoiser.cfg.feature_set}: {', '.join(names)}) -> {out}"
            + (f" ({bad} non-finite input pixels zeroed)" if bad else ""))
        print(json.dumps({"out": str(out), "width": w, "height": h, "seconds": round(seconds, 4),
                          "model": str(model), "feature_set": denoiser.cfg.feature_set, "steps": denoiser.steps,
                          "nonfinite_input_pixels": bad}))
