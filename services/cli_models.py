"""`mcdp models list|retrain|export`: the shipped library models (``models/``), the one command that
retrains them from the library dataset, and the export of an OIDN-family model as OIDN weight
files (wired in by ``register``).

Human output goes to stderr; the last stdout line is one JSON object."""
from __future__ import annotations

import datetime as dt
import hashlib
import json
import platform
import shutil
from pathlib import Path

import typer
from rich.table import Table

from pipeline.paths import CONFIGS_DIR, MODELS_DIR, REPO
from schemas.features import FEATURE_SETS
from services.console import err, fail, load_run_config, say

LIBRARY_CONFIG = CONFIGS_DIR / "library.yaml"
LIBRARY_OIDN_CONFIG = CONFIGS_DIR / "library-oidn.yaml"
RETRAIN_COMMAND = "mcdp models retrain"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build_card(model: Path, config_path: Path, training_fp: str, feature_set: str, store: str, patches: str,
               option: str) -> dict:
    """The card of a freshly trained model: its file's SHA-256 and its content digest (checked
    whenever the model is loaded), its training config and summary (steps, how it stopped, best
    validation scores), the data it saw (the store's render fingerprint and spaces, ``training_fp``
    of the config's dataset (``pipeline.dataset.plan.training_fingerprint``), the patch store's
    items and settings) and the command that retrains it (``mcdp models retrain OPTION``). An
    OIDN fine-tune's card names its base network and carries the notice of OIDN's weights."""
    import zarr

    from pipeline.oidn.checkpoint import NOTICE
    from pipeline.store import DatasetStore
    from pipeline.train.checkpoint import DIGEST_KEY, read_checkpoint

    ckpt = read_checkpoint(str(model))
    extra = ckpt["extra"]
    attrs = DatasetStore(store).attrs
    patch_attrs = dict(zarr.open_group(patches, mode="r").attrs)
    return {
        "feature_set": feature_set, "file": model.name, "sha256": _sha256(model), "bytes": model.stat().st_size,
        DIGEST_KEY: ckpt[DIGEST_KEY],
        "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "config": str(config_path.relative_to(REPO)) if config_path.is_relative_to(REPO) else str(config_path),
        "training": ckpt["config"], "steps": ckpt["steps"], "steps_done": extra.get("steps"),
        "steps_planned": extra.get("steps_planned"), "stopped_by": extra.get("stopped_by"),
        "train_s": extra.get("total_s"), "device": extra.get("device"), "host": platform.node(),
        "validation": extra.get("validation") or extra.get("best"),
        "validation_items": DatasetStore(store).complete_items("validation"),
        "data": {"render_fingerprint": attrs.get("fingerprint"), "spaces": attrs.get("spaces"),
                 "training_fingerprint": training_fp,
                 "resolution": attrs.get("resolution"), "ladder": attrs.get("ladder"),
                 "patches": {"count": patch_attrs.get("count"), "items": len(patch_attrs.get("items") or []),
                             "config": patch_attrs.get("config")}},
        "retrain": f"{RETRAIN_COMMAND} {option}",
        **({"oidn": {"base": f"oidn:{ckpt['config']['oidn_network']}", "notice": NOTICE}}
           if ckpt["config"].get("oidn_network") else {}),
    }


def shipped_models() -> list[tuple[str, Path, str]]:
    """(key, path, ``mcdp models retrain`` option) of every shipped model: the KPCN model of each
    feature set, then the fine-tune of each OIDN network."""
    from pipeline.train.shipped import SHIPPED, SHIPPED_OIDN, shipped_model, shipped_oidn

    return ([(fs, shipped_model(fs), f"--feature-set {fs}") for fs in SHIPPED]
            + [(n, shipped_oidn(n), f"--oidn {n}") for n in SHIPPED_OIDN])


