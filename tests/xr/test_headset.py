"""The headset page /xr on an emulated Meta Quest 3 (iwer) in headless Chromium, against a real `mars serve`.

Set ``MARS_XR_SCREENSHOT=path.png`` to also save the headset view mid-mission (docs/xr.png).
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from api.heatmap import colours
from bench._xrpage import (
    MarsServe,
    aim_at_cell,
    browser,
    enter_session,
    free_port,
    headset_page,
    missing,
    place_grid,
    select,
    set_head,
    wait_frames,
)

REASON = missing()
pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.skipif(REASON is not None, reason=REASON or ""),
              pytest.mark.timeout(240)]  # a hang guard: the first test also starts mars serve and Chromium
OPERATOR, VIEWER = "xr-operator-1", "xr-viewer-1"
CELL = 4.0  # the study grid: 9 x 5 cells of 4 m
TOP = {"x": 18.0, "z": 10.0, "y": 13.0, "pitch_deg": -90.0}  # above the grid's centre, looking straight down


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[MarsServe]:
    srv = MarsServe(tmp_path_factory.mktemp("xr") / "mars.db", free_port(), OPERATOR, VIEWER).start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    with browser() as b:
        yield b


def _mission(server: MarsServe, **spec: Any) -> str:
    with server.http() as h:
        r = h.post("/api/v1/missions", json={"simulation": {"targets": [[2, 4], [4, 1]]}, **spec})
        assert r.status_code == 201, r.text
        return str(r.json()["mission_id"])


def _open(chromium: Any, server: MarsServe, mid: str, token: str = OPERATOR) -> Any:
    page = headset_page(chromium, f"{server.url}/xr/?mission={mid}&token={token}")
    enter_session(page)
    page.wait_for_function("window.marsXr.stream.state !== null", timeout=30000)
    return page


def _pixel(page: Any, row: int, col: int, fr: float = 0.15, fc: float = 0.15) -> tuple[int, int, int]:
    """The screenshot's colour at a point of a cell (by default near its north-west corner, clear of the marks)."""
    from PIL import Image

    x, y = page.evaluate(f"window.marsXr.project({row}, {col}, {fr}, {fc})")
    png = page.screenshot()
    img = Image.open(io.BytesIO(png)).convert("RGB")
    if os.environ.get("MARS_XR_DEBUG"):
        Path(os.environ["MARS_XR_DEBUG"]).write_bytes(png)
    r, g, b = img.getpixel((int(x), int(y)))
    return (int(r), int(g), int(b))


def _close(a: tuple[int, ...], b: tuple[int, ...], tol: int = 3) -> bool:
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) <= tol


def _person(server: MarsServe, mid: str) -> tuple[int, int]:
    with server.http() as h:
        p = h.get(f"/api/v1/missions/{mid}").json()["person"]
    return (p["row"], p["col"])


def _wait_person(page: Any, cell: tuple[int, int]) -> None:
    page.wait_for_function(f"window.marsXr.person && window.marsXr.person.row === {cell[0]} && "
                           f"window.marsXr.person.col === {cell[1]} && window.marsXr.poster.pending.length === 0",
                           timeout=30000)


