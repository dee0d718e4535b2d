"""docs/results.md is checkable: it regenerates from the JSONs kept in docs/results/ to the same
text, and names no machine's path."""
import re

from pipeline.report.results_page import plain, results_markdown
from tests.conftest import REPO

RESULTS = REPO / "docs" / "results"


def test_results_page_regenerates_from_the_kept_jsons():
    assert (RESULTS / "quickstart.json").is_file(), "docs/results/quickstart.json missing: see docs/evaluation.md"
    page = (REPO / "docs" / "results.md").read_text()
    notes = (REPO / "docs" / "results-notes.md").read_text()
    assert results_markdown(RESULTS, notes) == page, "docs/results.md is stale: run `make results`"
    assert not re.search(r"(?<![\w.])/(work|home|tmp|root|Users|mnt)/", page)


def test_plain_cuts_absolute_paths_to_their_names():
    text = "source /work/main/runs/quickstart/dataset.zarr item 6, model /home/u/models/library-full.pt"
    assert plain(text) == "source dataset.zarr item 6, model library-full.pt"
    assert plain("runs/quickstart/report.json and 1/2 spp") == "runs/quickstart/report.json and 1/2 spp"


def test_the_documented_command_keeps_a_report_and_writes_the_page(tmp_path):
    from typer.testing import CliRunner

    from services.cli import app

    notes = REPO / "docs" / "results-notes.md"
    out = tmp_path / "results.md"
    res = CliRunner().invoke(app, ["study", "results", "--dir", str(tmp_path / "kept"), "--out", str(out),
                                   "--quickstart", str(RESULTS / "quickstart.json"), "--notes", str(notes)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "kept" / "quickstart.json").is_file()
    assert out.read_text() == results_markdown(tmp_path / "kept", notes.read_text())
    assert "## `make demo`" in out.read_text() and "docs/results/quickstart.json" in out.read_text()
    bad = CliRunner().invoke(app, ["study", "results", "--dir", str(tmp_path), "--report", str(tmp_path / "no.json")])
    assert bad.exit_code == 2 and "--report: no such file" in bad.output
