"""REST contract: missions, PMF (json/png/geojson), guidance, detections, actions, events, metrics, vehicles."""

from __future__ import annotations

import io
from typing import Any

import httpx
import numpy as np
import pytest
from PIL import Image

from api.heatmap import colours
from mission import SensorModel, posterior
from tests.api.conftest import OP, VIEW

pytestmark = pytest.mark.anyio

TARGETS = [[0, 2], [3, 6]]


async def create(client: httpx.AsyncClient, **body: Any) -> dict[str, Any]:
    body.setdefault("simulation", {"targets": TARGETS})
    r = await client.post("/api/v1/missions", json=body, headers=OP)
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


async def act(client: httpx.AsyncClient, mid: str, action: str, **extra: Any) -> httpx.Response:
    return await client.post(f"/api/v1/missions/{mid}/actions", json={"action": action, **extra}, headers=OP)


async def test_create_list_get_a_simulated_mission(client: httpx.AsyncClient) -> None:
    m = await create(client, name="round 1", condition="arrow")
    assert m["status"] == "running" and m["simulated"] and m["condition"] == "arrow"
    assert m["grid"]["rows"] == 5 and m["grid"]["cols"] == 9  # the study grid by default
    assert m["expected_targets"] == 2.0  # from the scenario's targets
    assert m["person"]["row"] == 0 and m["person"]["col"] == 0 and -90 < m["person"]["lat_deg"] < 90
    listed = (await client.get("/api/v1/missions", headers=VIEW)).json()["items"]
    assert [x["mission_id"] for x in listed] == [m["mission_id"]]
    got = (await client.get(f"/api/v1/missions/{m['mission_id']}", headers=VIEW)).json()
    assert got["name"] == "round 1"
    r = await client.get("/api/v1/missions/nope", headers=VIEW)
    assert r.status_code == 404 and "nope" in r.json()["detail"]


async def test_a_seeded_mission_places_its_targets_reproducibly(client: httpx.AsyncClient) -> None:
    a = await create(client, simulation={"seed": 11}, expected_targets=3)
    b = await create(client, simulation={"seed": 11}, expected_targets=3)
    ev_a = (await client.get(f"/api/v1/missions/{a['mission_id']}/events?limit=1", headers=VIEW)).json()
    ev_b = (await client.get(f"/api/v1/missions/{b['mission_id']}/events?limit=1", headers=VIEW)).json()
    ta = ev_a["items"][0]["event"]["config"]["scenario"]["targets"]
    assert ta == ev_b["items"][0]["event"]["config"]["scenario"]["targets"] and len(ta) == 3


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"grid": {"rows": 0, "cols": 3, "cell_size_m": 1, "origin_lat_deg": 0, "origin_lon_deg": 0}}, "rows"),
        ({"fp_rate": 0.7}, "fp_rate"),
        ({"person_start": [9, 9]}, "person_start"),
        ({"simulation": {"seed": 1, "targets": [[0, 1]]}}, "simulation"),
        ({"condition": "hologram"}, "condition"),
        ({"drones": 2, "drone_starts": [[0, 1]]}, "drone_starts"),
        ({"simulation": {"targets": [[7, 7]]}}, "targets"),
        ({"colour": "red"}, "colour"),
        ({"grid": {"rows": 1000, "cols": 1000, "cell_size_m": 1, "origin_lat_deg": 0, "origin_lon_deg": 0}}, "grid"),
    ],
)
async def test_an_invalid_spec_is_422_naming_the_field(client: httpx.AsyncClient, body: dict[str, Any], field: str) -> None:
    r = await client.post("/api/v1/missions", json=body, headers=OP)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert any(field in [str(x) for x in d["loc"]] or field in d["msg"] for d in detail), detail


async def test_a_detection_updates_the_pmf_by_bayes_rule(client: httpx.AsyncClient) -> None:
    m = await create(client, simulation=None, expected_targets=4)
    mid = m["mission_id"]
    before = (await client.get(f"/api/v1/missions/{mid}/pmf", headers=VIEW)).json()["p"]
    r = await client.post(f"/api/v1/missions/{mid}/detections", json={"row": 2, "col": 5, "present": True}, headers=OP)
    assert r.status_code == 200 and r.json()["accepted"] == 1
    after = (await client.get(f"/api/v1/missions/{mid}/pmf", headers=VIEW)).json()["p"]
    expected = posterior(before[2][5], True, SensorModel(0.10, 0.01))
    assert after[2][5] == pytest.approx(float(expected), rel=1e-12)
    assert after[2][5] > before[2][5]


