"""Fine-tuning OIDN's own network (``training.init_from: oidn:NETWORK``) on the rendered tiny store."""
import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from pipeline.export.exr import read_exr, write_exr
from pipeline.patches.dataset import PatchChunks
from pipeline.patches.extract import extract_store
from pipeline.score.aggregate import mean
from pipeline.score.loop import score
from pipeline.score.method import Method
from pipeline.score.metrics import relmse
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import read_checkpoint
from pipeline.train.family import training_arrays
from pipeline.train.loop import train
from pipeline.train.loss import training_loss
from pipeline.train.oidn_net import OidnNet
from pipeline.train.preprocess import sanitize, to_tensors
from schemas.run import PatchConfig, TrainingConfig

NETWORK = "rt_hdr_alb_nrm"  # what OIDN runs at quality high on colour + noisy albedo + normal


@pytest.fixture(scope="module")
def fine_tuned(tiny_store, tmp_path_factory):
    """(store, patch store, run dir, model.pt) of a 12-step fine-tune of OIDN's default network."""
    store = DatasetStore(tiny_store)
    out = tmp_path_factory.mktemp("oidn-ft")
    patches = extract_store(store, PatchConfig(size=16, per_item=2, seed=0), str(out / "patches.zarr"))["path"]
    cfg = TrainingConfig(init_from=f"oidn:{NETWORK}", steps=12, batch_size=4, learning_rate=1e-4, augment=False,
                         validate_every=6, device="cpu")
    return store, patches, out / "run", train(patches, cfg, str(out / "run"), validation=tiny_store)


def _relmse(fn, items) -> float:
    return mean(score([Method("m", fn)], items, metrics=("relmse",)), "relmse")


@pytest.mark.pipeline_data
def test_step_zero_is_stock_oidn_and_best_is_never_worse(fine_tuned):
    from pipeline.evaluate.oidn import oidn_denoise
    from pipeline.train.checkpoint import Denoiser

    store, _, run, model = fine_tuned
    log = json.loads((run / "loss.json").read_text())
    first = log["validations"][0]
    assert first["step"] == 0 and [v["step"] for v in log["validations"]] == [0, 6, 12]
    validation = [store.read_item(i) for i in store.complete_items("validation")]
    stock = _relmse(lambda b: oidn_denoise(b, "high", "aux"), validation)  # OIDN itself, the oidn-high-aux mode
    assert first["relmse"] == pytest.approx(stock, rel=1e-4)
    torch_stock = Denoiser(OidnNet.stock(NETWORK), TrainingConfig(oidn_network=NETWORK), 0, torch.device("cpu"))
    assert first["relmse"] == pytest.approx(_relmse(torch_stock.denoise, validation), rel=1e-9)
    best = read_checkpoint(model)["extra"]["validation"]
    assert best["relmse"] == min(v["relmse"] for v in log["validations"]) <= first["relmse"]


@pytest.mark.pipeline_data
def test_a_few_steps_lower_the_training_loss(fine_tuned):
    _, patches, run, _ = fine_tuned
    chunks = PatchChunks(patches, training_arrays(TrainingConfig(oidn_network=NETWORK)))
    assert chunks.names == ["color", "albedo", "normal", "exposure", "reference"]
    batch = to_tensors(sanitize({k: np.concatenate([c[k] for c in chunks]) for k in chunks.names})[0], chunks.names)
    last = OidnNet(NETWORK)
    last.load_state_dict(read_checkpoint(str(run / "last.pt"))["state_dict"])
    with torch.no_grad():
        before = training_loss("l1_msssim", OidnNet.stock(NETWORK)(batch), batch)
        after = training_loss("l1_msssim", last(batch), batch)
    assert after < before


