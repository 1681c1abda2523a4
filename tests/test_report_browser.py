"""The HTML report in a real headless Chromium: offline, rendered, no console errors.

Drives Debian's system ``chromium`` through Playwright (no ``playwright install`` download).
Skipped when either is missing, unless ESAIL_REQUIRE_BROWSER=1 (as .ci/run sets), which turns
the skip into a failure so CI cannot pass without having looked at the page.
"""

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
FIXTURE = Path(__file__).parent / "data" / "earth_mars_2029.json"
PLOTS = ("trajectory", "top_view", "controls", "states", "thrust", "bubble")


def _require(ok: bool, why: str):
    if ok:
        return
    if os.environ.get("ESAIL_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{why} (ESAIL_REQUIRE_BROWSER=1)")
    pytest.skip(why)


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float) / 255.0


@pytest.fixture(scope="module")
def page_log(tmp_path_factory):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    _require(sync_playwright is not None, "playwright is not installed (pip install -e '.[test]')")
    _require(Path(CHROMIUM).exists() or shutil.which("chromium") is not None,
             "no system chromium (apt-get install -y chromium)")
    pytest.importorskip("plotly")
    import esail

    path = tmp_path_factory.mktemp("report") / "report.html"
    esail.Solution.from_json(FIXTURE).report(path)
    log = {"requests": [], "blocked": [], "console": [], "errors": []}
    exe = CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=ARGS)
        try:
            context = browser.new_context(viewport={"width": 1200, "height": 900},
                                          service_workers="block")
            page = context.new_page()

            def route(r):
                url = r.request.url
                if url.startswith("file:"):
                    r.continue_()
                else:
                    log["blocked"].append(url)
                    r.abort()

            page.route("**/*", route)
            page.on("request", lambda req: log["requests"].append(req.url))
            page.on("console", lambda msg: log["console"].append((msg.type, msg.text)))
            page.on("pageerror", lambda exc: log["errors"].append(str(exc)))
            page.goto(path.as_uri(), wait_until="load", timeout=120_000)
            for name in PLOTS:
                page.wait_for_selector(f"#plot-{name} .main-svg", timeout=60_000)
            page.wait_for_timeout(500)  # let the WebGL scene finish its first frame
            log["counts"] = {name: {
                "svg": page.locator(f"#plot-{name} .main-svg").count(),
                "traces": page.locator(f"#plot-{name} .trace").count(),
                "canvas": page.locator(f"#plot-{name} canvas").count(),
            } for name in PLOTS}
            log["text"] = page.inner_text("table.summary")
            log["scene"] = page.locator("#plot-trajectory").screenshot()
            log["shot"] = page.screenshot(full_page=True)
        finally:
            browser.close()
    return log


def test_report_loads_offline(page_log):
    assert page_log["blocked"] == []
    assert all(u.startswith("file:") for u in page_log["requests"]), page_log["requests"]


def test_no_console_errors(page_log):
    errors = [text for kind, text in page_log["console"] if kind == "error"]
    assert errors == [] and page_log["errors"] == []


def test_every_plot_rendered(page_log):
    counts = page_log["counts"]
    for name in PLOTS:
        assert counts[name]["svg"] >= 1, (name, counts[name])
    for name in PLOTS[1:]:  # the 2-D plots draw their traces as SVG
        assert counts[name]["traces"] >= 2, (name, counts[name])
    assert counts["trajectory"]["canvas"] >= 1  # the 3-D scene is WebGL


def test_summary_table_states_the_result(page_log):
    text = page_log["text"]
    assert "503.91 days" in text and "VERIFIED" in text and "10.998 km" in text


def test_screenshots_are_not_blank(page_log):
    shot = _pixels(page_log["shot"])
    ink = np.any(np.abs(shot - 1.0) > 0.1, axis=-1).mean()
    assert shot.shape[0] > 2000 and ink > 0.02
    # The 3-D scene's lines are WebGL: saturated colours left of the (SVG) colour bar.
    scene = _pixels(page_log["scene"])
    left = scene[:, : int(scene.shape[1] * 0.75)]
    saturated = (left.max(axis=-1) - left.min(axis=-1)) > 0.3
    assert saturated.sum() > 300, f"{saturated.sum()} coloured pixels in the 3-D scene"
