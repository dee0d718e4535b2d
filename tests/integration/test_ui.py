"""The Prefect UI in headless Chromium (system chromium + chromedriver): start a full-pipeline run
from its deployment page with the served defaults, watch it complete, then find the pipeline's
log lines and the evaluation artifacts (headline, results, report link) on that parent run; the
link opens the report from `mcdp serve --http-port`. Screenshots go to test-artifacts/."""
from __future__ import annotations

import urllib.request
from uuid import UUID

import pytest

from pipeline.store import DatasetStore
from tests.browser import ARTIFACTS, chromium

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
    try:
        visible("//*[contains(@class, 'state-badge') and contains(@class, 'state--completed')]", 480)
    finally:
        browser.save_screenshot(str(ARTIFACTS / "prefect-ui-run.png"))
    assert "/runs/flow-run/" in browser.current_url
    run_id = UUID(browser.current_url.rstrip("/").split("/runs/flow-run/")[1].split("?")[0].split("/")[0])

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
    assert len(DatasetStore(str(served.work_dir / "ui" / "dataset.zarr")).complete_items()) == 5