async def test_detections_by_position_and_in_a_batch(client: httpx.AsyncClient) -> None:
    mid = (await create(client, simulation=None))["mission_id"]
    cell = (await client.get(f"/api/v1/missions/{mid}/vehicles", headers=VIEW)).json()["items"][0]
    where = {"lat_deg": cell["lat_deg"], "lon_deg": cell["lon_deg"]}
    r = await client.post(f"/api/v1/missions/{mid}/detections", json={**where, "present": False}, headers=OP)
    assert r.status_code == 200
    pmf = (await client.get(f"/api/v1/missions/{mid}/pmf", headers=VIEW)).json()["p"]
    assert pmf[cell["row"]][cell["col"]] < 0.01  # an absent reading at the drone's own cell
    batch = {"detections": [{"row": 1, "col": 1, "present": True}, {"row": 1, "col": 1, "present": True}]}
    r = await client.post(f"/api/v1/missions/{mid}/detections", json=batch, headers=OP)
    assert r.json()["accepted"] == 2 and r.json()["last_seq"] == r.json()["first_seq"] + 1
    bad = {"detections": [{"row": 1, "col": 1, "present": True}, {"row": 1, "col": 99, "present": True}]}
    r = await client.post(f"/api/v1/missions/{mid}/detections", json=bad, headers=OP)
    assert r.status_code == 422 and "detections[1].row" in r.json()["detail"][0]["loc"]
    outside = {"lat_deg": 10.0, "lon_deg": 10.0, "present": True}
    r = await client.post(f"/api/v1/missions/{mid}/detections", json=outside, headers=OP)
    assert r.status_code == 422 and "outside" in r.text
    for body in ({"row": 1, "present": True}, {"row": True, "col": 1, "present": True},
                 {"row": 1, "col": 1, "lat_deg": 47.4, "lon_deg": 8.5, "present": True}):
        r = await client.post(f"/api/v1/missions/{mid}/detections", json=body, headers=OP)
        assert r.status_code == 422, body
    r = await client.post(f"/api/v1/missions/{mid}/detections", json={"row": 1.0, "col": 2, "present": True}, headers=OP)
    assert r.status_code == 200  # 1.0 is an integer in JSON


async def test_moves_acts_detonations_and_the_end(client: httpx.AsyncClient) -> None:
    # targets at (0, 2) and (3, 6); the person starts at (0, 0)
    mid = (await create(client))["mission_id"]
    assert (await act(client, mid, "E")).json()["mission"]["person"]["col"] == 1
    r = await act(client, mid, "N")
    assert r.status_code == 422 and "leave" in r.text
    r = await act(client, mid, "act", outcome="target")
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "outcome"
    r = await act(client, mid, "act")
    assert r.json()["outcome"] == "empty"
    assert (await act(client, mid, "E")).json()["detonation"] is False
    r = await act(client, mid, "act")
    assert r.json()["outcome"] == "target" and r.json()["mission"]["targets_found"] == 1
    r = await act(client, mid, "S")  # leaving a resolved cell detonates nothing
    assert r.json()["detonation"] is False
    for step in ["S", "S", "E", "E", "E"]:
        await act(client, mid, step)
    r = await act(client, mid, "E")  # (3, 5) -> (3, 6) ...
    assert r.json()["mission"]["person"]["col"] == 6
    r = await act(client, mid, "E")  # ... and walking off the target at (3, 6) detonates it
    body = r.json()
    assert body["detonation"] is True and body["mission"]["status"] == "ended"
    assert body["mission"]["detonations_at"] == [[3, 6]]
    r = await act(client, mid, "W")
    assert r.status_code == 409 and "ended" in r.json()["detail"]
    r = await client.post(f"/api/v1/missions/{mid}/detections", json={"row": 0, "col": 0, "present": True}, headers=OP)
    assert r.status_code == 409
    g = (await client.get(f"/api/v1/missions/{mid}/guidance", headers=VIEW)).json()
    assert g["path"] == [] and "ended" in g["explanation"][0]


