"""`mcdp server | serve | submit | status | cancel`: the pipeline as a service on a Prefect server
(``PREFECT_API_URL``)."""
from __future__ import annotations

import asyncio
import json
from pathlib import Path
from uuid import UUID

import typer
from rich.table import Table

from services.console import err, fail, load_run_config, load_spec
from services.deployments import (
    DEFAULT_DEPLOYMENT,
    DEPLOYMENTS,
    HEARTBEAT_S,
    NIGHTLY_CRON,
    POOLS,
    RESUBMISSIONS,
    TRAINING_CRON,
    ZOMBIE_AFTER_S,
)

NO_SERVER = ("PREFECT_API_URL is not set: start a server (`prefect server start`) and "
             "`export PREFECT_API_URL=http://HOST:4200/api`")
STATES_HELP = "exit code: 0 Completed, 1 Failed, 3 Cancelled, 4 Crashed"


def _api(quiet_logs: bool = True, reachable: bool = True) -> str:
    """The API URL, checked to be a Prefect API (exit 5 naming what answered otherwise);
    ``reachable=False``: a server that does not answer yet is let through (workers wait for it)."""
    import httpx

    from services.env import SecretFileError, configure_client
    from services.errors import EXIT_SERVER
    from services.probe import not_an_api

    try:
        url = configure_client(quiet_logs)
    except SecretFileError as exc:
        fail(str(exc))
    if url is None:
        fail(NO_SERVER)
    try:
        problem = not_an_api(url)
    except httpx.RequestError:
        if reachable:
            raise
        err.print(f"[yellow]note[/]: the Prefect server at {url} does not answer yet; the workers keep trying "
                  "(/health answers 503 until they poll)", highlight=False)
        return url
    if problem:
        fail(problem, EXIT_SERVER)
    return url


def _run_id(text: str) -> UUID:
    try:
        return UUID(text)
    except ValueError:
        fail(f"RUN_ID: {text!r} is not a flow run id (a UUID, as `mcdp submit` prints)")


def _pools(names: list[str]) -> list[str]:
    bad = sorted(set(names) - set(POOLS))
    if bad:
        fail(f"--pool: {', '.join(bad)} is not a pool; use {' or '.join(POOLS)}")
    return [POOLS[n] for n in dict.fromkeys(names)]