def test_the_session_starts_and_draws_the_heatmap_arrows_and_pin(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    with server.http() as h:
        assert h.post(f"/api/v1/missions/{mid}/actions", json={"action": "act"}).status_code == 200  # (0, 0) cleared
        for _ in range(3):
            h.post(f"/api/v1/missions/{mid}/detections", json={"row": 2, "col": 4, "present": True})
        pmf = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"]
        act = h.get(f"/api/v1/missions/{mid}/guidance").json()["act_cell"]
    page = _open(chromium, server, mid)
    assert page.evaluate("window.marsXr.sessionMode") == "immersive-ar"
    place_grid(page, CELL)
    set_head(page, **TOP)
    page.wait_for_function("window.marsXr.visible.heatmap && window.marsXr.visible.arrows > 0 && window.marsXr.visible.pin")
    # the pin stands on the act-here cell the service recommends (which cell that is, is the planner's business:
    # the default belief-sampling planner acts on the unread (1, 0) on its way to the likely (2, 4))
    pin = page.evaluate("[window.marsXr.grid.pin.position.x, window.marsXr.grid.pin.position.z]")
    assert pin == pytest.approx(page.evaluate(f"window.marsXr.grid.centre({act['row']}, {act['col']})"))
    yellow = _pixel(page, 2, 4)
    assert _close(yellow, tuple(int(v) for v in colours(pmf[2][4]))), yellow
    assert yellow[0] > 200 and yellow[1] > 200 and yellow[2] < 100  # the yellow end of the scale
    assert pmf[0][0] == 0.0
    darkest = tuple(int(v) for v in colours(0.0))
    assert _close(_pixel(page, 0, 0), darkest)  # the cleared cell: the darkest colour
    for r, c in [(4, 8), (1, 7)]:
        assert _close(_pixel(page, r, c), tuple(int(v) for v in colours(pmf[r][c]))), (r, c)
    # the arrows: white on the ground along the path out of the person's cell
    path = page.evaluate("window.marsXr.stream.state.guidance.path")
    first = path[1]
    arrow_at = (first["row"] - 0) / 2, (first["col"] - 0) / 2  # halfway from (0, 0) to the next cell
    assert _pixel(page, 0, 0, 0.5 + arrow_at[0], 0.5 + arrow_at[1]) == (255, 255, 255)
    assert page.evaluate("window.marsXr.lastWhy.length") > 0  # the explanation on the head-locked panel
    shot = os.environ.get("MARS_XR_SCREENSHOT")
    if shot:
        set_head(page, 2.0, 25.0, y=9.0, pitch_deg=-38.0, yaw_deg=-35.0)  # above the south-west corner
        wait_frames(page, 10)
        page.screenshot(path=shot)
    assert page.errors == []


def test_walking_posts_one_move_per_cell_in_order_and_select_acts(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = _open(chromium, server, mid)
    place_grid(page, CELL)
    set_head(page, 2.0, 2.0)  # in the person's cell (0, 0)
    page.wait_for_function("window.marsXr.synced === true")
    for x in (3.0, 3.9, 4.1, 3.95, 4.25, 4.1, 4.6, 4.0, 3.8, 4.2, 5.0, 6.0):  # walking east, swaying on the line
        set_head(page, x, 2.0)
    _wait_person(page, (0, 1))
    assert page.evaluate("window.marsXr.poster.posted") == ["E"]  # one cell crossed: exactly one E
    assert _person(server, mid) == (0, 1)
    set_head(page, 14.0, 2.0)  # two cells east in one step
    _wait_person(page, (0, 3))
    set_head(page, 18.0, 6.0)  # diagonally through the corner: the row first
    _wait_person(page, (1, 4))
    assert page.evaluate("window.marsXr.poster.posted") == ["E", "E", "E", "S", "E"]
    with server.http() as h:
        events = h.get(f"/api/v1/missions/{mid}/events").json()["items"]
        before = h.get(f"/api/v1/missions/{mid}").json()
    moves = [e["event"]["direction"] for e in events if e["event"]["type"] == "PersonMoved"]
    assert moves == ["E", "E", "E", "S", "E"]
    assert (before["person"]["row"], before["person"]["col"]) == (1, 4)
    select(page)
    page.wait_for_function(f"window.marsXr.stream.state.mission.acts === {before['acts'] + 1}", timeout=30000)
    with server.http() as h:
        after = h.get(f"/api/v1/missions/{mid}").json()
    assert after["acts"] == before["acts"] + 1 and after["actions"] == before["actions"] + 1
    assert page.evaluate("window.marsXr.poster.posted").pop() == "act"
    status = page.evaluate("window.marsXr.hud.status.lines[0]")  # the counters, head-locked and always shown
    assert status.startswith(f"Turn {after['turn']} \u00b7 found {len(after['found'])} of ")
    assert page.evaluate("window.marsXr.hud.status.opacity") == 1
    assert page.errors == []


def test_a_refused_move_is_shown_and_the_person_stays(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = _open(chromium, server, mid)
    place_grid(page, CELL)
    set_head(page, 2.0, 2.0)
    page.wait_for_function("window.marsXr.synced === true")
    with server.http() as h:
        assert h.post(f"/api/v1/missions/{mid}/commands", json={"command": "pause"}).status_code == 200
    set_head(page, 2.0, 6.0)  # south: refused while paused
    page.wait_for_function("window.marsXr.poster.refused.length === 1", timeout=30000)
    refused = page.evaluate("window.marsXr.poster.refused[0]")
    assert refused["action"] == "S" and refused["status"] == 422
    assert "Refused S (422)" in page.evaluate("window.marsXr.lastRefusal")
    wait_frames(page, 5)
    assert page.evaluate("[window.marsXr.person.row, window.marsXr.person.col]") == [0, 0]  # not moved locally
    assert _person(server, mid) == (0, 0)
    assert page.evaluate("window.marsXr.synced") is False  # the page asks to walk back to the ringed cell
    assert page.evaluate("window.marsXr.hud.notice.lines") == ["Walk to the ringed cell (0, 0)"]  # in the headset


def test_a_posted_detection_changes_the_drawn_colour_within_a_few_frames(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = _open(chromium, server, mid)
    place_grid(page, CELL)
    set_head(page, **TOP)
    before = _pixel(page, 4, 8)
    frames0 = int(page.evaluate("window.marsXr.pmfFrames.length"))
    with server.http() as h:
        for _ in range(2):
            h.post(f"/api/v1/missions/{mid}/detections", json={"row": 4, "col": 8, "present": True})
        p48 = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"][4][8]
    page.wait_for_function(f"window.marsXr.grid.values[4 * 9 + 8] === {p48!r}", timeout=30000)
    updates = page.evaluate(f"window.marsXr.pmfFrames.slice({frames0})")
    assert updates and all(u["frame"] - u["arrived"] <= 2 for u in updates)  # drawn on the next frame or so
    assert all(0 < u["changed"] < 45 for u in updates)  # only the changed cells' texels were written
    after = _pixel(page, 4, 8)
    assert after != before and _close(after, tuple(int(v) for v in colours(p48)))
    # the alert (T3) shows head-locked in front of the eyes, then fades out
    page.wait_for_function("(window.marsXr.hud.alert.lines[0] || '').startsWith('Likely target at (4, 8)')",
                           timeout=30000)
    assert page.evaluate("window.marsXr.hud.alert.mesh.parent.type") == "PerspectiveCamera"
    page.wait_for_function("window.marsXr.hud.alert.opacity === 0 && !window.marsXr.hud.alert.mesh.visible",
                           timeout=30000)


def test_each_condition_hides_what_it_should(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = _open(chromium, server, mid)
    place_grid(page, CELL)
    set_head(page, **TOP)
    heat_colour = _pixel(page, 4, 8)
    expect = {"arrow": (False, True), "heatmap": (True, False), "combined": (True, True)}
    for condition, (heat, arrows) in expect.items():
        with server.http() as h:
            h.post(f"/api/v1/missions/{mid}/commands", json={"command": "set_condition", "value": condition})
        page.wait_for_function(f"window.marsXr.condition === '{condition}'", timeout=30000)
        wait_frames(page, 3)
        seen = page.evaluate("window.marsXr.visible")
        assert (seen["heatmap"], seen["path"], seen["pin"]) == (heat, arrows, arrows), condition
        assert (seen["arrows"] > 0) == (arrows and page.evaluate("window.marsXr.stream.state.guidance.path.length") > 1)
        state = page.evaluate("[!!window.marsXr.stream.state.pmf, !!window.marsXr.stream.state.guidance]")
        assert state == [heat, arrows], condition  # what the stream sent for that condition
        assert (_pixel(page, 4, 8) == heat_colour) == heat, condition  # the cell's heatmap colour, or not
    with server.http() as h:
        p = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"][4][8]
    assert _close(_pixel(page, 4, 8), tuple(int(v) for v in colours(p)))


def test_with_the_viewer_token_the_headset_only_watches(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = _open(chromium, server, mid, token=VIEWER)
    place_grid(page, CELL)
    set_head(page, 2.0, 2.0)
    set_head(page, 6.0, 2.0)
    select(page)
    assert page.evaluate("window.marsXr.hud.notice.lines")[0].startswith("Watching only")
    assert page.evaluate("window.marsXr.poster.posted") == []
    with server.http() as h:
        assert h.get(f"/api/v1/missions/{mid}").json()["actions"] == 0


def test_without_webxr_the_page_links_the_2d_viewer(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = headset_page(chromium, f"{server.url}/xr/?mission={mid}&token={VIEWER}", emulate=False)
    page.wait_for_function("!document.getElementById('fallback').hidden", timeout=30000)
    assert "No headset view here" in page.inner_text("#fallback")
    assert page.get_attribute("#fallback a", "href") == f"/?mission={mid}&token={VIEWER}"


def test_a_refused_token_or_an_unknown_mission_says_so_and_stops(server: MarsServe, chromium: Any) -> None:
    page = headset_page(chromium, f"{server.url}/xr/?mission=m-nope&token={VIEWER}")
    page.wait_for_function("window.marsXr.stream && window.marsXr.stream.refused", timeout=30000)
    assert page.evaluate("window.marsXr.stream.refused.code") == 4404
    assert "no such mission" in page.inner_text("#error")
    page.wait_for_timeout(1500)  # the first retry would have come after 0.5 s
    assert page.evaluate("window.marsXr.stream.connects") == 1
    page = headset_page(chromium, f"{server.url}/xr/?token=wrong-token-9")
    page.wait_for_function("document.getElementById('error').textContent.includes('401')", timeout=30000)


def test_a_128_by_128_grid_renders_and_updates_only_changed_cells(server: MarsServe, chromium: Any) -> None:
    grid = {"rows": 128, "cols": 128, "cell_size_m": 1.0, "origin_lat_deg": 47.0, "origin_lon_deg": 8.0}
    mid = _mission(server, grid=grid, simulation={"seed": 3, "n_targets": 4}, expected_targets=4)
    page = _open(chromium, server, mid)
    place_grid(page, 1.0)
    set_head(page, 64.0, 64.0, y=60.0, pitch_deg=-90.0)
    frames0 = int(page.evaluate("window.marsXr.pmfFrames.length"))
    with server.http() as h:
        h.post(f"/api/v1/missions/{mid}/detections", json={"row": 64, "col": 64, "present": True})
        p = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"][64][64]
    page.wait_for_function(f"window.marsXr.grid.values[64 * 128 + 64] === {p!r}", timeout=30000)
    updates = page.evaluate(f"window.marsXr.pmfFrames.slice({frames0})")
    assert updates and all(u["changed"] < 128 * 128 // 4 for u in updates)
    assert _close(_pixel(page, 64, 64, 0.5, 0.5), tuple(int(v) for v in colours(p)), tol=4)
    wait_frames(page, 30)
    assert page.evaluate("window.marsXr.frameStats(30).frames") == 30
    assert page.errors == []


def test_a_killed_and_restarted_server_is_resumed_with_since(tmp_path: Path, chromium: Any) -> None:
    srv = MarsServe(tmp_path / "mars.db", free_port(), OPERATOR, VIEWER).start()
    try:
        mid = _mission(srv)
        page = _open(chromium, srv, mid)
        place_grid(page, CELL)
        set_head(page, **TOP)
        srv.kill()
        page.wait_for_function("window.marsXr.stream.ws.readyState === 3", timeout=30000)
        srv.start()
        page.wait_for_function("window.marsXr.stream.connects >= 2 && window.marsXr.stream.ws.readyState === 1",
                               timeout=30000)
        assert "&since=" in page.evaluate("window.marsXr.stream.lastUrl")
        with srv.http() as h:
            h.post(f"/api/v1/missions/{mid}/detections", json={"row": 1, "col": 7, "present": True})
            p = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"][1][7]
        page.wait_for_function(f"window.marsXr.grid.values[1 * 9 + 7] === {p!r}", timeout=30000)
        assert _close(_pixel(page, 1, 7), tuple(int(v) for v in colours(p)))
    finally:
        srv.stop()


def test_table_top_mode_moves_and_acts_by_pointing_at_cells(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = headset_page(chromium, f"{server.url}/xr/?mission={mid}&token={OPERATOR}")
    page.wait_for_function("!document.getElementById('enter').disabled", timeout=30000)
    page.select_option("#mode", "table")
    enter_session(page)
    page.wait_for_function("window.marsXr.stream.state !== null", timeout=30000)
    set_head(page, 0.0, 0.0, pitch_deg=-40.0)
    select(page)  # one select puts the scaled-down grid on the "table" in front
    assert page.evaluate("window.marsXr.placement.placed && window.marsXr.placement.mode") == "table"
    scale = page.evaluate("window.marsXr.grid.root.scale.x")
    assert abs(scale * 9 * CELL - 0.8) < 1e-6  # the whole 36 m grid is 0.8 m across
    aim_at_cell(page, 0, 1)
    select(page)  # a neighbouring cell: move there
    _wait_person(page, (0, 1))
    aim_at_cell(page, 2, 3)
    select(page)  # not next to the person: nothing posted
    assert page.evaluate("window.marsXr.notice").startswith("Select the ringed cell")
    aim_at_cell(page, 0, 1)
    select(page)  # the person's own cell: act
    page.wait_for_function("window.marsXr.stream.state.mission.acts === 1", timeout=30000)
    assert page.evaluate("window.marsXr.poster.posted") == ["E", "act"]
    assert _person(server, mid) == (0, 1)
    assert page.errors == []


def test_the_dial_turns_the_grid_and_squeeze_starts_the_placement_over(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = _open(chromium, server, mid)
    place_grid(page, CELL)
    x, _, z = page.evaluate("window.marsXr.cellWorld(0, 2)")
    assert abs(x - 2.5 * CELL) < 1e-6 and abs(z - 0.5 * CELL) < 1e-6  # row 0 along +x, as placed
    page.evaluate("window.marsXr.setDial(90)")  # a quarter turn anticlockwise seen from above, about the origin
    x, _, z = page.evaluate("window.marsXr.cellWorld(0, 2)")
    assert abs(x - 0.5 * CELL) < 1e-6 and abs(z + 2.5 * CELL) < 1e-6
    page.evaluate("window.xrDevice.controllers.right.updateButtonValue('squeeze', 1)")
    wait_frames(page)
    page.evaluate("window.xrDevice.controllers.right.updateButtonValue('squeeze', 0)")
    page.wait_for_function("window.marsXr.placement.phase === 'origin' && !window.marsXr.grid.root.visible")
    assert page.evaluate("window.marsXr.hud.notice.lines")[0].startswith("Stand on (or look at) the grid's origin")
    place_grid(page, CELL)
    page.evaluate("window.marsXr.session.end()")  # leaving the session forgets the placement (its space is gone)
    page.wait_for_function("window.marsXr.session === null && window.marsXr.placement.phase === 'origin'")
    enter_session(page)
    place_grid(page, CELL)
    assert page.evaluate("window.marsXr.placement.placed") is True


def test_an_operator_monitor_may_view_another_condition(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)  # the mission's condition: combined
    page = headset_page(chromium, f"{server.url}/xr/?mission={mid}&token={OPERATOR}&condition=heatmap")
    page.wait_for_function("window.marsXr.condition === 'heatmap'", timeout=30000)
    assert "&condition=heatmap" in page.evaluate("window.marsXr.stream.lastUrl")
    assert page.evaluate("window.marsXr.stream.state.guidance") is None


def test_no_go_cells_are_drawn_as_walls_not_as_cleared_cells(server: MarsServe, chromium: Any) -> None:
    plain = _mission(server)
    with server.http() as h:
        cells = h.get(f"/api/v1/missions/{plain}/pmf?format=geojson").json()["features"]
        grid = h.get(f"/api/v1/missions/{plain}").json()["grid"]
        corners = h.get(f"/api/v1/missions/{plain}/area").json()["corners"]
    outline = [[c["lon_deg"], c["lat_deg"]] for c in corners]
    area = {"type": "Polygon", "coordinates": [[*outline, outline[0]]]}  # the whole grid: every cell inside
    ring = next(f["geometry"]["coordinates"][0] for f in cells
                if (f["properties"]["row"], f["properties"]["col"]) == (2, 6))
    lon, lat = (sum(p[0] for p in ring[:4]) / 4, sum(p[1] for p in ring[:4]) / 4)
    mid = _mission(server, grid=grid, area=area, no_go=[{"circle": {"lat_deg": lat, "lon_deg": lon, "radius_m": 1.0}}])
    page = _open(chromium, server, mid)
    assert page.evaluate("window.marsXr.area.blocked[2][6]") is True
    assert page.evaluate("window.marsXr.grid.wallCount") == 1
    place_grid(page, CELL)
    set_head(page, **TOP)
    wall = _pixel(page, 2, 6, 0.5, 0.5)
    assert wall[0] > 150 and wall[1] < 90 and wall[2] < 90, wall  # red, not the darkest heatmap colour
    assert not _close(wall, tuple(int(v) for v in colours(0.0)), tol=30)
    with server.http() as h:
        h.post(f"/api/v1/missions/{mid}/commands", json={"command": "set_condition", "value": "arrow"})
    page.wait_for_function("window.marsXr.condition === 'arrow'", timeout=30000)
    wait_frames(page, 3)
    assert _close(_pixel(page, 2, 6, 0.5, 0.5), wall)  # walls in every condition


def test_a_see_through_heatmap_blends_with_what_is_behind_it(server: MarsServe, chromium: Any) -> None:
    mid = _mission(server)
    page = headset_page(chromium, f"{server.url}/xr/?mission={mid}&token={VIEWER}&opacity=0.5")
    enter_session(page)
    page.wait_for_function("window.marsXr.stream.state !== null", timeout=30000)
    place_grid(page, CELL)
    set_head(page, **TOP)
    with server.http() as h:
        p = h.get(f"/api/v1/missions/{mid}/pmf").json()["p"][4][8]
    behind = (0x20, 0x22, 0x25)  # the emulator shows the page's background where a headset shows the room
    heat = tuple(int(v) for v in colours(p))
    blend = tuple(round((a + b) / 2) for a, b in zip(heat, behind, strict=True))
    assert _close(_pixel(page, 4, 8), blend, tol=4)
