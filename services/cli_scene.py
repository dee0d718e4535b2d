"""`mcdp scene inspect|render` and `mcdp preview`: look at a scene's conversion, render it, and
contact-sheet a perturbation space. Wire with ``register(app)``.

Human output goes to stderr (rich); the last stdout line is one JSON object."""
from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from services.console import err, say
from services.console import fail as _fail

scene_app = typer.Typer(help="Inspect and render USD scenes (built-in names or .usd/.usda/.usdc/.usdz files).",
                        no_args_is_help=True)


def deep_problems(model) -> list[str]:
    """What ``mcdp validate --deep`` finds by opening each space's scene as the dataset would:
    unknown slots, prims, lights or environment, hotspots or camera boxes away from the scene
    (one line per space, naming the field); prints each scene's bounds."""
    from pipeline.scenes import SceneError, load_space_scene
    from pipeline.scenes.check import check_space, check_space_bounds
    from pipeline.scenes.framing import scene_bounds
    from schemas.spec import PerturbationSpace

    spaces = ([("", model)] if isinstance(model, PerturbationSpace) else
              [(f"dataset.spaces.{i}.space: ", e.space) for i, e in enumerate(model.dataset.spaces)])
    problems = []
    for prefix, space in spaces:
        try:
            conv = load_space_scene(space)
            check_space(space, conv)
            check_space_bounds(space, conv)
        except SceneError as exc:
            problems.append(f"{prefix}{exc}")
            continue
        lo, hi = scene_bounds(conv)
        say("scene:", "cyan", f"{prefix}{space.scene}: bounds {[round(float(v), 3) for v in lo]}.."
            f"{[round(float(v), 3) for v in hi]} m, slots {sorted(conv.slots)}, {len(conv.warnings)} warnings")
    return problems


def parse_variants(scene: str, root: Path | None, specs: list[str]) -> dict[str, dict[str, str]]:
    """``--variant`` values (``set=name``: every prim whose set of that name offers that variant;
    or ``/prim:set=name``) -> stage.variants; exit 2 naming the bad value."""
    from pipeline.scenes import SceneError
    from pipeline.scenes.loading import variant_set_owners

    variants: dict[str, dict[str, str]] = {}
    owners = None
    for spec in specs:
        prim, _, choice = spec.rpartition(":") if spec.startswith("/") else ("", "", spec)
        name, eq, value = choice.partition("=")
        if not eq or not name or not value:
            _fail(f"--variant {spec!r}: write set=variant or /prim/path:set=variant")
        if prim:
            variants.setdefault(prim, {})[name] = value
            continue
        if owners is None:
            try:
                owners = variant_set_owners(scene, root)
            except SceneError as exc:
                _fail(str(exc))
        if name not in owners:
            _fail(f"--variant {spec!r}: no prim has a variant set {name!r}; sets: {sorted(owners) or 'none'}")
        prims = [path for path, choices in owners[name].items() if value in choices]
        if not prims:
            offered = sorted({c for choices in owners[name].values() for c in choices})
            _fail(f"--variant {spec!r}: no {name!r} variant set offers {value!r}; choices: {offered}")
        for path in prims:
            variants.setdefault(path, {})[name] = value
    return variants


def _convert(scene: str, root: Path | None, camera: str | None, variants: list[str], time_code: float | None):
    from pipeline.scenes import SceneError, load_scene
    from schemas.spec import StageOptions

    try:
        options = StageOptions(camera=camera, variants=parse_variants(scene, root, variants), time_code=time_code)
    except ValueError as exc:
        _fail(f"--camera / --variant / --time-code: {exc}")
    try:
        return load_scene(scene, root=root, options=options)
    except SceneError as exc:
        _fail(str(exc))


def _write_png(image, out: Path) -> None:
    from PIL import Image

    from pipeline.core.tonemap import to_srgb8

    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image if image.dtype.name == "uint8" else to_srgb8(image)).save(out)


