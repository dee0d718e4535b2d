"""Headless Chromium for browser tests: Debian's chromium + chromium-driver through selenium.
`make test` installs both (scripts/bootstrap.sh), so a missing browser is a set-up failure, not
a reason to skip."""
from __future__ import annotations

import shutil
import tempfile

import pytest

from tests.conftest import REPO

ARTIFACTS = REPO / "test-artifacts"


def chromium(window: str = "1400,1000", console_logs: bool = False):
    """A headless Chrome driver with a throw-away profile; fails the test when chromium or
    chromedriver is missing. ``console_logs``: keep the page console for ``get_log('browser')``."""
    browser, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (browser and driver):
        pytest.fail("chromium/chromedriver not found: run `make bootstrap` as root (apt-get install chromium "
                    "chromium-driver)")
    from selenium import webdriver

    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                f"--user-data-dir={tempfile.mkdtemp(prefix='mcdp-chromium-')}", f"--window-size={window}"):
        opts.add_argument(arg)
    if console_logs:
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=opts, service=webdriver.ChromeService(executable_path=driver))