def _retrain_one(cfg, config_path: Path, update: dict, target: Path, option: str, workers: int | None,
                 render: bool = True, force: bool = False) -> dict:
    """Train ``cfg`` (a RunConfig) with ``update`` applied to its training section on its
    dataset's training items (rendered first where missing, unless not ``render``: then on the
    store as it is, validating on the validation items it holds) and write the model to
    ``target`` with its card (``retrain``: ``mcdp models retrain OPTION``); returns {model, card}.
    A fine-tune of OIDN's network is written only when the checkpoint kept is better than stock
    OIDN (its step 0) on validation in every scene, unless ``force``: else nothing is written and
    {model: None, shipped: False, run, not_better} says where it lost (``mcdp denoise`` runs a
    shipped model by default, so a fine-tune worse than stock anywhere must not become one)."""
    from pipeline.dataset.plan import training_fingerprint
    from pipeline.paths import RunPaths
    from pipeline.train.shipped import write_card
    from schemas.oidn import OIDN_NETWORKS, oidn_network_of
    from services.env import configure_prefect

    configure_prefect(RunPaths.of(cfg).prefect_home)
    from pipeline.flows.patches import extract_patches
    from pipeline.flows.pipeline import run_pipeline
    from pipeline.flows.training import train_model

    data = (run_pipeline(cfg, until="patches", workers=workers) if render else
            {"store": RunPaths.of(cfg).store, "patches": extract_patches(cfg)})
    label = str(update.get("feature_set") or update["init_from"]).removeprefix("oidn:")
    run = cfg.model_copy(update={"name": f"{cfg.name}-{label}", "training": cfg.training.model_copy(update=update)})
    if render:
        model = Path(train_model(run, patch_store=data["patches"], store_path=data["store"]))
    else:  # validated on the complete validation items alone (a flow would ask for every planned one)
        from pipeline.flows.compose import SERIAL
        from pipeline.store import DatasetStore

        store = DatasetStore(data["store"])
        held = [store.read_item(i) for i in store.complete_items("validation")]
        model = Path(SERIAL.train(data["patches"], run.training, RunPaths.of(run).model_dir, "train", held or None))
    network = oidn_network_of(run.training.init_from)
    if network and not force:
        from pipeline.train.validate import losses_to_start

        log = json.loads((model.parent / "loss.json").read_text())  # its validations and the one kept
        lost = losses_to_start(log["validations"], log["best"]) if log["best"] else ["the run had no validation items"]
        if lost:
            for line in lost:
                say("not better:", "yellow", line)
            say("not shipped:", "yellow", f"{target} not written (the fine-tune is in {model}; --force writes it)")
            return {"model": None, "shipped": False, "run": str(model), "not_better": lost}
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model, target)
    inputs = OIDN_NETWORKS[network].inputs if network else run.training.feature_set
    card = build_card(target, config_path, training_fingerprint(cfg.dataset), inputs, data["store"], data["patches"],
                      option)
    write_card(target, card)
    say("wrote", "green", f"{target} ({card['bytes'] / 1e6:.1f} MB, {card['steps']} steps, stopped by "
        f"{card['stopped_by']})")
    return {"model": str(target), "card": card}


