import numpy as np
import pytest

from pipeline.evaluate.catalog import model_entry
from pipeline.store.synthetic import synthetic_item
from pipeline.train.cost import model_cost
from pipeline.train.loop import train
from schemas.run import ModelSpec
from tests.evaluate.conftest import TINY_TRAINING


@pytest.fixture(scope="module")
def held_out():
    return synthetic_item(40, height=24, width=28, ladder=[1, 2, 4], split="validation")


def test_model_entry_and_kernel_split(synthetic_patches, held_out, tmp_path):
    path = train(synthetic_patches, TINY_TRAINING, str(tmp_path / "kpcn"))
    entry = model_entry(ModelSpec(name="kpcn", path=path))
    cost = model_cost(TINY_TRAINING)
    assert (entry.info.family, entry.info.device, entry.info.source) == ("model", "cpu", path)
    assert entry.info.params == cost.params > 0 and entry.info.flops_per_mpx == cost.flops_per_mpx > 0
    buffers, ref = held_out.buffers(4), held_out.reference
    out = entry.method.fn(buffers)
    kernels = entry.method.split
    split = kernels(buffers, ref)
    np.testing.assert_allclose(split.output, out, rtol=1e-6, atol=1e-7)
    # the kernels are linear in what they filter: on the noisy colour they give the output back,
    # on a constant image (softmax kernels sum to 1) that constant: no bias
    np.testing.assert_allclose(kernels(buffers, buffers["color"]).filtered_reference, out, rtol=1e-4, atol=1e-5)
    flat = np.full_like(ref, 0.7)
    np.testing.assert_allclose(kernels(buffers, flat).filtered_reference, flat, rtol=1e-5)
    assert not np.allclose(split.filtered_reference, ref)  # a real image is blurred: bias


def test_kernel_split_is_none_for_a_factorised_model(synthetic_patches, held_out, tmp_path):
    cfg = TINY_TRAINING.model_copy(update={"factorize": True, "steps": 2})
    entry = model_entry(ModelSpec(name="fact", path=train(synthetic_patches, cfg, str(tmp_path / "f"))))
    assert entry.method.split(held_out.buffers(4), held_out.reference) is None


def test_a_model_its_time_budget_stopped_is_flagged_in_the_report(synthetic_patches, store_report, tmp_path):
    from pipeline.evaluate.catalog import model_entry
    from pipeline.report.summary import headline_markdown
    from pipeline.train.loop import train
    from schemas.report import EvaluationReport
    from schemas.run import ModelSpec
    from tests.evaluate.conftest import TINY_TRAINING

    budgeted = train(synthetic_patches, TINY_TRAINING.model_copy(update={"steps": 50, "time_budget_s": 1e-9}),
                     str(tmp_path / "budgeted"))
    summary = model_entry(ModelSpec(name="budgeted", path=budgeted)).info.training
    assert summary.stopped_by == "time_budget" and summary.steps_planned == 50 and summary.steps_done < 50
    report = EvaluationReport.model_validate_json(open(store_report[1]).read())
    (run_model,) = (m for m in report.methods if m.family == "model")
    assert run_model.training.stopped_by == "steps" and run_model.training.steps_done == TINY_TRAINING.steps
    assert not any("training stopped" in n for n in report.notes)
    flagged = report.model_copy(update={"notes": [summary.describe("budgeted")]})
    assert "budgeted: training stopped by time budget after" in headline_markdown(flagged)