def serve(
    config: Path | None = typer.Option(None, "--config", help="run config that prefills every deployment's "
                                       "parameter form (the sections each uses) and feeds the schedules"),
    schedules: str = typer.Option("off", "--schedules", help="on: the nightly-evaluation and scheduled-training "
                                  "schedules run (needs --config); off: they are registered paused"),
    runs_dir: Path | None = typer.Option(None, "--runs-dir", help="work_dir of the --config defaults instead "
                                         "of the config's own (e.g. a shared volume)"),
    pool: list[str] = typer.Option(list(POOLS), "--pool", help="pools this process works: cpu, gpu (repeat)"),
    work: bool = typer.Option(True, "--work/--no-work", help="run workers after registering (else exit, or "
                              "only serve --http-port)"),
    register: bool = typer.Option(True, "--register/--no-register", help="register deployments, pools, "
                                  "the gpu limit and the automations first (idempotent)"),
    render_pool: str = typer.Option("cpu", "--render-pool", help="pool of the rendering deployments: cpu, or "
                                    "gpu to render with cuda_ad_rgb on GPU workers"),
    nightly_cron: str = typer.Option(NIGHTLY_CRON, "--nightly-cron", help="cron (UTC) of nightly-evaluation"),
    training_cron: str = typer.Option(TRAINING_CRON, "--training-cron", help="cron (UTC) of scheduled-training"),
    gpu_slots: int | None = typer.Option(None, "--gpu-slots", min=1, help="size of the gpu concurrency limit "
                                         "when it is created (default: GPUs here, at least 1)"),
    resubmissions: int = typer.Option(RESUBMISSIONS, "--resubmissions", min=0, help="times a crashed "
                                      "generate-dataset / render-references run is put back in the queue "
                                      "(it resumes from its store); 0: never"),
    zombie_after: float = typer.Option(ZOMBIE_AFTER_S, "--zombie-after", min=2 * HEARTBEAT_S,
                                       help=f"seconds without a heartbeat (sent every {HEARTBEAT_S} s) after "
                                       "which a flow run is marked Crashed (its worker died)"),
    limit: int | None = typer.Option(None, "--limit", min=1, help="most flow runs at once per pool here"),
    grace_period: float = typer.Option(0.0, "--grace-period", min=0, help="on SIGTERM / Ctrl-C: seconds "
                                       "in-flight flow runs may still finish before they are stopped and "
                                       "marked Crashed (a second signal stops them at once)"),
    scene_root: list[Path] = typer.Option([], "--scene-root", help="directory whose scene files submitted "
                                          "specs may name (repeat); built-in scenes and the shipped configs/ "
                                          "are always allowed, nothing else is"),
    http_port: int | None = typer.Option(None, "--http-port", min=1, max=65535, help="serve /health and the "
                                         "reports under --workdir (/files/...) on this port; artifacts link "
                                         "to them"),
    public_url: str | None = typer.Option(None, "--public-url", help="--http-port's server as the UI's user "
                                          "reaches it (default http://localhost:PORT)"),
    workdir: Path = typer.Option(Path("."), "--workdir", help="directory flow runs start in: relative "
                                 "work_dir values resolve against it"),
) -> None:
    """Register the deployments on the Prefect server and run workers for them.

    Deployments: generate-dataset, render-references, extract-patches, train, scheduled-training,
    evaluate, nightly-evaluation, denoise-store, full-pipeline, on the server at PREFECT_API_URL, plus
    automations that resubmit crashed dataset runs and crash runs whose worker died; then process
    workers for the chosen pools run their flow runs until SIGTERM / Ctrl-C, which stops taking
    work, waits --grace-period and marks what is still running Crashed. Scale out with
    `mcdp serve --no-register --pool gpu` (or cpu) on more machines."""
    pools = _pools(pool)
    if render_pool not in POOLS:
        fail(f"--render-pool: {render_pool!r} is not a pool; use {' or '.join(POOLS)}")
    if schedules not in ("on", "off"):
        fail(f"--schedules: {schedules!r} is neither on nor off")
    if schedules == "on" and config is None:
        fail("--schedules on: the scheduled runs need a run config; give --config")
    # resolved first, so the config's relative paths are absolute wherever a flow run starts
    defaults = load_run_config(config.resolve(), "mcdp serve") if config is not None else None
    if runs_dir is not None:
        if defaults is None:
            fail("--runs-dir: it replaces the work_dir of --config; give --config too")
        defaults = defaults.model_copy(update={"work_dir": str(runs_dir)})
    url = _api(quiet_logs=False, reachable=register)
    from services import infra
    from services.serve import polling, serve_http, until_signal
    from services.serve import register as register_all
    from services.serve import work as work_pools

    say = lambda line: err.print(line, highlight=False)  # noqa: E731
    names: list[str] = []
    if register:
        names = asyncio.run(register_all(
            defaults, render_pool=render_pool, nightly_cron=nightly_cron, training_cron=training_cron,
            schedules=schedules == "on", working_dir=str(workdir.resolve()),
            gpu_slots=gpu_slots or max(infra.visible_gpus(), 1), resubmissions=resubmissions,
            zombie_after_s=zombie_after, say=say))
        say(f"[green]registered[/] {len(names)} deployments on {url}")
        if schedules == "off":
            say("[yellow]note[/]: the nightly-evaluation and scheduled-training schedules are paused "
                "(`--schedules on` runs them)")
    for root in scene_root:
        if not root.is_dir():
            say(f"[yellow]note[/]: --scene-root {root} is not a directory (yet); scenes under it are allowed")
    workers: list = []
    if http_port is not None:
        serve_http(http_port, workdir, public_url, lambda: polling(workers))
        say(f"serving /health and the reports under {workdir.resolve()} on port {http_port}")
    print(json.dumps({"api": url, "deployments": names, "pools": pools if work else [],
                      "http_port": http_port}), flush=True)
    if work:
        stopped = asyncio.run(work_pools(pools, limit, grace_period, [r.resolve() for r in scene_root], say,
                                         started=workers.extend))
        say(f"stopped; {len(stopped)} flow run(s) marked Crashed" if stopped else "stopped")
    elif http_port is not None:
        asyncio.run(until_signal())