async def test_a_field_mission_needs_the_reported_outcome(client: httpx.AsyncClient) -> None:
    mid = (await create(client, simulation=None, expected_targets=1))["mission_id"]
    r = await act(client, mid, "act")
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "outcome"
    r = await act(client, mid, "act", outcome="target")
    assert r.json()["outcome"] == "target" and r.json()["mission"]["status"] == "ended"


async def test_simulated_turns_fly_the_drone_and_follow_the_guidance(client: httpx.AsyncClient) -> None:
    created = await create(client)
    mid = created["mission_id"]
    assert created["readings"] == 3  # the round's first drone turn: flown and read before the person acts
    g = (await client.get(f"/api/v1/missions/{mid}/guidance", headers=VIEW)).json()
    assert g["next_action"] in {"N", "S", "E", "W", "act"} and g["path"] and g["explanation"]
    assert g["path"][0]["row"] == 0 and "lat_deg" in g["path"][0]
    drone = (await client.get(f"/api/v1/missions/{mid}/vehicles", headers=VIEW)).json()["items"][0]
    leg = drone["leg"]
    assert len(leg) == 3 and [drone["row"], drone["col"]] == leg[-1]
    r = await act(client, mid, g["next_action"])
    drone = (await client.get(f"/api/v1/missions/{mid}/vehicles", headers=VIEW)).json()["items"][0]
    assert len(drone["leg"]) == 3 and [drone["row"], drone["col"]] == drone["leg"][-1]  # flew its next leg
    assert abs(drone["leg"][0][0] - leg[-1][0]) + abs(drone["leg"][0][1] - leg[-1][1]) == 1
    assert r.json()["mission"]["readings"] == 6
    for _ in range(4):
        g = (await client.get(f"/api/v1/missions/{mid}/guidance", headers=VIEW)).json()
        if g["next_action"] is None:
            break
        await act(client, mid, g["next_action"])
    metrics = (await client.get(f"/api/v1/missions/{mid}/metrics", headers=VIEW)).json()
    assert metrics["compliance_rate"] == 1.0 and metrics["total_moves"] >= 2 and metrics["readings"] >= 6


async def test_pmf_as_png_uses_the_log_scale_with_a_legend(client: httpx.AsyncClient) -> None:
    mid = (await create(client, simulation=None))["mission_id"]
    for _ in range(3):
        await client.post(f"/api/v1/missions/{mid}/detections", json={"row": 1, "col": 4, "present": True}, headers=OP)
    pmf = np.array((await client.get(f"/api/v1/missions/{mid}/pmf", headers=VIEW)).json()["p"])
    r = await client.get(f"/api/v1/missions/{mid}/pmf?format=png&cell_px=10", headers=VIEW)
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    img = np.asarray(Image.open(io.BytesIO(r.content)).convert("RGB"))
    assert img.shape[1] > 9 * 10 + 40  # room for the colour bar
    pad = 12
    hot = img[pad + 1 * 10 + 5, pad + 4 * 10 + 5]
    cold = img[pad + 4 * 10 + 5, pad + 8 * 10 + 5]
    assert tuple(hot) == tuple(colours(pmf[1, 4])) and tuple(cold) == tuple(colours(pmf[4, 8]))
    assert hot[0] > 200 and hot[1] > 200 and hot[2] < 100  # bright yellow
    r = await client.get(f"/api/v1/missions/{mid}/pmf?format=png&legend=false&cell_px=2", headers=VIEW)
    assert Image.open(io.BytesIO(r.content)).size == (18, 10)


async def test_pmf_as_geojson_cells(client: httpx.AsyncClient) -> None:
    mid = (await create(client))["mission_id"]
    r = await client.get(f"/api/v1/missions/{mid}/pmf?format=geojson", headers=VIEW)
    assert r.headers["content-type"].startswith("application/geo+json")
    doc = r.json()
    assert doc["type"] == "FeatureCollection" and len(doc["features"]) == 45
    ring = doc["features"][0]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5
    assert abs(ring[0][0] - 8.545594) < 1e-6 and abs(ring[0][1] - 47.397742) < 1e-6  # lon, lat of the origin
    r = await client.get(f"/api/v1/missions/{mid}/pmf?format=tiff", headers=VIEW)
    assert r.status_code == 422


