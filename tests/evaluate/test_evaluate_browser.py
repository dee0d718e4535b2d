"""The report in headless Chromium (Debian's chromium + chromium-driver through selenium): every
image decodes, the console stays clean; a screenshot is kept under test-artifacts/."""
import pytest

from tests.browser import ARTIFACTS, chromium

_IMAGES = "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.alt])"


@pytest.fixture(scope="module")
def browser():
    driver = chromium(console_logs=True)
    yield driver
    driver.quit()


def _open(driver, path) -> tuple[list, list]:
    """Load ``path``; (images as [complete, naturalWidth, alt], SEVERE console entries)."""
    driver.get(path.resolve().as_uri())
    driver.execute_script("return document.readyState")
    return driver.execute_script(_IMAGES), [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def test_the_checks_catch_broken_images_and_console_errors(browser, tmp_path):
    page = tmp_path / "broken.html"
    page.write_text("<html><body><img src='data:image/png;base64,AAAA' alt='bad'>"
                    "<script>console.error('deliberate')</script></body></html>")
    images, errors = _open(browser, page)
    assert images == [[True, 0, "bad"]] and any("deliberate" in e["message"] for e in errors)


@pytest.mark.pipeline_data
def test_report_renders_in_chromium(browser, store_report):
    from pathlib import Path

    images, errors = _open(browser, Path(store_report[0]))
    assert len(images) > 10 and all(done and width > 0 for done, width, _ in images), images
    assert errors == []
    # every chart is shown whole: inside the page, scaled down at most (its labels are inside the
    # PNG: tests/evaluate/test_evaluate_charts.py checks them against the figure's bounds)
    charts = browser.execute_script(
        "return Array.from(document.querySelectorAll('img.chart')).map(i => {const r = i.getBoundingClientRect(); "
        "return [i.alt, r.left, r.right, r.width / i.naturalWidth, document.documentElement.clientWidth]})")
    assert len(charts) == 6 and {c[0] for c in charts} >= {"relMSE against spp", "accuracy against speed at 2 spp",
                                                           "relMSE over the best OIDN mode"}
    assert all(left >= 0 and right <= page + 1 and 0.3 < scale <= 1.0 for _, left, right, scale, page in charts)
    tables = browser.execute_script(  # every table fits the 1400 px window: no sideways scrolling
        "return Array.from(document.querySelectorAll('table')).map(t => t.getBoundingClientRect().right)")
    width = browser.execute_script("return document.documentElement.clientWidth")
    assert len(tables) >= 6 and max(tables) <= width, (max(tables), width)
    height = browser.execute_script("return document.documentElement.scrollHeight")
    browser.set_window_size(1400, min(height, 16000))
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / "evaluation-report.png"
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
