"""``halffold leaderboard --html``: the static site of the published results, opened from disk in a
real headless browser (Debian's chromium and chromedriver, driven by selenium) with the network
off: it loads with no console error and nothing from outside its folder, every table shows every
ranked agent, and a click on a column header sorts the rows.

Skipped only where chromium or chromedriver is not installed (CI installs both, .ci/run).
``HALFFOLD_SITE_SCREENSHOT=PATH`` also saves the page's screenshot there (docs/img/leaderboard-page.png).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from halffold.bench import records, suite
from halffold.cli import main

ROOT = Path(__file__).resolve().parents[1]
RESULTS = [ROOT / "bench" / "results" / name for name in ("table1", "generalization", "heldout")]
CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
DRIVER = shutil.which("chromedriver")

pytestmark = pytest.mark.skipif(
    CHROMIUM is None or DRIVER is None,
    reason="chromium and chromedriver are not installed (apt-get install chromium chromium-driver)",
)


def _ranked() -> dict[str, set[str]]:
    """Track -> the agents that ran every fold of it, from the records themselves."""
    folds: dict[str, dict[str, set[str]]] = {}
    for d in RESULTS:
        for r in records.iter_records(d):
            folds.setdefault(r["track"], {}).setdefault(r["agent"], set()).add(r["fold"])
    return {
        track: {a for a, got in by_agent.items() if len(got) == len(suite.folds(track))}
        for track, by_agent in folds.items()
    }


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    dirs = [str(d.relative_to(ROOT)) for d in RESULTS]
    argv = ["leaderboard", *dirs, "--out", str(out / "LEADERBOARD.md"), "--html", str(out / "site")]
    cwd = os.getcwd()
    os.chdir(ROOT)  # as the README runs it: the published GIFs and figures are under docs/img
    try:
        assert main(argv) == 0
    finally:
        os.chdir(cwd)
    return out / "site"


@pytest.fixture(scope="module")
def browser(site: Path) -> Iterator[Any]:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--window-size=1600,1200",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(DRIVER)), options=options)
    try:
        # Offline: anything the page tried to fetch from the network would fail and log an error.
        driver.set_network_conditions(offline=True, latency=0, download_throughput=0, upload_throughput=0)
        driver.get((site / "index.html").as_uri())
        driver.execute_script("return document.readyState")
        yield driver
    finally:
        driver.quit()


def test_page_loads_offline_without_console_errors(browser: Any, site: Path) -> None:
    assert browser.title == "HalfFold leaderboard"
    severe = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert severe == []
    resources = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert all(r.startswith(site.as_uri()) for r in resources), resources  # nothing from outside the folder
    broken = browser.execute_script(
        "return Array.from(document.images).filter(i => !i.complete || i.naturalWidth === 0).map(i => i.src)"
    )
    assert broken == []
    assert browser.execute_script("return document.querySelectorAll('#figures img').length") >= 1
    text = browser.find_element("id", "submit").text
    assert "halffold bench --check out/mine" in text


def test_every_ranked_agent_has_a_row(browser: Any) -> None:
    ranked = _ranked()
    assert set(ranked) >= {"sim", "camera", "generalization"}
    for track, agents in ranked.items():
        shown = browser.execute_script(
            "return Array.from(document.querySelectorAll(arguments[0] + ' tbody tr')).map(r => r.dataset.agent)",
            f"#table-{track}",
        )
        assert sorted(shown) == sorted(agents), track
    # The paper's numbers stand beside ours on Table I (Random: 0.39 ± 0.14 on the training cloth).
    row = browser.find_element("css selector", '#table-sim tr[data-agent="random"]')
    assert "0.39 ± 0.14" in row.text


def _column(browser: Any, table: str, index: int) -> list[str]:
    return browser.execute_script(
        "return Array.from(document.querySelectorAll(arguments[0] + ' tbody tr'))"
        ".map(r => r.cells[arguments[1]].getAttribute('data-v'))",
        f"#table-{table}",
        index,
    )


def test_clicking_a_header_sorts_the_rows(browser: Any) -> None:
    headers = browser.find_elements("css selector", "#table-sim thead th")
    titles = [h.text.rstrip(" ↕▲▼") for h in headers]
    before = browser.execute_script(
        "return Array.from(document.querySelectorAll('#table-sim tbody tr')).map(r => r.dataset.agent)"
    )
    plan = titles.index("planning s/step")
    headers[plan].click()
    got = [float(v) for v in _column(browser, "sim", plan)]
    assert got == sorted(got)  # fastest first
    after = browser.execute_script(
        "return Array.from(document.querySelectorAll('#table-sim tbody tr')).map(r => r.dataset.agent)"
    )
    assert after != before and sorted(after) == sorted(before)
    assert headers[plan].get_attribute("aria-sort") == "ascending"
    headers[plan].click()
    assert [float(v) for v in _column(browser, "sim", plan)] == sorted(got, reverse=True)
    spec = titles.index("spec")
    headers[spec].click()
    labels = _column(browser, "sim", spec)
    assert labels == sorted(labels)
    headers[0].click()  # back to the ranking
    assert [int(v) for v in _column(browser, "sim", 0)] == list(range(1, len(before) + 1))
    assert _column(browser, "sim", titles.index("agent")) != []
    shot = os.environ.get("HALFFOLD_SITE_SCREENSHOT")
    if shot:
        browser.execute_script("window.scrollTo(0, 0)")
        assert browser.save_screenshot(shot)
