"""What a newcomer tripped on in the viewer and /docs (issue 11, items 8 and 10), in headless Chromium."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import pytest

from tests.api.conftest import OPERATOR, LiveServer
from tests.api.test_viewer import ARGS, CHROMIUM

pytestmark = [pytest.mark.browser, pytest.mark.integration]


@pytest.fixture
def browser_page(live: LiveServer) -> Iterator[Any]:
    """A page whose requests may only go to the live server: anything else (a CDN) is aborted and recorded."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 720})
            page.outside = []
            page.not_found = []

            def route(r: Any) -> None:
                if r.request.url.startswith(live.url):
                    r.continue_()
                else:
                    page.outside.append(r.request.url)
                    r.abort()

            page.route("**/*", route)
            page.on("response", lambda resp: page.not_found.append(resp.url) if resp.status == 404 else None)
            yield page
        finally:
            browser.close()


def _facts(page: Any) -> dict[str, str]:
    keys = page.locator("#facts dt").all_inner_texts()
    values = page.locator("#facts dd").all_inner_texts()
    return dict(zip(keys, values))


def _box(page: Any, selector: str) -> dict[str, float]:
    box = page.locator(selector).bounding_box()
    assert box is not None, selector
    return box  # type: ignore[no-any-return]


def _overlap(a: dict[str, float], b: dict[str, float]) -> bool:
    return not (a["x"] + a["width"] <= b["x"] or b["x"] + b["width"] <= a["x"]
                or a["y"] + a["height"] <= b["y"] or b["y"] + b["height"] <= a["y"])


def test_targets_left_is_the_known_count_and_the_toast_leaves_the_legend_alone(live: LiveServer,
                                                                              browser_page: Any) -> None:
    page = browser_page
    with live.http() as h:
        mid = h.post("/api/v1/missions", json={"simulation": {"targets": [[0, 1], [4, 8]]},
                                               "condition": "heatmap"}).json()["mission_id"]
    page.goto(f"{live.url}/?mission={mid}&token={OPERATOR}")
    page.wait_for_function("document.getElementById('grid').dataset.heatmap === '1'", timeout=30000)
    assert _facts(page)["targets left"] == "2"
    page.keyboard.press("ArrowRight")  # onto (0, 1), a target
    page.wait_for_function("document.getElementById('grid').dataset.person === '0,1'", timeout=30000)
    page.keyboard.press("Space")  # act: found
    page.wait_for_function("window.marsViewer.snapshot.mission.targets_found === 1", timeout=30000)
    page.wait_for_function("[...document.querySelectorAll('#facts dd')].length > 0", timeout=30000)
    assert _facts(page)["targets left"] == "1"  # not the PMF's sum
    with live.http() as h:  # two present readings make (4, 8) a likely target: the alert's toast shows
        for _ in range(2):
            h.post(f"/api/v1/missions/{mid}/detections", json={"row": 4, "col": 8, "present": True})
    page.wait_for_function("!document.getElementById('toast').hidden", timeout=30000)
    assert not _overlap(_box(page, "#toast"), _box(page, "#legend"))
    assert not _overlap(_box(page, "#toast"), _box(page, "#grid"))
    assert [u for u in page.not_found if u.endswith("favicon.ico")] == []
    assert page.outside == []


@pytest.mark.parametrize(("query", "badge"), [("mission=nope&token=" + OPERATOR, "no such mission"),
                                              ("token=wrong-token-123", "refused")])
def test_the_badge_says_refused_or_unknown_instead_of_reconnecting(live: LiveServer, browser_page: Any, query: str,
                                                                  badge: str) -> None:
    page = browser_page
    page.goto(f"{live.url}/?{query}")
    page.wait_for_function("document.getElementById('error').textContent.length > 0", timeout=30000)
    page.wait_for_timeout(1500)  # long enough for a retry loop to have said "reconnecting" again
    assert page.inner_text("#status") == badge


def test_docs_work_offline_from_the_installed_package(live: LiveServer, browser_page: Any) -> None:
    page = browser_page
    page.goto(f"{live.url}/docs")
    page.wait_for_selector(".swagger-ui .opblock", timeout=30000)  # the operations rendered: the UI ran
    assert page.locator(".opblock").count() > 10
    assert page.outside == []  # nothing fetched from a CDN (and nothing needed one)
    with live.http() as h:
        html = h.get("/docs").text
        assert not re.search(r"(src|href)=['\"]https?://", html)
        for asset in re.findall(r"(?:src|href)=['\"](/docs/assets/[^'\"]+)", html):
            assert h.get(asset).status_code == 200, asset
        assert h.get("/favicon.ico").headers["content-type"] in ("image/vnd.microsoft.icon", "image/x-icon")