async def test_events_are_paged(client: httpx.AsyncClient) -> None:
    mid = (await create(client))["mission_id"]
    await act(client, mid, "E")
    page = (await client.get(f"/api/v1/missions/{mid}/events?limit=2", headers=VIEW)).json()
    assert [i["seq"] for i in page["items"]] == [1, 2] and page["items"][0]["event"]["type"] == "MissionCreated"
    rest = (await client.get(f"/api/v1/missions/{mid}/events?since={page['next_since']}&limit=1000", headers=VIEW)).json()
    seqs = [i["seq"] for i in rest["items"]]
    assert seqs[0] == 3 and seqs[-1] == rest["last_seq"] == rest["next_since"]
    types = {i["event"]["type"] for i in rest["items"]}
    assert {"PersonMoved", "DroneMoved", "Reading", "LegAssigned"} <= types


async def test_commands_switch_the_condition_and_pause(client: httpx.AsyncClient) -> None:
    mid = (await create(client))["mission_id"]
    url = f"/api/v1/missions/{mid}/commands"
    r = await client.post(url, json={"command": "set_condition", "value": "heatmap"}, headers=OP)
    assert r.json()["condition"] == "heatmap"
    assert (await client.post(url, json={"command": "set_condition"}, headers=OP)).status_code == 422
    await client.post(url, json={"command": "pause"}, headers=OP)
    r = await act(client, mid, "E")
    assert r.status_code == 422 and "paused" in r.text
    await client.post(url, json={"command": "resume"}, headers=OP)
    assert (await act(client, mid, "E")).status_code == 200
    r = await client.post(f"/api/v1/missions/{mid}/end", json={"reason": "test over"}, headers=OP)
    assert r.json()["status"] == "ended" and r.json()["ended_reason"] == "test over"
    assert (await act(client, mid, "E")).status_code == 409


async def test_health_and_openapi_are_complete(client: httpx.AsyncClient) -> None:
    h = (await client.get("/api/v1/health")).json()
    assert h["status"] == "ok" and h["planner"] == "mars"
    spec = (await client.get("/openapi.json")).json()
    ops = [(p, m, op) for p, item in spec["paths"].items() for m, op in item.items()]
    assert len(ops) >= 13
    for path, method, op in ops:
        assert op.get("summary"), (path, method)
        if path.startswith("/api/v1/missions"):
            assert "401" in op["responses"], (path, method)
        if method == "post":
            assert "403" in op["responses"] and "409" in op["responses"], path
    schemas = spec["components"]["schemas"]
    for name in ("MissionCreate", "MissionOut", "GuidanceOut", "PmfOut", "CellDetection", "PositionDetection",
                 "DetectionBatch", "ActionIn", "SetCondition", "MetricsOut"):
        assert schemas[name].get("examples"), name
    assert (await client.get("/docs")).status_code == 200


async def test_a_body_over_the_limit_is_413(client: httpx.AsyncClient) -> None:
    big = b'{"name": "' + b"x" * (1 << 20) + b'"}'
    r = await client.post("/api/v1/missions", content=big, headers={**OP, "content-type": "application/json"})
    assert r.status_code == 413 and "too large" in r.json()["detail"]


async def test_a_new_mission_gets_the_belief_sampling_planner_unless_it_names_one(client: httpx.AsyncClient) -> None:
    plain = await create(client)
    named = await create(client, guidance="mars")
    configs = []
    for m in (plain, named):
        ev = (await client.get(f"/api/v1/missions/{m['mission_id']}/events?limit=1", headers=VIEW)).json()
        configs.append(ev["items"][0]["event"]["config"])
    assert (configs[0]["guidance"], configs[0]["drone_planner"]) == ("hindsight", "lookahead")
    assert (configs[1]["guidance"], configs[1]["drone_planner"]) == ("mars", "mars")
    g = (await client.get(f"/api/v1/missions/{plain['mission_id']}/guidance", headers=VIEW)).json()
    assert g["explanation"][0].startswith("Act at ") and "of the likely layouts" in g["explanation"][0]
