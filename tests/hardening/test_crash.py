"""kill -9 ``mars serve --vehicle`` at seeded random points of an accelerated mission, restart it on the same
database, again and again: the log only ever grows (every event a client had read is still there, unchanged),
every acknowledged input survives (an HTTP 2xx, a MARS_DETECTION_ACK the vehicle received), the rebuilt state is
the replay of the log, and the mission flies on to its end with every detection stored once.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from mission import STUDY_GRID, EventStore, Scenario, replay
from planner.humans import SimulatedPerson
from sim_vehicle import SimFleet
from tests.hardening.loop import LoopThread
from tests.hardening.serve import ServeProcess

pytestmark = [pytest.mark.integration, pytest.mark.timeout(900)]  # a hang bound (four lives of a round on a loaded machine)
MID = "crash"
#: ``make crash-loop`` sets MARS_CRASH_RUNS=20: that many seeded runs, 12 upwards (seed 12 was the one that lost
#: acknowledged readings one run in three; see docs/hardening.md)
SEEDS = tuple(range(12, 12 + int(os.environ.get("MARS_CRASH_RUNS", "2"))))
KILLS_PER_RUN = 3
SPEEDUP = 10.0



def _events(http: httpx.Client) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    since = 0
    while True:
        page = http.get(f"/api/v1/missions/{MID}/events", params={"since": since, "limit": 1000}).json()
        out.extend(page["items"])
        if not page["items"]:
            return out
        since = page["next_since"]


def _wait(http: httpx.Client, pred: Any, since: int, timeout_s: float = 30.0) -> list[dict[str, Any]]:
    deadline = time.monotonic() + timeout_s
    while True:
        events = _events(http)
        if pred([e for e in events if e["seq"] > since]):
            return events
        assert time.monotonic() < deadline, f"timed out; types since {since}: " \
                                            f"{[e['event']['type'] for e in events if e['seq'] > since][-20:]}"
        time.sleep(0.05)


def _types(events: list[dict[str, Any]]) -> list[str]:
    return [e["event"]["type"] for e in events]


def _turn_over(events: list[dict[str, Any]]) -> bool:
    """The drones' turn ended: their legs' reached items, then the guidance planned on the new PMF."""
    t = _types(events)
    return "ItemReached" in t and "GuidancePlanned" in t[t.index("ItemReached"):]


def _wait_link(http: httpx.Client, timeout_s: float = 120.0) -> None:  # a hang bound
    """Until the (restarted) service hears the vehicle: its link state, and telemetry stored after ``since``."""
    deadline = time.monotonic() + timeout_s
    while True:
        items = http.get(f"/api/v1/missions/{MID}/vehicles").json()["items"]
        if items and all(v["link_state"] in ("connected", "reconnected") for v in items):
            return
        assert time.monotonic() < deadline, f"vehicle link not back: {items}"
        time.sleep(0.05)


class Person:
    """The simulated person (follows the guidance) playing over HTTP; remembers every 2xx it got."""

    def __init__(self, http: httpx.Client, acked: list[tuple[int, str]], rng: np.random.Generator) -> None:
        self.http, self.acked, self.rng = http, acked, rng
        self.model = SimulatedPerson("compliant")

    def act(self) -> dict[str, Any] | None:
        mission = self.http.get(f"/api/v1/missions/{MID}").json()
        if mission["status"] == "ended":
            return None
        here = (mission["person"]["row"], mission["person"]["col"])
        g = self.http.get(f"/api/v1/missions/{MID}/guidance").json()
        pmf = self.http.get(f"/api/v1/missions/{MID}/pmf").json()
        action = self.model.choose(np.asarray(pmf["p"]), np.asarray(pmf["resolved"]), here, g["next_action"],
                                   self.rng)
        r = self.http.post(f"/api/v1/missions/{MID}/actions", json={"action": action})
        if r.status_code == 409:
            return None
        assert r.status_code == 200, r.text
        body: dict[str, Any] = r.json()
        self.acked.append((body["first_seq"], "PersonActed" if action == "act" else "PersonMoved"))
        return body

    def detect(self, row: int, col: int) -> None:
        r = self.http.post(f"/api/v1/missions/{MID}/detections", json={"row": row, "col": col, "present": False})
        if r.status_code == 200:
            self.acked.append((r.json()["first_seq"], "Reading"))


def _check_restart(serve: ServeProcess, db: Path, seen: list[dict[str, Any]], acked_http: list[tuple[int, str]],
                   acked_mavlink: set[tuple[int, int]]) -> tuple[list[dict[str, Any]], bool]:
    after = _events(serve.http)
    assert after[:len(seen)] == seen, "an event a client had read was lost or changed"
    by_seq = {e["seq"]: e["event"] for e in after}
    for seq, kind in acked_http:  # every 2xx: its first event is in the log
        assert by_seq[seq]["type"] == kind, (seq, kind)
    stored = {(e["system_id"], e["seq"]) for e in by_seq.values() if e["type"] == "Reading" and e["seq"] is not None}
    assert acked_mavlink <= stored, f"acknowledged detections lost: {sorted(acked_mavlink - stored)}"
    with EventStore(db, writer=False) as store:  # the rebuilt state is the replay of what was stored
        events = store.load(MID)
    pmf = np.array(serve.http.get(f"/api/v1/missions/{MID}/pmf").json()["p"])
    quiet = len(events) == len(_events(serve.http))  # nothing arrived meanwhile
    if quiet:
        assert np.array_equal(pmf, replay(events).pmf())
    mission = serve.http.get(f"/api/v1/missions/{MID}").json()
    assert mission["readings"] >= sum(1 for e in by_seq.values() if e["type"] == "Reading")
    return after, quiet


@pytest.mark.parametrize("seed", SEEDS)
def test_kill_9_at_random_points_loses_no_acknowledged_event(seed: int, loop: LoopThread, tmp_path: Path) -> None:
    rng = np.random.default_rng(seed)
    db, log = tmp_path / "field.db", tmp_path / "serve.log"
    scenario = Scenario.random(STUDY_GRID, 1, seed)
    fleet = SimFleet(scenario, "udpin://127.0.0.1:0", 1, speedup=SPEEDUP, seed=seed)
    loop.run(fleet.start())
    acked_mavlink: set[tuple[int, int]] = set()  # the vehicle's own record: detections it got an ACK for
    outbox = fleet.vehicles[1].detections
    ack = outbox.ack

    def recording_ack(seq: int) -> bool:
        if seq in outbox._pending:
            acked_mavlink.add((1, seq))
        return ack(seq)

    outbox.ack = recording_ack  # type: ignore[method-assign]
    acked_http: list[tuple[int, str]] = []
    seen: list[dict[str, Any]] = []
    kills: list[str] = []
    replays = 0
    try:
        run, ended = 0, False  # ended: the game ended before its planned kills (the last life only checks)
        while True:
            serve = ServeProcess(db, log, vehicles=(fleet.gcs_url(),))
            try:
                person = Person(serve.http, acked_http, rng)
                if run == 0:
                    r = serve.http.post("/api/v1/missions", json={
                        "mission_id": MID, "pacing": "turns", "simulation": {"scenario": scenario.to_dict()}})
                    assert r.status_code == 201, r.text
                else:
                    seen, quiet = _check_restart(serve, db, seen, acked_http, set(acked_mavlink))
                    replays += quiet
                _wait_link(serve.http)
                if run == KILLS_PER_RUN or ended:  # the last life: fly on to the end, no more kills
                    for _ in range(120):  # a bound, not a goal: the round ends when the targets are resolved
                        body = person.act()
                        if body is None or body["mission"]["status"] == "ended":
                            break
                        _wait(serve.http, _turn_over, body["last_seq"], 120)
                    assert serve.http.get(f"/api/v1/missions/{MID}").json()["status"] == "ended"
                    seen = _events(serve.http)
                    break
                for _ in range(int(rng.integers(0, 3))):  # some whole turns
                    body = person.act()
                    ended = body is None or body["mission"]["status"] == "ended"
                    if ended:
                        break
                    _wait(serve.http, _turn_over, body["last_seq"], 120)
                if not ended:  # then a turn cut short at a random moment, detections posted meanwhile
                    body = person.act()
                    ended = body is None or body["mission"]["status"] == "ended"
                cut_s = float(rng.uniform(0.0, 2.5))
                t_end = time.monotonic() + cut_s
                while time.monotonic() < t_end:
                    person.detect(int(rng.integers(0, 5)), int(rng.integers(0, 9)))
                    time.sleep(float(rng.uniform(0.0, 0.2)))
                seen = _events(serve.http)
                kills.append(f"{cut_s:.2f}s/{len(seen)}ev{' (ended)' if ended else ''}")
            finally:
                serve.kill9()
            run += 1
        readings = [e["event"] for e in seen if e["event"]["type"] == "Reading" and e["event"]["source"] == "mavlink"]
        keys = Counter((r["system_id"], r["seq"]) for r in readings)
        # (a game can end before the drone read anything: seed 27's person finds the one target at once)
        assert max(keys.values(), default=1) == 1, f"a detection was stored twice: {keys.most_common(3)}"
        assert acked_mavlink <= set(keys)
        v = fleet.vehicles[1]
        # Each reading is stored or still being resent: the vehicle resends until acknowledged (since the sim's
        # 6c0c7c5; before, it gave up after 40 sends on sim time, 2 s of wall time at 10x: less than a restart).
        assert set(keys) <= {(1, s) for s in range(v.readings_made)}
        assert v.detections.dropped == 0
        assert v.readings_made - len(keys) <= len(v.detections)
        print(f"\ncrash seed {seed}: kills at {kills}; {len(seen)} events, {len(acked_http)} HTTP acks, "
              f"{len(acked_mavlink)} MAVLink acks, {len(keys)} vehicle detections stored once, "
              f"PMF == replay(log) checked on {replays} of {KILLS_PER_RUN} restarts, "
              f"{v.detections.dropped} readings given up by the vehicle while the service was down")
    finally:
        loop.run(fleet.stop())
