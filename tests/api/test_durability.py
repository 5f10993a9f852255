"""Durability in-process: a new app on the same store rebuilds every mission to the same PMF and guidance."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from api.app import create_app
from tests.api.conftest import OP, VIEW, make_settings

pytestmark = pytest.mark.anyio


async def _run(tmp_path: Path, script: list[tuple[str, str, dict[str, object] | None]]) -> list[httpx.Response]:
    app = create_app(make_settings(tmp_path))
    out = []
    transport = httpx.ASGITransport(app=app)
    async with app.router.lifespan_context(app), httpx.AsyncClient(transport=transport, base_url="http://t") as c:
        for method, url, body in script:
            out.append(await c.request(method, url, json=body, headers=OP))
    return out


@pytest.mark.parametrize("guidance", ["mars", "hindsight"])
async def test_a_restart_replays_the_store_to_the_same_pmf_and_guidance(tmp_path: Path, guidance: str) -> None:
    created = (await _run(tmp_path, [("POST", "/api/v1/missions",
                                      {"mission_id": "durable", "guidance": guidance,
                                       "simulation": {"targets": [[1, 3], [4, 4]]}})]))[0]
    assert created.status_code == 201
    base = "/api/v1/missions/durable"
    steps: list[tuple[str, str, dict[str, object] | None]] = []
    for action in ["E", "S", "E", "act", "E", "S"]:
        steps.append(("POST", f"{base}/actions", {"action": action}))
    steps.append(("POST", f"{base}/detections", {"row": 2, "col": 2, "present": True}))
    steps += [("GET", f"{base}/pmf", None), ("GET", f"{base}/guidance", None), ("GET", f"{base}", None),
              ("GET", f"{base}/vehicles", None)]
    before = await _run(tmp_path, steps)
    assert all(r.status_code == 200 for r in before), [r.text for r in before if r.status_code != 200]
    after = await _run(tmp_path, [("GET", f"{base}/pmf", None), ("GET", f"{base}/guidance", None),
                                  ("GET", f"{base}", None), ("GET", f"{base}/vehicles", None)])
    assert after[0].json() == before[-4].json()  # bit-identical PMF
    assert after[1].json() == before[-3].json()  # same guidance, explanation and hysteresis state
    assert after[2].json() == before[-2].json()
    assert after[3].json() == before[-1].json()
    assert after[2].json()["planner"] == guidance
    if guidance == "hindsight":  # the belief-sampling planner explains itself by its layouts
        assert "of the likely layouts" in after[1].json()["explanation"][0]
    # and the mission goes on from there
    more = await _run(tmp_path, [("POST", f"{base}/actions", {"action": "N"}), ("GET", f"{base}/events?limit=1000", None)])
    assert more[0].status_code == 200
    seqs = [i["seq"] for i in more[1].json()["items"]]
    assert seqs == list(range(1, len(seqs) + 1))


async def _readings(tmp_path: Path) -> list[tuple[int, int, bool]]:
    events = (await _run(tmp_path, [("GET", "/api/v1/missions/noisy/events?limit=1000", None)]))[0].json()["items"]
    return [(e["event"]["row"], e["event"]["col"], e["event"]["present"]) for e in events
            if e["event"]["type"] == "Reading"]


async def test_the_simulated_noise_is_the_same_with_or_without_a_restart(tmp_path: Path) -> None:
    # readings are seeded by (mission id, reading number): a resumed mission draws exactly what an unbroken one draws
    create = ("POST", "/api/v1/missions", {"mission_id": "noisy", "simulation": {"seed": 3}, "fp_rate": 0.45})
    move = ("POST", "/api/v1/missions/noisy/actions", {"action": "S"})
    back = ("POST", "/api/v1/missions/noisy/actions", {"action": "N"})
    unbroken, resumed = tmp_path / "a", tmp_path / "b"
    unbroken.mkdir()
    resumed.mkdir()
    await _run(unbroken, [create, move, back, move, back])
    await _run(resumed, [create, move])
    await _run(resumed, [back, move])
    await _run(resumed, [back])
    a, b = await _readings(unbroken), await _readings(resumed)
    assert len(a) == 15 and a == b  # the round's first drone turn, then one per action
    assert len({r[2] for r in a}) == 2  # with fp 0.45 both answers occur (fixed seed: this is deterministic)


async def test_viewer_reads_survive_the_restart(tmp_path: Path) -> None:
    await _run(tmp_path, [("POST", "/api/v1/missions", {"mission_id": "x1", "simulation": {"seed": 5}})])
    app = create_app(make_settings(tmp_path))
    transport = httpx.ASGITransport(app=app)
    async with app.router.lifespan_context(app), httpx.AsyncClient(transport=transport, base_url="http://t") as c:
        r = await c.get("/api/v1/missions", headers=VIEW)
        assert [m["mission_id"] for m in r.json()["items"]] == ["x1"]


async def test_an_unreadable_mission_does_not_keep_the_others_down(tmp_path: Path) -> None:
    import sqlite3

    await _run(tmp_path, [("POST", "/api/v1/missions", {"mission_id": "good", "simulation": {"seed": 1}}),
                          ("POST", "/api/v1/missions", {"mission_id": "bad", "simulation": {"seed": 2}})])
    db = sqlite3.connect(tmp_path / "mars.db")
    with db:
        db.execute("UPDATE events SET payload = '{\"type\": \"NoSuchEvent\"}' WHERE mission_id = 'bad' AND seq = 2")
    db.close()
    got = await _run(tmp_path, [("GET", "/api/v1/missions", None), ("GET", "/api/v1/missions/bad", None),
                                ("GET", "/api/v1/missions/good/guidance", None)])
    assert [m["mission_id"] for m in got[0].json()["items"]] == ["good"]
    assert got[1].status_code == 404 and got[2].status_code == 200
