"""`mcdp models export --format tza` and `mcdp denoise --model X.tza|X.pt|oidn:NAME` through the
CLI, on EXRs that `mcdp export` wrote from the pipeline's own renders."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from pipeline.export.exr import read_exr, write_exr
from pipeline.oidn.checkpoint import NOTICE, save_oidn_checkpoint
from pipeline.oidn.denoiser import OIDNNetwork
from pipeline.oidn.network import to_weights
from pipeline.oidn.runtime import run_filter
from pipeline.oidn.tza import read_tza
from pipeline.score.metrics import relmse
from services.cli import app

runner = CliRunner()


def _summary(res) -> dict:
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def exported(tiny_store, tmp_path_factory) -> Path:
    """The full-buffer EXR (every layer with variances) of a test item at 4 spp, by `mcdp export`."""
    out = tmp_path_factory.mktemp("exr")
    files = _summary(runner.invoke(app, ["export", tiny_store, "--item", "4", "--out", str(out)]))["files"]
    return Path(next(f for f in files if f.endswith("_full_spp004.exr")))


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> tuple[Path, OIDNNetwork]:
    """An OIDN-family checkpoint of a modified colour+albedo+normal network (what fine-tuning writes)."""
    net = OIDNNetwork.stock("rt_hdr_alb_nrm")
    gen = torch.Generator().manual_seed(3)
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(1 + 0.05 * torch.randn(p.shape, generator=gen))
    path = tmp_path_factory.mktemp("ckpt") / "tuned.pt"
    save_oidn_checkpoint(path, net, steps=7, extra={"note": "perturbed"})
    return path, net


@pytest.mark.pipeline_data
def test_export_tza_and_denoise_inside_oidn(exported, tuned, tmp_path):
    ckpt, net = tuned
    summary = _summary(runner.invoke(app, ["models", "export", str(ckpt), "--format", "tza",
                                           "--out", str(tmp_path / "tuned.tza")]))
    assert summary["files"] == [str(tmp_path / "tuned.tza")] and summary["network"] == "rt_hdr_alb_nrm"
    assert (tmp_path / "tuned.NOTICE").read_text() == NOTICE
    weights = read_tza((tmp_path / "tuned.tza").read_bytes())
    assert all(np.array_equal(weights[k], v.astype(np.float16)) for k, v in to_weights(net.model).items())

    res = runner.invoke(app, ["denoise", "--color", str(exported), "--model", str(tmp_path / "tuned.tza"),
                              "--out", str(tmp_path / "tza.exr"), "--threads", "1"])
    assert _summary(res)["engine"] == "oidn" and "ignoring layers" in res.output and "depth" in res.output
    by_tza = read_exr(str(tmp_path / "tza.exr"))["color"]
    buffers = read_exr(str(exported))
    torch_out = net.denoise(buffers["color"], buffers["albedo"], buffers["normal"])
    assert relmse(by_tza, torch_out) <= 1e-5
    assert relmse(by_tza, run_filter({k: buffers[k] for k in ("color", "albedo", "normal")}, hdr=True)) > 1e-4
    _summary(runner.invoke(app, ["denoise", "--color", str(exported), "--model", str(ckpt),
                                 "--out", str(tmp_path / "pt.exr")]))
    assert np.array_equal(read_exr(str(tmp_path / "pt.exr"))["color"], by_tza)  # the .pt runs the same blob


@pytest.mark.pipeline_data
def test_colour_alone_and_clean_aux_pipelines(exported, tmp_path):
    buffers = read_exr(str(exported))
    write_exr(str(tmp_path / "color.exr"), {"color": buffers["color"]}, {})
    summary = _summary(runner.invoke(app, ["denoise", "--color", str(tmp_path / "color.exr"),
                                           "--out", str(tmp_path / "c.exr")]))
    assert summary["model"] == "oidn:rt_hdr"
    stock = run_filter({"color": buffers["color"]}, hdr=True)
    assert np.array_equal(read_exr(str(tmp_path / "c.exr"))["color"], stock)

    summary = _summary(runner.invoke(app, ["models", "export", "oidn:rt_hdr_calb_cnrm_large",
                                           "--out", str(tmp_path / "clean.tza")]))
    assert [Path(f).name for f in summary["files"]] == ["clean.tza", "clean.albedo.tza", "clean.normal.tza"]
    _summary(runner.invoke(app, ["denoise", "--color", str(exported), "--model", str(tmp_path / "clean.tza"),
                                 "--out", str(tmp_path / "clean.exr")]))
    aux = {k: run_filter({k: buffers[k]}) for k in ("albedo", "normal")}  # OIDN's clean-aux pipeline, high
    expected = run_filter({"color": buffers["color"], **aux}, hdr=True, cleanAux=True)
    assert np.array_equal(read_exr(str(tmp_path / "clean.exr"))["color"], expected)


@pytest.mark.pipeline_data
def test_bad_models_and_missing_layers_end_in_one_line(exported, tmp_path, tiny_store):
    write_exr(str(tmp_path / "color.exr"), {"color": read_exr(str(exported))["color"]}, {})
    cases = [(["models", "export", "oidn:rt_hdr", "--format", "onnx", "--out", str(tmp_path / "m.tza")], "--format"),
             (["models", "export", "oidn:rt_hdr", "--out", str(tmp_path / "m.bin")], "must end in .tza"),
             (["models", "export", "oidn:rt_nope", "--out", str(tmp_path / "m.tza")], "unknown OIDN network"),
             (["models", "export", str(tmp_path / "none.pt"), "--out", str(tmp_path / "m.tza")], "no such model"),
             (["denoise", "--color", str(tmp_path / "color.exr"), "--model", "oidn:rt_hdr_alb_nrm",
               "--out", str(tmp_path / "o.exr")], "pass --albedo, --normal"),
             (["denoise", "--color", str(tmp_path / "color.exr"), "--model", str(exported),
               "--out", str(tmp_path / "o.exr")], "--model")]
    (tmp_path / "bad.tza").write_bytes(b"not a tza")
    cases.append((["denoise", "--color", str(tmp_path / "color.exr"), "--model", str(tmp_path / "bad.tza"),
                   "--out", str(tmp_path / "o.exr")], "TZA"))
    for args, needle in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2 and needle in res.output, (args, res.output)
        assert len(res.output.strip().splitlines()) == 1, res.output
