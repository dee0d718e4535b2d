import numpy as np
import pytest

from pipeline.evaluate.methods import NOISY
from pipeline.evaluate.report import write_report
from pipeline.evaluate.run import evaluate
from pipeline.store import DatasetStore
from schemas.report import EvaluationReport


@pytest.mark.pipeline_data
def test_evaluate_noisy_on_tiny_store(tiny_store, tmp_path):
    store = DatasetStore(tiny_store)
    items = [store.read_item(i) for i in store.complete_items(split="validation")]
    assert items and all(it.split == "validation" for it in items)
    rows, strips = evaluate(items, [NOISY], repeats=1)
    assert sum(r.n_items for r in rows) == sum(len(it.total_spps) for it in items)
    for r in rows:
        assert all(np.isfinite([r.relmse, r.mape, r.ssim, r.psnr])) and r.nonfinite_items == 0
    for scene in {r.scene for r in rows}:
        by_spp = sorted((r.spp, r.relmse) for r in rows if r.scene == scene)
        assert by_spp[-1][1] < by_spp[0][1]  # more samples, closer to the reference
    report = EvaluationReport(store=tiny_store, variant="test", items=[it.index for it in items], results=rows)
    html_path, json_path = write_report(report, strips, str(tmp_path))
    assert EvaluationReport.model_validate_json(open(json_path).read()) == report
    assert open(html_path).read().count("data:image/png;base64,") == 1 + 2 * len(strips)