SceneArg = typer.Argument(..., help="built-in scene name or USD file (.usd/.usda/.usdc/.usdz)")
RootOpt = typer.Option(None, "--root", help="scene root (default: the file's directory)")
CameraOpt = typer.Option(None, "--camera", help="camera prim path (default: the first camera)")
VariantOpt = typer.Option([], "--variant", help="variant selection set=name (every prim with that set) or "
                          "/prim:set=name; repeat")
TimeOpt = typer.Option(None, "--time-code", help="time code to read (default: the stage's start)")


@scene_app.command("inspect")
def inspect_scene(scene: str = SceneArg, root: Path | None = RootOpt, camera: str | None = CameraOpt,
                  variant: list[str] = VariantOpt, time_code: float | None = TimeOpt) -> None:
    """Convert a scene and print what designing a space needs: bounds in metres, cameras,
    lights, material slots (the names a space's ``materials`` use), variant sets with their
    selections, converted and unsupported prims, and every warning."""
    from pipeline.scenes.report import conversion_report

    report = conversion_report(_convert(scene, root, camera, variant, time_code))
    bounds = report["bounds_m"]
    err.print(f"[bold]{scene}[/]  up={report['up_axis']}  metersPerUnit={report['meters_per_unit']}  "
              f"meshes={report['meshes']}  triangles={report['triangles']}  instances={report['instances']}",
              highlight=False)
    if bounds:
        err.print(f"bounds (metres, Y up): min {bounds['min']}  max {bounds['max']}  size {bounds['size']}",
                  highlight=False)
    used = report["stage"].get("camera")
    err.print("cameras: " + (", ".join(f"{c}{' (used)' if c == used else ''}" for c in report["cameras"])
                             or "none (a framing camera is used)"), highlight=False)
    err.print("lights: " + (", ".join(f"{p} ({k})" for p, k in report["lights"].items()) or "none"),
              highlight=False)
    table = Table("slot", "source", "textures", "two-sided", "transmission", "emissive", "cut-out")
    for slot, s in report["slots"].items():
        table.add_row(slot, s["source"], ", ".join(s["textures"]) or "-", str(s["two_sided"]),
                      f"{s['transmission']:.2f}", str(s["emissive"]), str(s["cutout"]))
    err.print(table)
    for prim, sets in report["variant_sets"].items():
        for name, info in sets.items():
            err.print(f"variant set {prim} {name}: {', '.join(info['choices'])} (selected: {info['selected']})",
                      highlight=False)
    for path, kind in report["unsupported"].items():
        err.print(f"[yellow]unsupported[/] {kind} at {path}", highlight=False)
    for warning in report["warnings"]:
        err.print(f"[yellow]warning:[/] {warning}", highlight=False)
    print(json.dumps({"scene": scene, **report}))


@scene_app.command("render")
def render_scene(scene: str = SceneArg, out: Path = typer.Option(..., "--out", help="PNG to write"),
                 width: int = typer.Option(256, "--width", min=8, max=4096),
                 spp: int = typer.Option(16, "--spp", min=1, max=4096),
                 root: Path | None = RootOpt, camera: str | None = CameraOpt,
                 variant: list[str] = VariantOpt, time_code: float | None = TimeOpt) -> None:
    """Render the stage camera (a framing camera when there is none; a uniform sky when the
    scene has no lights) at low spp to a tone-mapped PNG."""
    from pipeline.scenes.stage_preview import render_stage

    conv = _convert(scene, root, camera, variant, time_code)
    image = render_stage(conv, width, spp)
    _write_png(image, out)
    err.print(f"[green]wrote[/] {out} ({image.shape[1]}x{image.shape[0]}, {spp} spp"
              f"{', framing camera' if conv.camera is None else ''}"
              f"{', default sky' if conv.stage_record.get('default_sky') else ''})")
    print(json.dumps({"out": str(out), "width": image.shape[1], "height": image.shape[0], "spp": spp,
                      "framing_camera": conv.camera is None, "default_sky": conv.stage_record.get("default_sky", False),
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
