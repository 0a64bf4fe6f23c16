"""The HTML report in a real headless browser: it loads with no console errors, every
figure is there and drawn, and a full-page screenshot is taken.

Needs Chromium and its driver (Debian: ``apt-get install -y chromium chromium-driver``)
and the ``selenium`` package (the ``dev`` extra); skipped, saying so, without them
(failed under ``CI``, where ``.ci/run`` installs them). Set
``LMOPT_SCREENSHOT`` to a file name to keep the screenshot.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--window-size=1600,1200",
)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if CHROMIUM is None or DRIVER is None:
        why = (
            "the browser test needs chromium and chromedriver: apt-get install -y chromium "
            "chromium-driver (as .ci/run does)"
        )
        if os.environ.get("CI"):  # CI installs them: missing there is a failure, not a skip
            pytest.fail(why)
        pytest.skip(why)
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(executable_path=DRIVER))
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


FIGURE_BOXES = """
return Array.from(document.querySelectorAll('figure.lmopt-figure')).map(f => {
  const svg = f.querySelector('svg');
  const box = svg ? svg.getBoundingClientRect() : {width: 0, height: 0};
  return {kind: f.dataset.kind, network: f.dataset.network || '', width: box.width,
          height: box.height, paths: svg ? svg.querySelectorAll('path').length : 0,
          lines: svg ? svg.querySelectorAll('g[id^="line2d"] path').length : 0};
});
"""


def test_report_loads_without_errors_and_every_figure_is_drawn(browser, report_html, results):
    browser.get(report_html.resolve().as_uri())
    assert browser.execute_script("return document.readyState") == "complete"
    errors = [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
    assert errors == []
    figures = browser.execute_script(FIGURE_BOXES)
    n_networks = sum(len(r.networks) for r in results.values())
    assert len(figures) >= 3 * n_networks + 8
    for fig in figures:
        assert fig["width"] > 300 and fig["height"] > 150, fig
        assert fig["lines"] >= 1 and fig["paths"] > 10, fig
    tables = browser.execute_script(
        "return Array.from(document.querySelectorAll('table.ranking')).map(t => t.rows.length)"
    )
    assert tables == [len(r.networks) + 1 for r in results.values()]
    # a full-page screenshot: the page as tall as its content
    height = browser.execute_script("return document.documentElement.scrollHeight")
    browser.set_window_size(1600, min(int(height), 16000))
    shot = report_html.with_suffix(".png")
    assert browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 50_000
    keep = os.environ.get("LMOPT_SCREENSHOT")
    if keep:
        Path(keep).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, keep)
