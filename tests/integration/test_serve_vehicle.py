"""``mars serve --vehicle URL --db FILE`` against a simulated vehicle over MAVLink UDP, killed with SIGKILL.

The vehicle (an in-process :class:`sim_vehicle.SimFleet`) keeps flying while the service is down; the restarted
service must rebuild the same PMF and guidance, keep every event it had acknowledged, hear the vehicle again
(``LinkStateChanged`` "connected") and finish the turn that was cut off.
"""

from __future__ import annotations

import asyncio
import os
import re
import signal
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import pytest

from mission import STUDY_GRID, Scenario
from sim_vehicle import SimFleet
from tests.waiting import until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
ROOT = Path(__file__).resolve().parents[2]
OPERATOR, VIEWER = "op-token-for-tests", "viewer-token-for-tests"
MID = "field-1"


class Serve:
    """One ``mars serve --vehicle`` process; stderr goes to a file (a full pipe would stall the server)."""

    def __init__(self, proc: asyncio.subprocess.Process, url: str) -> None:
        self.proc = proc
        self.url = url

    @classmethod
    async def start(cls, db: Path, vehicle_url: str, log: Path, *extra: str) -> Serve:
        env = {**os.environ, "MARS_OPERATOR_TOKEN": OPERATOR, "MARS_VIEWER_TOKEN": VIEWER}
        with log.open("a") as err:
            proc = await asyncio.create_subprocess_exec(
                sys.executable, "-m", "mars", "-v", "serve", "--port", "0", "--db", str(db), "--vehicle", vehicle_url,
                *extra, cwd=ROOT, env=env, stdout=asyncio.subprocess.DEVNULL, stderr=err)
        start = log.stat().st_size if log.exists() else 0
        for _ in range(600):
            found = re.findall(r"listening on (http://\S+)", log.read_text()[start:] if start else log.read_text())
            if found and await _healthy(found[-1]):
                return cls(proc, found[-1])
            if proc.returncode is not None:
                break
            await asyncio.sleep(0.05)
        proc.kill()
        raise AssertionError(f"mars serve did not start:\n{log.read_text()[-3000:]}")

    async def kill9(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        await self.proc.wait()


async def _healthy(url: str) -> bool:
    try:
        async with httpx.AsyncClient(base_url=url, timeout=2.0) as http:
            return (await http.get("/api/v1/health")).status_code == 200
    except httpx.HTTPError:
        return False


async def _events(http: httpx.AsyncClient, since: int = 0) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    while True:
        page = (await http.get(f"/api/v1/missions/{MID}/events", params={"since": since, "limit": 1000})).json()
        out.extend(page["items"])
        if not page["items"]:
            return out
        since = page["next_since"]


async def _until(pred: Any, http: httpx.AsyncClient, since: int, timeout_s: float = 20.0) -> list[dict[str, Any]]:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while True:
        events = await _events(http, since)
        if pred(events):
            return events
        if loop.time() > deadline:
            raise AssertionError(f"timed out; events since {since}: {[e['event']['type'] for e in events]}")
        await asyncio.sleep(0.05)


def _turn_over(events: list[dict[str, Any]]) -> bool:
    """The adapter ends a turn by storing its legs' ItemReached events, then the guidance plan (GuidancePlanned)."""
    types = [e["event"]["type"] for e in events]
    return "ItemReached" in types and "GuidancePlanned" in types[types.index("ItemReached"):]


def _flying(events: list[dict[str, Any]]) -> bool:
    return any(e["event"]["type"] == "Reading" and e["event"]["source"] == "mavlink" for e in events)


async def _client(serve: Serve) -> httpx.AsyncClient:
    return httpx.AsyncClient(base_url=serve.url, headers={"Authorization": f"Bearer {OPERATOR}"}, timeout=10.0)


async def _act(http: httpx.AsyncClient) -> int:
    """The person's action once it is their turn (mars serve --vehicle serves the turn phase, as headsets poll)."""
    deadline = asyncio.get_running_loop().time() + 90  # a hang bound: a loaded machine flies slowly
    while True:
        turn = await http.get(f"/api/v1/missions/{MID}/turn")
        assert turn.status_code == 200 and turn.json()["phase"] in ("person", "drones"), turn.text
        if turn.json()["phase"] == "person":
            break
        assert asyncio.get_running_loop().time() < deadline, "the drones' turn did not end"
        await asyncio.sleep(0.05)
    guidance = (await http.get(f"/api/v1/missions/{MID}/guidance")).json()
    r = await http.post(f"/api/v1/missions/{MID}/actions", json={"action": guidance["next_action"]})
    assert r.status_code == 200, r.text
    return int(r.json()["last_seq"])


async def _view(http: httpx.AsyncClient) -> tuple[Any, Any]:
    pmf = (await http.get(f"/api/v1/missions/{MID}/pmf", params={"format": "json"})).json()["p"]
    g = (await http.get(f"/api/v1/missions/{MID}/guidance")).json()
    return pmf, {k: g[k] for k in ("path", "actions", "act_cell", "next_action", "explanation", "turn")}


def _link_back(events: list[dict[str, Any]]) -> bool:
    return any(e["event"]["type"] == "LinkStateChanged" and e["event"]["state"] == "connected" for e in events)


def test_kill9_mid_flight_and_between_turns_resumes_with_the_vehicle(tmp_path: Path) -> None:
    db, log = tmp_path / "field.db", tmp_path / "serve.log"
    scenario = Scenario.random(STUDY_GRID, 3, 7)

    async def main() -> None:
        async with SimFleet(scenario, "udpin://127.0.0.1:0", 1, speedup=4.0, seed=7) as fleet:
            vehicle = fleet.gcs_url()
            serve = await Serve.start(db, vehicle, log)
            async with await _client(serve) as http:
                r = await http.post("/api/v1/missions", json={"mission_id": MID, "pacing": "turns",
                                                              "simulation": {"scenario": scenario.to_dict()}})
                assert r.status_code == 201, r.text
                await _until(_link_back, http, 0)
                await _until(_turn_over, http, 0, 40)  # the round's first turn: take-off and the first leg
                last = await _act(http)  # turn 2: killed while the drone flies
                await _until(_flying, http, last)
                before = await _events(http)
            await serve.kill9()

            serve = await Serve.start(db, vehicle, log)
            async with await _client(serve) as http:
                after = await _events(http)
                assert after[: len(before)] == before, "an acknowledged event was lost or changed"
                resumed = await _until(lambda ev: _turn_over(ev) and _link_back(ev), http, before[-1]["seq"], 40)
                assert any(e["event"]["type"] == "ItemReached" for e in resumed)
                # quiet: the turn is over and the vehicle has every detection acknowledged (so stored)
                await until(lambda: len(fleet.vehicles[1].detections) == 0, "the last detections acknowledged")
                quiet = await _view(http)
                before = await _events(http)
            await serve.kill9()

            serve = await Serve.start(db, vehicle, log)
            async with await _client(serve) as http:
                view = await _view(http)
                assert view == quiet, f"the PMF or the guidance changed across the restart; log:\n{log.read_text()[-4000:]}"
                after = await _events(http)
                assert after[: len(before)] == before
                await _until(_link_back, http, before[-1]["seq"])
                last = await _act(http)  # turn 3 after two crashes: the drone flies again
                await _until(_turn_over, http, last, 40)
                await until(lambda: len(fleet.vehicles[1].detections) == 0, "the last detections acknowledged")
                events = await _events(http)
            await serve.kill9()
            readings = [e["event"] for e in events if e["event"]["type"] == "Reading"]
            keys = Counter((r["system_id"], r["seq"]) for r in readings)
            assert max(keys.values()) == 1, "a detection was stored twice"
            v = fleet.vehicles[1]
            assert len(keys) + v.detections.dropped + len(v.detections) == v.readings_made
            assert v.detections.dropped == 0

    asyncio.run(asyncio.wait_for(main(), 280))
