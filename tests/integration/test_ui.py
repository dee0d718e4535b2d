"""The Prefect UI in headless Chromium (system chromium + chromedriver): start a full-pipeline run
from its deployment page with the served defaults, watch it complete, then find the pipeline's
log lines and the evaluation artifacts (headline, results, report link) on that parent run; the
link opens the report from `mcdp serve --http-port`. The custom-run forms of the default UI (V2):
generate-dataset's is short, with the counts and the resolution on the first screen, and what
the train form sends keeps a fine-tuned network's architecture. Screenshots go to
test-artifacts/."""
from __future__ import annotations

import urllib.request
from uuid import UUID

import pytest

from pipeline.store import DatasetStore
from tests.browser import ARTIFACTS, chromium
from tests.integration.conftest import final_state, wait_until

DEPLOYMENT = "full-pipeline"


@pytest.fixture
def browser():
    driver = chromium(window="1400,900")
    yield driver
    driver.quit()


def _innermost(text: str) -> str:
    """XPath of the deepest elements whose text contains ``text``."""
    return f"//*[contains(., '{text}') and not(*[contains(., '{text}')])]"


def _logs_and_artifacts(server, run_id: UUID) -> tuple[list[str], dict[str, object]]:
    """The run's own log messages and its artifacts by key, from the API."""
    from prefect.client.orchestration import get_client
    from prefect.client.schemas.filters import ArtifactFilter, ArtifactFilterFlowRunId, LogFilter, LogFilterFlowRunId

    async def read():
        async with get_client() as client:
            logs = await client.read_logs(LogFilter(flow_run_id=LogFilterFlowRunId(any_=[run_id])))
            artifacts = await client.read_artifacts(
                artifact_filter=ArtifactFilter(flow_run_id=ArtifactFilterFlowRunId(any_=[run_id])))
        return [log.message for log in logs], {a.key: a.data for a in artifacts}

    return server.call(read)


