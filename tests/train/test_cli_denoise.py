"""`mcdp denoise` through typer's runner, on an app with only that command registered."""
import json

import numpy as np
import torch
import typer
from typer.testing import CliRunner

from pipeline.export.exr import read_exr, write_exr
from pipeline.train.checkpoint import load_denoiser
from services.cli_denoise import register
from tests.train.helpers import resealed

app = typer.Typer()
register(app)
app.command("noop", hidden=True)(lambda: None)  # keeps `denoise` a subcommand, as in `mcdp`
runner = CliRunner()


def test_denoise_a_full_exr_and_split_files(trained, held_out, tmp_path):
    buffers = held_out[0].buffers(4)
    full = tmp_path / "item000100_full_spp004.exr"
    write_exr(str(full), buffers, {"item": 100, "half": "full", "spp": 4})
    res = runner.invoke(app, ["denoise", "--model", trained, "--color", str(full), "--out", str(tmp_path / "a.exr"),
                              "--tile", "16"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout.strip().splitlines()[-1])["width"] == 40
    expected = load_denoiser(trained).denoise(buffers)
    out = read_exr(str(tmp_path / "a.exr"))
    assert list(out) == ["color"]
    np.testing.assert_allclose(out["color"], expected, rtol=1e-5, atol=1e-5)

    files = {}
    for feature in ("color", "albedo", "normal", "depth", "visibility"):
        files[feature] = tmp_path / f"{feature}.exr"
        write_exr(str(files[feature]), {k: v for k, v in buffers.items() if k.removesuffix("_var") == feature}, {})
    args = ["denoise", "--model", trained, "--out", str(tmp_path / "b.exr")]
    for feature, path in files.items():
        args += [f"--{feature}", str(path)]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    np.testing.assert_array_equal(read_exr(str(tmp_path / "b.exr"))["color"], expected)  # one tile, as expected

    res = runner.invoke(app, args[:-2])  # without --visibility
    assert res.exit_code == 2 and "visibility, visibility_var" in res.output
    small = {"albedo": buffers["albedo"][:8], "albedo_var": buffers["albedo_var"][:8]}
    write_exr(str(tmp_path / "small.exr"), small, {})
    res = runner.invoke(app, [*args, "--albedo", str(tmp_path / "small.exr")])
    assert res.exit_code == 2 and "albedo" in res.output and "disagree" in res.output
    res = runner.invoke(app, [*args, "--depth", str(files["normal"])])
    assert res.exit_code == 2 and "no 'depth' layer" in res.output


def _full_exr(tmp_path, buffers, name="in.exr"):
    write_exr(str(tmp_path / name), buffers, {"item": 100, "half": "full", "spp": 4})
    return str(tmp_path / name)


def _one_line_error(res, code: int, *needles: str) -> None:
    assert res.exit_code == code, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert all(n in lines[0] for n in needles), res.output


class _Payload:
    pass


def test_malformed_checkpoints_are_refused_in_one_line(trained, held_out, tmp_path):
    full = _full_exr(tmp_path, held_out[0].buffers(4))
    ckpt = torch.load(trained, weights_only=True)
    raw = open(trained, "rb").read()
    cases = {"truncated.pt": raw[: len(raw) // 2], "random.pt": np.random.default_rng(0).bytes(4096)}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
    torch.save([1, 2, 3], tmp_path / "list.pt")
    torch.save({"payload": _Payload()}, tmp_path / "pickle.pt")
    torch.save(resealed({k: v for k, v in ckpt.items() if k != "state_dict"}), tmp_path / "nostate.pt")
    nan = {**ckpt, "state_dict": {k: v.clone() for k, v in ckpt["state_dict"].items()}}
    next(v for v in nan["state_dict"].values() if v.is_floating_point())[0] = float("nan")
    torch.save(resealed(nan), tmp_path / "nan.pt")
    torch.save(nan, tmp_path / "altered.pt")  # the weight changed, the digest did not
    (tmp_path / "passwd.pt").write_bytes(b"root:x:0:0:root:/root:/bin/bash\n")
    expect = {"truncated.pt": "not a checkpoint this code can read", "random.pt": "not a checkpoint",
              "list.pt": "holds a list", "pickle.pt": "not a checkpoint", "nostate.pt": "state_dict",
              "nan.pt": "1 weights are NaN or infinite", "altered.pt": "does not match its digest",
              "passwd.pt": "not a checkpoint this code can read", "/etc/passwd": "not a checkpoint"}
    for name, message in expect.items():  # tmp_path / "/etc/passwd" is /etc/passwd
        res = runner.invoke(app, ["denoise", "--model", str(tmp_path / name), "--color", full,
                                  "--out", str(tmp_path / "out.exr")])
        _one_line_error(res, 2, "--model", message)
    assert not (tmp_path / "out.exr").exists()


def test_malformed_exrs_are_refused_in_one_line(trained, tmp_path):
    from tests.export.malformed import huge_window, truncated

    (tmp_path / "text.exr").write_text("no image here")
    cut = truncated(tmp_path / "cut.exr", {"color": np.ones((64, 64, 3), np.float32)})
    cases = {huge_window(tmp_path / "huge.exr"): "data window", tmp_path / "text.exr": "not an OpenEXR file",
             cut: "cut.exr"}
    for path, message in cases.items():
        res = runner.invoke(app, ["denoise", "--model", trained, "--color", str(path), "--out", str(tmp_path / "o")])
        assert res.exit_code == 2 and "--color: cannot read" in res.output and message in res.output, res.output


def test_non_finite_inputs_and_outputs_exit_non_zero_with_the_count(trained, held_out, tmp_path):
    buffers = {k: v.copy() for k, v in held_out[0].buffers(4).items()}
    h, w = buffers["color"].shape[:2]
    buffers["color"][:2, :10] = np.nan  # 20 of 1280 pixels: 1.6%
    buffers["normal_var"][5, 5] = np.inf
    full = _full_exr(tmp_path, buffers)
    args = ["denoise", "--model", trained, "--color", full, "--out", str(tmp_path / "out.exr")]
    _one_line_error(runner.invoke(app, args), 2, f"21 of {h * w} input pixels", "--max-nonfinite 0.01")
    res = runner.invoke(app, [*args, "--max-nonfinite", "0.05"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout.strip().splitlines()[-1])["nonfinite_input_pixels"] == 21
    assert np.isfinite(read_exr(str(tmp_path / "out.exr"))["color"]).all()

    ckpt = torch.load(trained, weights_only=True)
    ckpt["state_dict"] = {k: v * 1e30 if v.is_floating_point() and v.ndim == 4 else v
                          for k, v in ckpt["state_dict"].items()}  # finite weights, overflowing activations
    torch.save(resealed(ckpt), tmp_path / "wild.pt")
    (tmp_path / "out.exr").unlink()
    res = runner.invoke(app, ["denoise", "--model", str(tmp_path / "wild.pt"), "--color", _full_exr(
        tmp_path, held_out[0].buffers(4), "clean.exr"), "--out", str(tmp_path / "out.exr")])
    _one_line_error(res, 3, f"of {h * w} pixels with NaN or infinite values", "nothing written")
    assert not (tmp_path / "out.exr").exists()


def _plain_rgb(path, image: np.ndarray) -> None:
    """An EXR as any renderer writes one: channels R, G, B, A, no layer names."""
    import OpenEXR

    channels = {c: np.ascontiguousarray(image[..., i], dtype=np.float32) for i, c in enumerate("RGB")}
    channels["A"] = np.ones(image.shape[:2], dtype=np.float32)
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, channels) as f:
        f.write(str(path))


def test_plain_renders_get_the_oidn_model_their_layers_allow(trained_albedo_normal, held_out, tmp_path, monkeypatch):
    from pipeline.oidn.checkpoint import save_oidn_checkpoint
    from pipeline.oidn.denoiser import OIDNNetwork
    from pipeline.train import shipped

    models = tmp_path / "models"
    models.mkdir()
    monkeypatch.setattr(shipped, "MODELS_DIR", models)  # no fine-tune shipped: OIDN's stock networks
    buffers = held_out[1].buffers(8)
    for name in ("color", "albedo", "normal"):
        _plain_rgb(tmp_path / f"{name}.exr", buffers[name])
    args = ["denoise", "--color", str(tmp_path / "color.exr"), "--out", str(tmp_path / "out.exr")]
    aux = ["--albedo", str(tmp_path / "albedo.exr"), "--normal", str(tmp_path / "normal.exr")]
    for extra, network in [([], "rt_hdr"), (aux, "rt_hdr_alb_nrm")]:
        res = runner.invoke(app, [*args, *extra])
        assert res.exit_code == 0, res.output
        summary = json.loads(res.stdout.strip().splitlines()[-1])
        assert summary["model"] == f"oidn:{network}" and summary["engine"] == "oidn"
    save_oidn_checkpoint(models / shipped.SHIPPED_OIDN["rt_hdr_alb_nrm"], OIDNNetwork.stock("rt_hdr_alb_nrm"), steps=1)
    full = tmp_path / "full.exr"
    write_exr(str(full), buffers, {"half": "full"})
    res = runner.invoke(app, ["denoise", "--color", str(full), "--out", str(tmp_path / "full_out.exr")])
    assert res.exit_code == 0, res.output  # every pipeline layer: the shipped fine-tune, the rest ignored
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["model"] == str(models / "library-rt-hdr-alb-nrm.pt") and "ignoring layers" in res.stderr
    res = runner.invoke(app, ["denoise", "--model", trained_albedo_normal, *args[1:], *aux])  # KPCN, when named
    assert res.exit_code == 0 and json.loads(res.stdout.strip().splitlines()[-1])["feature_set"] == "albedo_normal"
    expected = load_denoiser(trained_albedo_normal).denoise(buffers)
    np.testing.assert_allclose(read_exr(str(tmp_path / "out.exr"))["color"], expected, rtol=1e-5, atol=1e-5)


def test_an_output_that_is_an_input_is_refused_and_the_input_kept(trained, held_out, tmp_path, monkeypatch):
    buffers = held_out[0].buffers(4)
    full = _full_exr(tmp_path, buffers)
    albedo = tmp_path / "albedo.exr"
    write_exr(str(albedo), {"albedo": buffers["albedo"], "albedo_var": buffers["albedo_var"]}, {})
    (tmp_path / "link.exr").symlink_to(full)
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "sub")
    before = {p: p.read_bytes() for p in (tmp_path / "in.exr", albedo)}
    for out, option in [(full, "--color"), (str(tmp_path / "link.exr"), "--color"), ("../albedo.exr", "--albedo"),
                        (trained, "--model")]:
        res = runner.invoke(app, ["denoise", "--model", trained, "--color", full, "--albedo", str(albedo),
                                  "--out", out])
        _one_line_error(res, 2, f"--out: {out} is the {option} input")
    assert {p: p.read_bytes() for p in before} == before
