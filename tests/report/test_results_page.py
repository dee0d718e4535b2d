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


def test_fine_tuned_oidn_networks_are_set_against_their_stock_network(tmp_path):
    from pipeline.report.results_tables import Rows, fine_tune_table, fine_tunes
    from schemas.report import EvaluationReport

    report = EvaluationReport.model_validate_json((RESULTS / "quickstart.json").read_text())
    report.methods = [m.model_copy(update={"stock": "oidn-high-aux"}) if m.name == "oidn-tuned" else m
                      for m in report.methods]
    pairs = fine_tunes(report)
    stock = pairs["oidn-tuned"]  # the mode that runs rt_hdr_alb_nrm, under the name the report keeps
    assert "oidn-high-aux" in [stock, *next(m.same_as for m in report.methods if m.name == stock)]
    rows = Rows(report)
    table = fine_tune_table(rows, ["living_room"], pairs)
    mine, base = rows.get("oidn-tuned", "living_room", 8), rows.get(stock, "living_room", 8)
    line = next(t for t in table if t.startswith(f"| oidn-tuned / {stock} | 8 |"))
    assert f"{mine.relmse / base.relmse:.2f} ({mine.relmse_corrected / base.relmse_corrected:.2f})" in line
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "quickstart.json").write_text(report.model_dump_json())
    assert "OIDN fine-tuned against stock OIDN" in results_markdown(kept)
