"""The viewer of a mission another server writes (several ``mars serve`` on one PostgreSQL store, docs/scale.md):
it says so, names that server and how to take the mission over, and its controls stay off until it is taken
over here. Real servers (child processes), a real PostgreSQL and headless Chromium."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from bench._pgcluster import PgCluster
from bench._xrpage import browser as launch_browser
from tests.api.conftest import OPERATOR
from tests.api.test_crash import Serve, reap_servers  # noqa: F401 -- the fixture
from tests.api.test_pg_servers import LEASE_S, _kill_and_take_over
from tests.pg import pg_cluster  # noqa: F401 -- the fixture
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(600)]


@pytest.fixture
def browser() -> Iterator[Any]:
    with launch_browser() as b:
        yield b


def test_a_mission_another_server_writes_is_shown_read_only_until_taken_over(
        pg_cluster: PgCluster, browser: Any) -> None:  # noqa: F811
    url = pg_cluster.create_database("viewer")
    a = Serve(url, "--server-id", "team-a", "--lease-s", LEASE_S)
    b = Serve(url, "--server-id", "team-b", "--lease-s", LEASE_S)
    try:
        assert a.http.post("/api/v1/missions", json={"mission_id": "ridge", "simulation": {"seed": 5}}
                           ).status_code == 201
        wait_until(lambda: b.http.get("/api/v1/missions/ridge").status_code == 200, "B to follow A's mission",
                   timeout_s=60)
        assert b.http.get("/api/v1/missions/ridge").json()["written_by"] == "team-a"
        assert a.http.get("/api/v1/missions/ridge").json()["written_by"] is None
        page = browser.new_page(viewport={"width": 1200, "height": 720})
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(f"{b.url}/?mission=ridge&token={OPERATOR}")  # an operator, who could move on A's viewer
        page.wait_for_function("document.body.dataset.writtenBy === 'team-a'", timeout=30000)
        notice = page.inner_text("#written-by")
        assert page.is_visible("#written-by")
        assert "server team-a writes this mission" in notice and "/missions/ridge/takeover" in notice
        assert page.is_disabled("button[data-action='E']") and page.is_disabled("#condition")
        page.keyboard.press("ArrowRight")  # nothing is posted: B would refuse it (409)
        page.wait_for_timeout(300)
        assert a.http.get("/api/v1/missions/ridge").json()["actions"] == 0
        assert page.inner_text("#error") == ""
    except BaseException:
        a.stop()
        b.stop()
        raise
    try:
        _kill_and_take_over(a, b, "ridge")
        page.wait_for_function("document.body.dataset.writtenBy === ''", timeout=30000)
        assert not page.is_visible("#written-by") and not page.is_disabled("button[data-action='E']")
        before = b.http.get("/api/v1/missions/ridge").json()["actions"]
        page.keyboard.press("ArrowRight")  # written here now: the move goes in
        wait_until(lambda: b.http.get("/api/v1/missions/ridge").json()["actions"] == before + 1,
                   "the move to reach B")
        assert errors == []
    finally:
        b.stop()
