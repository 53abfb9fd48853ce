"""report.html opened in a real browser (Debian's headless chromium, driven by Playwright).

Every figure of the page must draw (a plotly plot with its curves, none empty), the console must be
clean (no error, no warning, no uncaught exception), nothing may be fetched from outside the file
(the report works offline), and the page's links (the PNGs, the bags) must point at what is there.
`make test` installs chromium where it runs as root (scripts/setup_browser.sh); elsewhere this test
is skipped, saying why.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from infante_missions.report import write_report
from infante_missions.scenario import load_scenario
from infante_missions.stack import run_in_process
from infante_sim.params import load_parameters

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: What a locked-down headless chromium needs here (no sandbox as root, no background networking on a closed network).
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--disable-quic"]


def _browser_or_skip():
    if not Path(CHROMIUM).is_file():
        pytest.skip(f"no chromium at {CHROMIUM}: apt-get install chromium (make test installs it when run as root)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:  # pragma: no cover - the lock installs it
        pytest.skip(f"playwright is not importable ({exc}): make setup installs it")
    return sync_playwright


@pytest.fixture
def report(ros, tmp_path) -> Path:
    """A two-controller report of a short circle_depth run (a path, a depth step, both controllers)."""
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=25.0)
    runs = {}
    for controller in ("mpc", "gs"):
        bag = tmp_path / f"bag_{controller}"
        result = run_in_process(scenario, controller, bag, domain_id=ros.domain_id)
        assert result.completed, result.stop_reason
        runs[controller] = {"bag": bag, "real_time_factor": result.real_time_factor}
    return write_report(scenario, runs, tmp_path, load_parameters().fin_limit)["report"]


def test_the_report_draws_every_figure_in_chromium_with_a_clean_console(report):
    sync_playwright = _browser_or_skip()
    console, errors, outside = [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: console.append(f"{m.type}: {m.text}"))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: r.url.startswith(("file:", "data:", "blob:")) or outside.append(r.url))
            page.goto(report.as_uri())
            page.wait_for_load_state("load")
            figures = page.eval_on_selector_all("figure.report-figure", "els => els.map(e => e.id)")
            drawn = page.eval_on_selector_all(
                "figure.report-figure", "els => els.map(e => ({id: e.id,"
                " plot: !!e.querySelector('.js-plotly-plot .main-svg'),"
                " curves: e.querySelectorAll('.scatterlayer .trace path.js-line').length,"
                " height: (e.querySelector('.js-plotly-plot') || {getBoundingClientRect: () => ({height: 0})})"
                ".getBoundingClientRect().height}))")
            links = page.eval_on_selector_all("a[href]", "els => els.map(e => e.href)")
            title = page.title()
        finally:
            browser.close()
    assert title == "INFANTE mission: circle_depth"
    assert {"depth", "pitch", "heading", "cross_track", "fins", "speed", "track"} <= set(figures), figures
    for figure in drawn:
        assert figure["plot"] and figure["curves"] >= 2 and figure["height"] > 150, figure
    assert not errors, errors
    assert not [m for m in console if m.startswith(("error", "warning"))], console
    assert not outside, f"the report fetched from outside its file: {outside}"
    local = [Path(unquote(urlparse(u).path)) for u in links if u.startswith("file:")]
    assert len(local) >= len(figures) + 2 and all(p.exists() for p in local), local
