"""`mcdp scene inspect|render` and `mcdp preview`: look at a scene's conversion, render it, and
contact-sheet a perturbation space. Wire with ``register(app)``.

Human output goes to stderr (rich); the last stdout line is one JSON object."""
from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

err = Console(stderr=True)
scene_app = typer.Typer(help="Inspect and render USD scenes (built-in names or .usd/.usda/.usdc files).",
                        no_args_is_help=True)


def _fail(message: str, code: int = 2) -> None:
    err.print(f"[bold red]error:[/] {message}", highlight=False)
    raise typer.Exit(code)


def _convert(scene: str, root: Path | None, camera: str | None):
    from pipeline.scenes import SceneError, load_scene
    from schemas.spec import StageOptions

    try:
        return load_scene(scene, root=root, options=StageOptions(camera=camera))
    except SceneError as exc:
        _fail(str(exc))


def _write_png(image, out: Path) -> None:
    from PIL import Image

    from pipeline.core.tonemap import to_srgb8

    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image if image.dtype.name == "uint8" else to_srgb8(image)).save(out)


SceneArg = typer.Argument(..., help="built-in scene name or USD file")
RootOpt = typer.Option(None, "--root", help="scene root (default: the file's directory)")
CameraOpt = typer.Option(None, "--camera", help="camera prim path (default: the first camera)")


@scene_app.command("inspect")
def inspect_scene(scene: str = SceneArg, root: Path | None = RootOpt, camera: str | None = CameraOpt) -> None:
    """Convert a scene and print its conversion report: converted prims, material slots,
    lights, cameras, instancing, unsupported prims and every warning."""
    from pipeline.scenes.report import conversion_report

    report = conversion_report(_convert(scene, root, camera))
    err.print(f"[bold]{scene}[/]  up={report['up_axis']}  metersPerUnit={report['meters_per_unit']}  "
              f"meshes={report['meshes']}  triangles={report['triangles']}  "
              f"instances={report['instances']}  camera={'yes' if report['camera'] else 'none (framing)'}")
    table = Table("slot", "source", "textures", "two-sided", "transmission", "emissive")
    for slot, s in report["slots"].items():
        table.add_row(slot, s["source"], ", ".join(s["textures"]) or "-", str(s["two_sided"]),
                      f"{s['transmission']:.2f}", str(s["emissive"]))
    err.print(table)
    err.print("lights: " + (", ".join(f"{p} ({k})" for p, k in report["lights"].items()) or "none"))
    for path, kind in report["unsupported"].items():
        err.print(f"[yellow]unsupported[/] {kind} at {path}")
    for warning in report["warnings"]:
        err.print(f"[yellow]warning:[/] {warning}", highlight=False)
    print(json.dumps({"scene": scene, **report}))


@scene_app.command("render")
def render_scene(scene: str = SceneArg, out: Path = typer.Option(..., "--out", help="PNG to write"),
                 width: int = typer.Option(256, "--width", min=8, max=4096),
                 spp: int = typer.Option(16, "--spp", min=1, max=4096),
                 root: Path | None = RootOpt, camera: str | None = CameraOpt) -> None:
    """Render the stage camera (a framing camera when there is none; a uniform sky when the
    scene has no lights) at low spp to a tone-mapped PNG."""
    from pipeline.scenes.stage_preview import render_stage

    conv = _convert(scene, root, camera)
    image = render_stage(conv, width, spp)
    _write_png(image, out)
    err.print(f"[green]wrote[/] {out} ({image.shape[1]}x{image.shape[0]}, {spp} spp"
              f"{', framing camera' if conv.camera is None else ''}"
              f"{', default sky' if not conv.has_lights() else ''})")
    print(json.dumps({"out": str(out), "width": image.shape[1], "height": image.shape[0], "spp": spp,
                      "framing_camera": conv.camera is None, "default_sky": not conv.has_lights(),
                      "warnings": len(conv.warnings)}))


def preview(spec: Path = typer.Argument(..., help="perturbation space (YAML/JSON)"),
            count: int = typer.Option(16, "--count", min=1, max=256),
            out: Path = typer.Option(..., "--out", help="contact sheet PNG to write"),
            width: int = typer.Option(160, "--width", min=16, max=1024, help="tile width (pixels)"),
            spp: int = typer.Option(16, "--spp", min=1, max=4096),
            columns: int = typer.Option(4, "--columns", min=1, max=32)) -> None:
    """Contact sheet of the first COUNT perturbations of a space (pruned, path traced at low
    spp, tone-mapped, captioned), with the pruning statistics."""
    from pipeline.render.preview import contact_sheet, pruning_totals, render_previews
    from pipeline.scenes import SceneError
    from schemas.io import SpecError, load
    from schemas.spec import PerturbationSpace
    from services.console import print_table, show_progress

    try:
        space = load(spec, PerturbationSpace)
        with show_progress():
            items = render_previews(space, count, width, spp)
    except (SpecError, SceneError) as exc:
        _fail(str(exc))
    _write_png(contact_sheet(items, columns), out)
    totals = pruning_totals([i.record for i in items])
    table = Table("item", "attempts", "rejections")
    for item in items:
        r = item.record
        table.add_row(str(r.index), str(r.attempts),
                      ", ".join(f"{k}: {v}" for k, v in sorted(r.rejections.items())) or "-")
    print_table(table)
    err.print(f"[green]wrote[/] {out}: {totals['items']} items, {totals['attempts']} attempts, "
              f"rejections {totals['rejections'] or 'none'}")
    print(json.dumps({"out": str(out), **totals,
                      "per_item": [i.record.model_dump(mode="json") for i in items]}))


def register(app: typer.Typer) -> None:
    """Add ``scene inspect``, ``scene render`` and ``preview`` to the ``mcdp`` app."""
    app.add_typer(scene_app, name="scene")
    app.command("preview")(preview)
