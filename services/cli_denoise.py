"""`mcdp denoise`: denoise EXR buffers with a trained checkpoint (wired in by ``register``).

Inputs follow docs/exr-channels.md: one multi-layer EXR as written by `mcdp export`
(``*_full_spp*.exr``: every layer and its ``_var``) as ``--color``, and/or one file per feature
(``--albedo a.exr`` holding layers ``albedo`` and ``albedo_var``, ...) that replace the layers of
the same names. The output EXR has one ``color`` layer.

``--model`` may also be an OIDN-family model, run inside OIDN itself (``pipeline.oidn.engine``): a
``.tza`` weight file (``mcdp models export``), an OIDN-family checkpoint (``.pt``) or
``oidn:<network>`` (OIDN's own stock network). Colour alone is accepted: without ``--model``, the
OIDN network for the richest auxiliary layers given runs: its shipped fine-tune where ``models/``
holds one (``library-rt-hdr-alb-nrm.pt`` with albedo and normal, ``library-rt-hdr.pt`` for colour
alone), else OIDN's stock network (``oidn:rt_hdr_alb_nrm``, ``oidn:rt_hdr_alb``, ``oidn:rt_hdr``).
Layers a model does not use are ignored with a warning. Human output goes to stderr,
the last stdout line is one JSON object.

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


def warn_unused(buffers: dict, used: tuple[str, ...], label: str) -> None:
    """Warn (stderr) about layers of ``buffers`` that the model ``label`` did not use (after the
    output is written, so that an error stays one line)."""
    unused = sorted(set(buffers) - set(used))
    if unused:
        say("warning:", "yellow", f"ignoring layers {', '.join(unused)}: {label} uses {', '.join(used)}")


def denoise_with_oidn(source: Path, buffers: dict, out: Path, color: Path, quality: str, threads: int,
                      clean_aux: bool, max_nonfinite: float) -> None:
    """``mcdp denoise`` with an OIDN-family model, run by OIDN: write ``out``, print the summary."""
    from dataclasses import replace

    from pipeline.export.exr import read_exr_attrs
    from pipeline.oidn.engine import OIDNModelError
    from pipeline.oidn.runtime import QUALITIES
    from pipeline.train.checkpoint import check_buffers
    from pipeline.train.oidn_export import oidn_model

    if quality not in QUALITIES:
        fail(f"--quality: {quality!r}; choose one of {', '.join(QUALITIES)}")
    try:
        model = oidn_model(str(source))
    except (OIDNModelError, ValueError, KeyError) as exc:
        fail(f"--model: cannot use {source}: {str(exc).strip(chr(39))}")
    if clean_aux:
        model = replace(model, prefilters={}, clean_aux=True)
    missing = [slot for slot in model.slots if slot not in buffers]
    if missing:
        fail(f"--color: {model.label} needs {', '.join(model.slots)}; pass {', '.join('--' + m for m in missing)}")
    images = {slot: buffers[slot] for slot in model.slots}
    try:
        h, w = check_buffers(images, model.slots)
    except ValueError as exc:
        fail(f"--color: {exc}")
    bad = check_nonfinite(images, h, w, max_nonfinite)
    start = time.perf_counter()
    result = model.denoise(images, quality, threads)
    seconds = time.perf_counter() - start
    write_output(out, result, read_exr_attrs(str(color)))
    warn_unused(buffers, model.slots, model.label)
    say("denoised", "green", f"{w}x{h} in {seconds:.2f} s by OIDN with {model.label} (quality {quality}; inputs: "
        f"{', '.join(model.slots)}{', prefiltered' if model.prefilters else ''}) -> {out}")
    print(json.dumps({"out": str(out), "width": w, "height": h, "seconds": round(seconds, 4), "model": str(source),
                      "engine": "oidn", "inputs": list(model.slots), "quality": quality,
                      "prefiltered": sorted(model.prefilters), "nonfinite_input_pixels": bad}))


def check_nonfinite(buffers: dict, h: int, w: int, max_nonfinite: float) -> int:
    """Pixels of ``buffers`` holding NaN/Inf; exit 2 when more than ``max_nonfinite`` of them."""
    from pipeline.train.checkpoint import nonfinite_pixels

    bad = nonfinite_pixels(buffers)
    if bad > max_nonfinite * h * w:
        fail(f"--color: {bad} of {h * w} input pixels ({bad / (h * w):.1%}) hold NaN or infinite values, more "
             f"than --max-nonfinite {max_nonfinite:g}; fix the render or raise --max-nonfinite")
    return bad


def write_output(out: Path, result: np.ndarray, attrs: dict) -> None:
    """Write the denoised ``result`` (H, W, 3) to ``out``; exit 3 if it holds NaN/Inf, 2 if unwritable."""
    from pipeline.export.exr import write_exr

    h, w = result.shape[:2]
    nonfinite_out = int((~np.isfinite(result)).any(axis=-1).sum())
    if nonfinite_out:
        fail(f"the denoised image would hold {nonfinite_out} of {h * w} pixels with NaN or infinite values; "
             f"nothing written to {out} (an input far outside the training range, or a broken model)",
             EXIT_NONFINITE_OUTPUT)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_exr(str(out), {"color": result}, {**attrs, "half": "denoised"})
    except OSError as exc:
        fail(f"--out: cannot write {out} ({exc.strerror or exc}); give a path in a folder you can write")


def register(app: typer.Typer) -> None:
    """Add the ``denoise`` command to ``app``."""

    @app.command()
    def denoise(
        model: Path | None = typer.Option(None, "--model", help="checkpoint, .tza or oidn:NETWORK (default: OIDN's "
                                                                "network for the layers given)"),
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
        quality: str = typer.Option("high", "--quality", help="OIDN models: OIDN's quality (fast, balanced, high)"),
        threads: int = typer.Option(0, "--threads", min=0, help="OIDN models: CPU threads (0: all available)"),
        clean_aux: bool = typer.Option(False, "--clean-aux", help="OIDN models: albedo and normal are already "
                                                                  "clean (OIDN's cleanAux): skip the prefilters"),
    ) -> None:
        """Denoise an image of any resolution. Without --model OIDN's network for the layers
        given runs inside OIDN (colour + albedo + normal, colour + albedo, colour alone): its
        shipped fine-tune where models/ holds one, else OIDN's stock network. OIDN-family
        models (a fine-tune's model.pt, .tza, OIDN .pt, oidn:NAME) run inside OIDN at --quality
        on --threads; KPCN checkpoints (e.g. models/library-full.pt, which reads every pipeline
        buffer with variances) run tile by tile on --device."""
        from pipeline.export.exr import read_exr_attrs
        from pipeline.train.checkpoint import check_buffers, load_denoiser
        from pipeline.train.oidn_export import is_oidn_model
        from pipeline.train.shipped import default_model

        features = dict(zip(FEATURE_OPTIONS, (albedo, normal, depth, visibility)))
        buffers = gather_buffers(color, features)
        if model is None:
            model = Path(default_model(buffers))
        check_output(out, {"--color": color, **{f"--{k}": v for k, v in features.items()}, "--model": model})
        if is_oidn_model(model):
            return denoise_with_oidn(model, buffers, out, color, quality, threads, clean_aux, max_nonfinite)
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
        used = {k: buffers[k] for k in names}
        bad = check_nonfinite(used, h, w, max_nonfinite)
        start = time.perf_counter()
        result = denoiser.denoise(used, tile=tile)
        seconds = time.perf_counter() - start
        write_output(out, result, read_exr_attrs(str(color)))
        warn_unused(buffers, names, model.name)
        say("denoised", "green", f"{w}x{h} in {seconds:.2f} s with {model.name} (inputs: "
            f"{denoiser.cfg.feature_set}: {', '.join(names)}) -> {out}"
            + (f" ({bad} non-finite input pixels zeroed)" if bad else ""))
        print(json.dumps({"out": str(out), "width": w, "height": h, "seconds": round(seconds, 4),
                          "model": str(model), "feature_set": denoiser.cfg.feature_set, "steps": denoiser.steps,
                          "nonfinite_input_pixels": bad}))