def submit(
    spec: Path = typer.Argument(..., help="run config (kind: run_config) or perturbation space "
                                "(kind: perturbation_space: run with default settings, named after the file)"),
    deployment: str = typer.Option(DEFAULT_DEPLOYMENT, "--deployment", "-d",
                                   help=f"one of: {', '.join(DEPLOYMENTS)}"),
    param: list[str] = typer.Option([], "--param", "-p", help="KEY=VALUE: a flow parameter (store_path, "
                                    "model_path, ...) or config.SECTION.FIELD=VALUE; VALUE is read as JSON "
                                    "when it parses"),
    wait: bool = typer.Option(False, "--wait", help=f"follow the run to its end; {STATES_HELP}"),
) -> None:
    """Submit a run config (or a perturbation space, run with default settings) as a flow run of
    a deployment.

    SPEC is validated here first (same errors as `mcdp validate`, exit 2); then a flow run is
    created on the server at PREFECT_API_URL and its id and UI URL are printed."""
    from schemas.io import SpecError
    from schemas.run import RunConfig
    from schemas.spec import PerturbationSpace
    from services.deployments import lookup
    from services.submit import as_run_config, parameters

    model = load_spec(spec)
    if not isinstance(model, (RunConfig, PerturbationSpace)):
        fail(f"{spec}: `mcdp submit` takes a run_config or a perturbation_space (got {model.kind})")
    cfg = as_run_config(model, spec)
    try:
        dep = lookup(deployment)
    except KeyError as exc:
        fail(f"--deployment: {exc.args[0]}")
    url = _api()
    try:
        params = parameters(cfg, param, dep, str(spec))
    except SpecError as exc:
        fail(str(exc))
    from prefect.exceptions import ObjectNotFound

    from services.runs import exit_code, follow, run_url
    from services.submit import create_run

    try:
        run = create_run(dep, params)
    except ObjectNotFound:
        fail(f"deployment {dep.full_name} is not registered on {url}; start `mcdp serve`", 1)
    out = {"flow_run_id": str(run.id), "name": run.name, "deployment": dep.full_name, "url": run_url(run.id)}
    err.print(f"[green]submitted[/] {dep.full_name}: flow run {run.name} {run.id}\n  {out['url']}", highlight=False)
    if not wait:
        print(json.dumps(out))
        return
    nodes = asyncio.run(follow(run.id, err))
    state = nodes[0].run.state_type
    out["state"] = state.value if state else None
    print(json.dumps(out))
    raise typer.Exit(exit_code(state))


def status(run_id: str = typer.Argument(..., help="flow run id")) -> None:
    """Show a flow run's state, its subflow runs and task runs.

    The last stdout line is JSON; exit 0 whatever the run's state."""
    rid = _run_id(run_id)
    _api()
    from prefect.exceptions import ObjectNotFound

    from services.runs import read_tree, run_url

    try:
        nodes = asyncio.run(read_tree(rid))
    except ObjectNotFound:
        fail(f"no flow run {rid} on the server", 1)
    table = Table("flow", "run", "state", "run time", "task runs")
    for n in nodes:
        tasks = ", ".join(f"{k.lower()} {v}" for k, v in sorted(n.tasks.items())) or "-"
        table.add_row(n.label, n.run.name, n.state, n.run_time, tasks)
    err.print(table)
    err.print(run_url(rid), highlight=False)
    print(json.dumps({"flow_run_id": str(rid), "state": nodes[0].state, "url": run_url(rid),
                      "runs": [n.as_dict() for n in nodes]}))


def cancel(run_id: str = typer.Argument(..., help="flow run id")) -> None:
    """Cancel a flow run.

    Its worker stops the run's process; exit 1 when the server refuses (e.g. the run ended)."""
    rid = _run_id(run_id)
    _api()
    from prefect.exceptions import ObjectNotFound

    from services.runs import cancel as cancel_run

    try:
        accepted, reason = asyncio.run(cancel_run(rid))
    except ObjectNotFound:
        fail(f"no flow run {rid} on the server", 1)
    print(json.dumps({"flow_run_id": str(rid), "cancelling": accepted, "reason": reason}))
    if not accepted:
        fail(f"flow run {rid} was not cancelled: {reason or 'refused by the server'}", 1)
    err.print(f"[green]cancelling[/] flow run {rid}")


def server(host: str = typer.Option("127.0.0.1", "--host", help="address to listen on (0.0.0.0: every "
                                   "interface)"),
           port: int = typer.Option(4200, "--port", min=1, max=65535)) -> None:
    """Run the Prefect server (API, UI, scheduler and the other services) with mcdp's check on new
    flow runs: an mcdp deployment's run whose config breaks a rule of the models (cross-field
    ones included) is refused (422, the field named) and never created.

    Settings are Prefect's (PREFECT_SERVER_*: database, auth string, retention); secrets may come
    from files (PREFECT_SERVER_DATABASE_PASSWORD_FILE, PREFECT_SERVER_API_AUTH_STRING_FILE)."""
    from services.env import SecretFileError, load_secret_files

    try:
        load_secret_files()
    except SecretFileError as exc:
        fail(str(exc))
    from services.api_server import run

    run(host, port)


def register(app: typer.Typer) -> None:
    for command in (server, serve, submit, status, cancel):
        app.command()(command)

