"""The Prefect UI in headless Chromium (system chromium + chromedriver): start a run of a served
deployment from its page and watch it complete; the screenshot goes to test-artifacts/."""
import pytest

from pipeline.store import DatasetStore
from tests.browser import ARTIFACTS, chromium

DEPLOYMENT = "render-references"


@pytest.fixture
def browser():
    driver = chromium(window="1400,900")
    yield driver
    driver.quit()


def test_ui_runs_a_deployment_to_completed(served, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import WebDriverWait

    def click(xpath: str) -> None:
        element = WebDriverWait(browser, 60).until(EC.element_to_be_clickable((By.XPATH, xpath)))
        browser.execute_script("arguments[0].click();", element)  # not stopped by animations

    ARTIFACTS.mkdir(exist_ok=True)
    browser.get(f"{served.server.url}/deployments")
    click("//button[normalize-space()='Skip']")  # the first-visit "Join the Prefect Community" dialog
    click(f"//a[normalize-space()='{DEPLOYMENT}']")
    click("//button[normalize-space()='Run']")
    click("//*[normalize-space()='Quick run']")
    dialog = WebDriverWait(browser, 30).until(EC.visibility_of_element_located((By.XPATH, "//*[@role='dialog']")))
    browser.execute_script("arguments[0].click();",  # run with the served defaults
                           dialog.find_element(By.XPATH, ".//button[normalize-space()='Run']"))
    click("//button[normalize-space()='View run']")
    try:
        WebDriverWait(browser, 180).until(EC.visibility_of_element_located(
            (By.CSS_SELECTOR, ".state-badge.state--completed")))
    finally:
        browser.save_screenshot(str(ARTIFACTS / "prefect-ui-run.png"))
    assert "/runs/flow-run/" in browser.current_url
    assert len(DatasetStore(str(served.work_dir / "ui" / "dataset.zarr")).complete_items()) == 5