@pytest.mark.pipeline_data
def test_the_checkpoint_carries_its_origin_and_denoises_through_mcdp_denoise(fine_tuned, tmp_path):
    import typer

    from pipeline.train.checkpoint import load_denoiser
    from services.cli_denoise import register

    store, _, _, model = fine_tuned
    ckpt = read_checkpoint(model)
    cfg = TrainingConfig.model_validate(ckpt["config"])
    assert cfg.oidn_network == NETWORK and cfg.loss == "l1_msssim" and cfg.learning_rate == 1e-4
    assert cfg.ema_decay == 0.99  # OIDN_DEFAULTS: the config leaves it unset
    oidn = ckpt["extra"]["oidn"]
    assert oidn["network"] == NETWORK and oidn["inputs"] == "albedo_normal" and "Apache License" in oidn["notice"]
    assert ckpt["extra"]["data_source"]["render_fingerprint"] == store.attrs["fingerprint"]
    assert ckpt["extra"]["init_from"]["path"] == f"oidn:{NETWORK}" and ckpt["features"] == {
        "color": 3, "albedo": 3, "normal": 3}
    denoiser = load_denoiser(model)
    assert isinstance(denoiser.model, OidnNet)

    item = store.read_item(store.complete_items("test")[0])
    buffers = item.buffers(item.total_spps[1])
    files = {}
    for name in ("color", "albedo", "normal"):
        files[name] = tmp_path / f"{name}.exr"
        write_exr(str(files[name]), {name: buffers[name]}, {})
    app = typer.Typer()
    register(app)
    app.command("noop", hidden=True)(lambda: None)
    args = ["denoise", "--model", model, "--out", str(tmp_path / "out.exr")]
    res = CliRunner().invoke(app, [*args, *(a for n, p in files.items() for a in (f"--{n}", str(p)))])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout.strip().splitlines()[-1])["engine"] == "oidn"  # run inside OIDN itself
    torch_out = denoiser.denoise({k: buffers[k] for k in files})
    assert relmse(read_exr(str(tmp_path / "out.exr"))["color"], torch_out) <= 1e-5  # OIDN's fp16 weights


@pytest.mark.pipeline_data
def test_the_fine_tune_exports_as_tza_that_oidn_runs_as_torch_does(fine_tuned, tmp_path):
    from pipeline.oidn.engine import load_model
    from pipeline.train.checkpoint import load_denoiser
    from services.cli import app

    store, _, _, model = fine_tuned
    res = CliRunner().invoke(app, ["models", "export", model, "--format", "tza", "--out", str(tmp_path / "ft.tza")])
    assert res.exit_code == 0, res.output
    assert "Apache License" in (tmp_path / "ft.NOTICE").read_text()
    item = store.read_item(store.complete_items("test")[0])
    buffers = {k: item.buffers(item.total_spps[1])[k] for k in ("color", "albedo", "normal")}
    ours = load_model(str(tmp_path / "ft.tza")).denoise(buffers)
    assert relmse(ours, load_denoiser(model).denoise(buffers)) <= 1e-5
    from pipeline.evaluate.oidn import oidn_denoise

    assert relmse(ours, oidn_denoise(item.buffers(item.total_spps[1]), "high", "aux")) > 1e-6  # not the stock net


def test_an_unknown_network_is_refused_in_one_line_naming_the_valid_ones(tmp_path):
    from schemas.io import SpecError, load

    path = tmp_path / "run.yaml"
    path.write_text("kind: run_config\ndataset: {space: kitchen}\ntraining: {init_from: 'oidn:rt_hdr_huge'}\n")
    with pytest.raises(SpecError) as err:
        load(path)
    message = str(err.value)
    assert "\n" not in message and "training.init_from" in message and "rt_hdr_huge" in message
    assert "oidn:rt_hdr_alb_nrm" in message and "oidn:rt_hdr_calb_cnrm_large" in message


@pytest.mark.pipeline_data
def test_the_evaluation_runs_the_fine_tune_inside_oidn(fine_tuned):
    from pipeline.evaluate.catalog import model_entry
    from pipeline.train.checkpoint import load_denoiser
    from schemas.run import ModelSpec

    store, _, _, model = fine_tuned
    entry = model_entry(ModelSpec(name="oidn-tuned", path=model), "cpu", threads=2)
    assert entry.info.device == "cpu (in OIDN, 2 threads)" and entry.info.params > 9e5  # the default U-Net
    item = store.read_item(store.complete_items("test")[0])
    buffers = item.buffers(item.total_spps[-1])
    assert relmse(entry.method.fn(buffers), load_denoiser(model).denoise(buffers)) <= 1e-5


def test_a_network_reads_only_its_own_inputs_whatever_else_the_batch_holds():
    torch.manual_seed(0)
    net = OidnNet("rt_hdr")  # colour alone
    colour = {"color": torch.rand(1, 3, 32, 32)}
    with torch.no_grad():
        alone = net(colour)
        more = net({**colour, "albedo": torch.rand(1, 3, 32, 32), "normal": torch.rand(1, 3, 32, 32)})
    assert torch.equal(alone, more)
