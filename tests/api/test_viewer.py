"""The viewer in headless Chromium: it loads, shows the heatmap, a key press moves the person, the stream updates it.

Set ``MARS_VIEWER_SCREENSHOT=path.png`` to also save a screenshot of the page mid-mission (docs/viewer.png).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from api.heatmap import colours
from tests.api.conftest import OPERATOR, LiveServer

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.integration,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


@pytest.fixture
def page(live: LiveServer) -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 720})
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.errors = errors
            yield page
        finally:
            browser.close()


def _cell_rgb(page: Any, row: int, col: int) -> tuple[int, int, int]:
    """The canvas pixel near the top-left corner of a cell (clear of arrows, drones and the person's marker)."""
    rgb = page.evaluate(
        """([r, c]) => { const cv = document.getElementById('grid');
            const cols = window.marsViewer.snapshot.mission.grid.cols; const cell = cv.width / cols;
            const d = cv.getContext('2d').getImageData(Math.floor(c * cell + 2), Math.floor(r * cell + 2), 1, 1).data;
            return [d[0], d[1], d[2]]; }""",
        [row, col],
    )
    return (int(rgb[0]), int(rgb[1]), int(rgb[2]))


def test_the_viewer_shows_the_heatmap_moves_on_keys_and_follows_the_stream(live: LiveServer, page: Any) -> None:
    with live.http() as h:
        mission = h.post("/api/v1/missions", json={"name": "browser round", "simulation": {"targets": [[2, 4], [4, 1]]}}).json()
        mid = mission["mission_id"]
        h.post(f"/api/v1/missions/{mid}/detections", json={"row": 2, "col": 4, "present": True})
    page.goto(f"{live.url}/?mission={mid}&token={OPERATOR}")
    page.wait_for_function("document.getElementById('grid').dataset.heatmap === '1'", timeout=30000)
    assert page.is_visible("#legend") and page.locator("#legend-ticks span").count() == 5
    with live.http() as h:
        pmf = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"]
    for r, c in [(2, 4), (4, 8), (1, 7)]:  # drawn in the same log colours the PNG uses
        expected = tuple(int(x) for x in colours(pmf[r][c]))
        assert max(abs(a - b) for a, b in zip(_cell_rgb(page, r, c), expected)) <= 2, (r, c)
    assert _cell_rgb(page, 2, 4)[1] > 180 > _cell_rgb(page, 4, 8)[1]  # the likely cell stands out, bright
    assert page.get_attribute("#grid", "data-path") == "1"
    assert page.inner_text("#explanation")

    seq0 = int(page.evaluate("window.marsViewer.seq"))
    page.keyboard.press("ArrowRight")
    page.wait_for_function("document.getElementById('grid').dataset.person === '0,1'", timeout=30000)
    with live.http() as h:
        assert h.get(f"/api/v1/missions/{mid}").json()["person"]["col"] == 1  # the key press was a real action
    page.keyboard.press("s")
    page.wait_for_function("document.getElementById('grid').dataset.person === '1,1'", timeout=30000)

    # an update made elsewhere (a detection posted by someone else) reaches the page through the stream
    seq1 = int(page.evaluate("window.marsViewer.seq"))
    assert seq1 > seq0
    with live.http() as h:
        h.post(f"/api/v1/missions/{mid}/detections", json={"row": 0, "col": 8, "present": True})
        h.post(f"/api/v1/missions/{mid}/detections", json={"row": 0, "col": 8, "present": True})
        p08 = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"][0][8]
    page.wait_for_function(f"window.marsViewer.seq > {seq1} && window.marsViewer.snapshot.pmf.p[0][8] === {p08!r}",
                           timeout=30000)
    expected = tuple(int(x) for x in colours(p08))
    assert max(abs(a - b) for a, b in zip(_cell_rgb(page, 0, 8), expected)) <= 2

    page.click("button[data-action='E']")
    page.wait_for_function("document.getElementById('grid').dataset.person === '1,2'", timeout=30000)
    page.select_option("#condition", "arrow")
    page.wait_for_function("document.getElementById('grid').dataset.heatmap === '0'", timeout=30000)
    assert not page.is_visible("#legend-bar") or page.evaluate(
        "getComputedStyle(document.getElementById('legend')).visibility") == "hidden"
    page.select_option("#condition", "combined")
    page.wait_for_function("document.getElementById('grid').dataset.heatmap === '1'", timeout=30000)
    shot = os.environ.get("MARS_VIEWER_SCREENSHOT")
    if shot:
        page.screenshot(path=shot, full_page=True)
    assert page.errors == []


def test_the_viewer_without_a_valid_token_says_so(live: LiveServer, page: Any) -> None:
    page.goto(f"{live.url}/?token=wrong-token-123")
    page.wait_for_function("document.getElementById('error').textContent.length > 0", timeout=30000)
    assert "401" in page.inner_text("#error")


def test_with_the_viewer_token_the_page_only_watches(live: LiveServer, page: Any) -> None:
    from tests.api.conftest import VIEWER

    with live.http() as h:
        mid = h.post("/api/v1/missions", json={"simulation": {"seed": 4}}).json()["mission_id"]
    page.goto(f"{live.url}/?mission={mid}&token={VIEWER}")
    page.wait_for_function("document.getElementById('grid').dataset.person === '0,0'", timeout=30000)
    assert page.is_disabled("button[data-action='E']") and page.is_disabled("#condition")
    page.keyboard.press("ArrowRight")
    page.wait_for_timeout(300)
    with live.http() as h:
        assert h.get(f"/api/v1/missions/{mid}").json()["actions"] == 0