def export_oidn(name: str, out: Path) -> dict:
    """Write the OIDN-family model ``name`` (a checkpoint path, a file in ``models/``, or
    ``oidn:<network>``) as TZA files at ``out`` (+ ``NAME.albedo.tza`` / ``NAME.normal.tza`` for a
    clean-aux model's prefilters) and its Apache-2.0 notice as ``NAME.NOTICE``; returns the summary."""
    from pipeline.core.atomic import write_bytes, write_text
    from pipeline.oidn.checkpoint import NOTICE, OIDNCheckpointError
    from pipeline.oidn.engine import OIDNModelError, export_blobs, export_files
    from pipeline.train.oidn_export import oidn_network

    source = name
    if not name.startswith("oidn:") and not Path(name).exists() and (MODELS_DIR / name).exists():
        source = str(MODELS_DIR / name)
    elif not name.startswith("oidn:") and not Path(name).exists():
        fail(f"NAME: no such model {name!r}: give an OIDN-family checkpoint (.pt), a file in {MODELS_DIR} or "
             "oidn:<network>")
    try:
        network = oidn_network(source)
    except (OIDNCheckpointError, OIDNModelError) as exc:
        fail(f"NAME: cannot export {name}: {exc}")
    files = export_files(network, out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for path, blob in zip(files, export_blobs(network).values()):
        write_bytes(path, blob)
    notice = out.with_name(f"{out.stem}.NOTICE")
    write_text(notice, NOTICE)
    return {"model": source, "network": network.spec.name, "inputs": network.spec.inputs,
            "files": [str(p) for p in files], "notice": str(notice), "bytes": sum(p.stat().st_size for p in files)}


def export_command(
    name: str = typer.Argument(..., help="OIDN-family checkpoint (.pt, or its name in models/) or oidn:<network>"),
    fmt: str = typer.Option("tza", "--format", help="output format: tza (OIDN's weight file)"),
    out: Path = typer.Option(..., "--out", help="the .tza file to write"),
) -> None:
    """Write an OIDN-family model as an OIDN weight file (TZA) that any renderer embedding OIDN
    runs with one call, oidnSetSharedFilterData(filter, "weights", ptr, size) (docs/oidn.md);
    the Apache-2.0 notice of OIDN's weights goes beside it as NAME.NOTICE."""
    if fmt != "tza":
        fail(f"--format: {fmt!r} is not supported; the one format is tza")
    if out.suffix != ".tza":
        fail(f"--out: {out} must end in .tza (OIDN's weight files do; mcdp denoise --model tells them by it)")
    summary = export_oidn(name, out)
    say("exported", "green", f"{summary['network']}-based model {name} -> {', '.join(summary['files'])} "
        f"({summary['bytes'] / 1e6:.2f} MB) + {summary['notice']}")
    print(json.dumps(summary))


def register(app: typer.Typer) -> None:
    """Add the ``models`` command group to ``app``."""
    group = typer.Typer(help="The shipped library models: list them, retrain them; export OIDN-family models.",
                        no_args_is_help=True)

    @group.command("list")
    def list_models() -> None:
        """Show each shipped model: inputs, size, steps, validation relMSE, data, retrain command."""
        from pipeline.train.shipped import read_card

        table = Table("model", "inputs", "base", "MB", "steps", "stopped by", "val. relMSE", "trained on", "retrain")
        cards = {}
        for key, path, option in shipped_models():
            card = read_card(path) if path.is_file() else None
            cards[key] = card
            if card is None:
                table.add_row(path.name, key, "-", "-", "missing", "-", "-", "-", f"{RETRAIN_COMMAND} {option}")
                continue
            val = (card.get("validation") or {}).get("relmse")
            spaces = card["data"].get("spaces") or []
            table.add_row(path.name, card["feature_set"], (card.get("oidn") or {}).get("base", "-"),
                          f"{card['bytes'] / 1e6:.1f}", str(card["steps"]), str(card["stopped_by"]),
                          f"{val:.2e}" if val is not None else "-",
                          f"{len(spaces)} spaces, {card['data']['patches']['count']} patches", card["retrain"])
        err.print(table)
        print(json.dumps({"models": cards}))

    @group.command("retrain")
    def retrain(
        feature_set: list[str] | None = typer.Option(None, "--feature-set", help=f"KPCN feature set(s) to retrain "
                                                     f"({', '.join(FEATURE_SETS)})"),
        oidn: list[str] | None = typer.Option(None, "--oidn", help="OIDN network(s) to fine-tune (shipped: "
                                              "rt_hdr_alb_nrm, rt_hdr_alb_nrm_small, rt_hdr)"),
        config: Path = typer.Option(LIBRARY_CONFIG, "--config", help="run config of the KPCN models"),
        oidn_config: Path = typer.Option(LIBRARY_OIDN_CONFIG, "--oidn-config",
                                         help="run config of the OIDN fine-tunes (the same dataset)"),
        out: Path = typer.Option(MODELS_DIR, "--out", help="where the checkpoints and cards go"),
        steps: int | None = typer.Option(None, "--steps", min=1, help="training steps (default: the config's)"),
        render: bool = typer.Option(True, "--render/--no-render", help="render missing training and validation "
                                    "items first (--no-render: train on the store as it is, validating on the "
                                    "validation items it holds; its training items must be complete)"),
        workers: int | None = typer.Option(None, "--workers", min=1, help="local render processes"),
        force: bool = typer.Option(False, "--force", help="write an OIDN fine-tune even where it is not better "
                                   "than stock OIDN on every validation scene"),
    ) -> None:
        """Render the library dataset's training and validation items (resumes), extract its
        patches, then train each model asked for (without options: every shipped one) and write
        it to models/ with its card: a KPCN model per --feature-set (configs/library.yaml's
        training section; about an hour each on 2 CPU cores) and a fine-tune of OIDN's network
        per --oidn (configs/library-oidn.yaml's; minutes), written only where it beats stock OIDN
        on validation in every scene (else it is left in its run directory; --force writes it).
        Minutes in all on a GPU."""
        from pipeline.train.shipped import SHIPPED, SHIPPED_OIDN

        if feature_set is None and oidn is None:
            feature_set, oidn = list(SHIPPED), list(SHIPPED_OIDN)
        unknown = [fs for fs in feature_set or [] if fs not in SHIPPED]
        if unknown:
            fail(f"--feature-set: unknown {', '.join(unknown)}; choose from {', '.join(SHIPPED)}")
        unknown = [n for n in oidn or [] if n not in SHIPPED_OIDN]
        if unknown:
            fail(f"--oidn: no shipped fine-tune of {', '.join(unknown)}; choose from {', '.join(SHIPPED_OIDN)}")
        jobs = [(config, {"feature_set": fs}, SHIPPED[fs], f"--feature-set {fs}", fs) for fs in feature_set or []]
        jobs += [(oidn_config, {"init_from": f"oidn:{n}"}, SHIPPED_OIDN[n], f"--oidn {n}", n) for n in oidn or []]
        written = {}
        for path, update, file, option, key in jobs:
            if steps is not None:
                update, option = {**update, "steps": steps}, f"{option} --steps {steps}"
            written[key] = _retrain_one(load_run_config(path, "mcdp models retrain"), path, update, out / file,
                                        option, workers, render, force)
        print(json.dumps(written))

    group.command("export")(export_command)

    app.add_typer(group, name="models")