def test_ui_run_shows_pipeline_logs_and_the_headline_on_the_parent_run(served, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import WebDriverWait

    def click(xpath: str) -> None:
        element = WebDriverWait(browser, 60).until(EC.element_to_be_clickable((By.XPATH, xpath)))
        browser.execute_script("arguments[0].click();", element)  # not stopped by animations

    def visible(xpath: str, timeout: float = 60):
        return WebDriverWait(browser, timeout).until(EC.visibility_of_element_located((By.XPATH, xpath)))


    ARTIFACTS.mkdir(exist_ok=True)
    browser.get(f"{served.server.url}/deployments")
    click("//button[normalize-space()='Skip']")  # the first-visit "Join the Prefect Community" dialog
    click(f"//a[normalize-space()='{DEPLOYMENT}']")
    click("//button[normalize-space()='Run']")
    click("//*[normalize-space()='Quick run']")
    dialog = visible("//*[@role='dialog']", 30)
    browser.execute_script("arguments[0].click();",  # run with the served defaults
                           dialog.find_element(By.XPATH, ".//button[normalize-space()='Run']"))
    click("//button[normalize-space()='View run']")
    wait_until(lambda: "/runs/flow-run/" in browser.current_url, 60, "the run's page")
    run_id = UUID(browser.current_url.rstrip("/").split("/runs/flow-run/")[1].split("?")[0].split("/")[0])
    run_page = browser.current_url
    browser.get("about:blank")  # the run page's live graph keeps a core busy in software rendering
    assert final_state(served.server, str(run_id), timeout=600)[0] == "COMPLETED"
    browser.get(run_page)
    try:
        visible("//*[contains(@class, 'state-badge') and contains(@class, 'state--completed')]", 60)
    finally:
        browser.save_screenshot(str(ARTIFACTS / "prefect-ui-run.png"))

    messages, artifacts = _logs_and_artifacts(served.server, run_id)
    (report_line,) = [m for m in messages if m.startswith("report: ")]
    link = report_line.removeprefix("report: ")
    assert link.startswith(f"{served.http_url}/files/") and link.endswith("report.html"), link
    assert {"evaluation-headline", "evaluation-results", "evaluation-report"} <= set(artifacts)
    assert artifacts["evaluation-report"] == f"[report.html]({link})"
    with urllib.request.urlopen(link, timeout=10) as page:
        assert page.status == 200 and b"<html" in page.read(2000).lower()

    browser.refresh()  # the page as it is now, with every log line
    line = visible(_innermost(f"report: {link}"))
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", line)
    browser.save_screenshot(str(ARTIFACTS / "prefect-ui-run-logs.png"))
    click("//*[contains(@class, 'p-tab') and normalize-space()='Artifacts']")
    card = visible(_innermost("evaluation-headline"))
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", card)
    browser.save_screenshot(str(ARTIFACTS / "prefect-ui-run-artifacts.png"))
    assert len(DatasetStore(str(served.work_dir / "served" / "dataset.zarr")).complete_items()) == 5


#: The first screen: a 1400 x 1000 px viewport (CSS px).
SCREEN = (1400, 1000)
MAX_FORM_PX = 3300  # 3000 until reference.input_fraction (issue 23) added one field (measured 3006), 3100
# until reference.validation_fraction and validation_max_spp (issue 25) added two (measured 3254)


def _form_page(server, browser, deployment: str, field: str, value: str) -> None:
    """Open ``deployment``'s custom-run page of the V2 UI (where the UI's root leads) at ``SCREEN``,
    once its parameter form shows ``value`` (the deployment's default) in ``field``."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    from services.deployments import lookup

    async def read():
        from prefect.client.orchestration import get_client

        async with get_client() as client:
            return await client.read_deployment_by_name(lookup(deployment).full_name)

    dep = server.call(read)
    width, height = SCREEN
    browser.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
    browser.get(f"{server.url}/v2/deployments/deployment/{dep.id}/run")
    label = f"//form//label[starts-with(normalize-space(), '{field}')]"
    WebDriverWait(browser, 90).until(lambda b: any(
        e.get_attribute("value") == value for e in b.find_elements(By.XPATH, f"{label}/following::input[1]")))


#: Each input of the form: its label's text and its box, top to bottom.
INPUTS_JS = """
return [...document.querySelectorAll('form input, form textarea, form select, form button[role=combobox]')]
  .map(e => {
    let p = e, label = '';
    for (let i = 0; i < 6 && p && !label; i++) {
      p = p.parentElement;
      const l = p && p.querySelector('label');
      if (l) label = l.textContent;
    }
    const r = e.getBoundingClientRect();
    return {label: label, top: r.top + scrollY, bottom: r.bottom + scrollY};
  })"""


def test_the_dataset_form_is_short_with_counts_and_resolution_on_the_first_screen(served, browser):
    _form_page(served.server, browser, "generate-dataset", "Train items", "3")
    form = browser.execute_script("return document.querySelector('form').getBoundingClientRect().height")
    inputs = browser.execute_script(INPUTS_JS)
    labels = [i["label"] for i in inputs]
    ARTIFACTS.mkdir(exist_ok=True)
    browser.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {"width": SCREEN[0], "height": int(form) + 200,
                                                                   "deviceScaleFactor": 1, "mobile": False})
    browser.save_screenshot(str(ARTIFACTS / "prefect-ui-generate-dataset-form.png"))
    assert form <= MAX_FORM_PX, f"the form is {form:.0f} px tall"
    first_screen = {i["label"].removesuffix(" (Optional)").split(" (")[0]: i["bottom"] for i in inputs
                    if i["bottom"] <= SCREEN[1]}
    assert {"Train items", "Validation items", "Test items", "Width", "Height"} <= set(first_screen), first_screen
    assert not [x for x in labels if "Hotspot" in x or "Camera" in x], "the space is a choice, not an inlined space"
    text = browser.find_element("tag name", "form").text
    assert "TrainingConfig" not in text and "EvaluationConfig" not in text  # a dataset run: dataset only


def test_what_the_training_form_sends_keeps_the_fine_tuned_network(served, browser):
    """The V2 UI sends every default the JSON Schema gives; none may be an architecture field,
    or the quickstart's fine-tuning would take it for one the user set."""
    from prefect.client.orchestration import get_client

    from pipeline.train.warm_start import warm_start
    from schemas.run import ARCHITECTURE_FIELDS, TrainingRun

    async def pool(pause: bool) -> None:
        from prefect.client.schemas.actions import WorkPoolUpdate

        async with get_client() as client:  # no worker takes the run: only what it carries matters here
            await client.update_work_pool("mcdp-gpu", WorkPoolUpdate(is_paused=pause))

    async def runs():
        async with get_client() as client:  # every run there is: a later expected start says nothing of age
            return {r.id: r for r in await client.read_flow_runs()}

    before = set(served.server.call(runs))
    served.server.call(lambda: pool(True))
    try:
        _form_page(served.server, browser, "train", "Steps", "4")
        browser.execute_script("arguments[0].click();", browser.find_elements(
            "xpath", "//button[normalize-space()='Submit']")[-1])
        new = wait_until(lambda: [r for i, r in served.server.call(runs).items() if i not in before], 60,
                         "the run the form created")
        (run,) = new
        sent = run.parameters["config"]
        assert not set(ARCHITECTURE_FIELDS) & set(sent["training"]), sent["training"]
        config = TrainingRun.model_validate(sent)
        assert config.training.init_from and warm_start(config.training).cfg.oidn_network == "rt_hdr_alb_nrm"

        async def delete():
            async with get_client() as client:
                await client.delete_flow_run(run.id)

        served.server.call(delete)
    finally:
        served.server.call(lambda: pool(False))
