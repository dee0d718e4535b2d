"""`mcdp denoise` through typer's runner, on an app with only that command registered."""
import json

import numpy as np
import typer
from typer.testing import CliRunner

from pipeline.export.exr import read_exr, write_exr
from pipeline.train.checkpoint import load_denoiser
from services.cli_denoise import register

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
