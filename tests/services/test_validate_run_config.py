"""`mcdp validate` on run configs: method patterns, paths and held-out scenes checked before any
work, without loading models, scenes or the renderer."""
import json
import subprocess
import sys

import yaml
from typer.testing import CliRunner

from services.cli import app
from tests.conftest import REPO


def _config(tmp_path, **evaluation) -> str:
    doc = yaml.safe_load((REPO / "configs" / "quickstart.yaml").read_text())
    doc["dataset"]["space"] = str(REPO / "configs" / "perturbations" / "living_room.yaml")
    doc["training"]["init_from"] = str(REPO / "models" / "library-full.pt")
    doc["evaluation"] = {**doc.get("evaluation", {}), **evaluation}
    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_a_misspelled_method_names_the_pattern_and_the_known_methods(tmp_path):
    res = CliRunner().invoke(app, ["validate", _config(tmp_path, methods=["*", "!oidn-hgh-*", "oidn-hgh-clean"])])
    assert res.exit_code == 2
    assert "evaluation.methods: method pattern 'oidn-hgh-clean' matches no method" in res.output
    assert "known methods: noisy, gaussian, nlmeans, nfor, oidn-fast-color" in res.output and "kpcn" in res.output


def test_paths_are_checked_and_where_they_resolve_is_said(tmp_path):
    res = CliRunner().invoke(app, ["validate", _config(tmp_path, models=[{"name": "mine", "path": "gone.pt"}],
                                                       methods=["kpcn"])])
    gone = tmp_path / "gone.pt"
    assert res.exit_code == 2 and f"evaluation.models.0.path: '{gone}' not found at {gone}" in res.output
    assert "pattern 'kpcn' matches no method" in res.output  # the model is named 'mine' here
    res = CliRunner().invoke(app, ["validate", _config(tmp_path, held_out_spaces=["perturbations/attic.yaml"])])
    attic = tmp_path / "perturbations" / "attic.yaml"  # beside the config, the one rule
    assert res.exit_code == 2 and f"held_out_spaces.0: '{attic}' not found at {attic}" in res.output
    kitchen = REPO / "configs" / "perturbations" / "kitchen.yaml"
    res = CliRunner().invoke(app, ["validate", _config(tmp_path, held_out_spaces=[str(kitchen)])])
    assert res.exit_code == 0, res.output
    assert f"evaluation.held_out_spaces.0: 'configs/perturbations/kitchen.yaml' is in the repository ({kitchen})" \
        in res.output
    assert f"work_dir resolves against the config file's directory, {tmp_path}" in res.output
    assert json.loads(res.stdout.strip().splitlines()[-1])["valid"] is True


def test_validate_loads_no_model_scene_or_renderer(tmp_path):
    """What keeps `mcdp validate` at a fraction of a second: torch, Mitsuba and USD stay unloaded."""
    code = ("import sys; from typer.testing import CliRunner; from services.cli import app; "
            f"r = CliRunner().invoke(app, ['validate', {_config(tmp_path, methods=['nope'])!r}]); "
            "print(r.exit_code, sorted(m for m in ('torch', 'mitsuba', 'pxr', 'pyoidn') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "2 []"


def test_the_run_model_is_named_by_its_family_and_mcdp_run_refuses_a_pattern_it_cannot_match(tmp_path):
    """A fine-tune of OIDN's network is evaluated as 'oidn-tuned', never 'kpcn': naming the wrong
    one is refused by `mcdp validate` and by `mcdp run` before anything is rendered."""
    doc = yaml.safe_load(open(_config(tmp_path, methods=["noisy", "kpcn"])).read())
    doc["training"]["init_from"] = "oidn:rt_hdr_alb_nrm"
    doc["work_dir"] = str(tmp_path / "runs")
    path = tmp_path / "oidn.yaml"
    path.write_text(yaml.safe_dump(doc))
    for command in ("validate", "run"):
        res = CliRunner().invoke(app, [command, str(path)])
        assert res.exit_code == 2, res.output
        assert "evaluation.methods: method pattern 'kpcn' matches no method" in res.output
        assert "oidn-tuned" in res.output
    assert not (tmp_path / "runs").exists()  # nothing written
    doc["evaluation"]["methods"] = ["noisy", "oidn-tuned"]
    path.write_text(yaml.safe_dump(doc))
    assert CliRunner().invoke(app, ["validate", str(path)]).exit_code == 0
    res = CliRunner().invoke(app, ["validate", _config(tmp_path, methods=["noisy", "oidn-tuned"])])
    assert res.exit_code == 0, res.output  # from a checkpoint: either family, known when it is read
