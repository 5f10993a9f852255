"""Soak: one hour of flight for 4 simulated vehicles (at 100x) through ``mars serve --vehicle`` in live pacing,
with 50 WebSocket clients and a person walking: the service's resident memory stays flat, every client keeps
its stream (strictly increasing ``seq``) to the end, and the service still answers."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections import Counter
from pathlib import Path

import psutil
import pytest
from websockets.asyncio.client import connect

from mission import STUDY_GRID, Scenario
from sim_vehicle import SimFleet
from sim_vehicle.flight_state import FlightSettings
from tests.hardening.conftest import VIEWER
from tests.hardening.loop import LoopThread
from tests.hardening.serve import ServeProcess
from tests.waiting import wait_until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]
MID = "soak"
VEHICLES = 4
CLIENTS = 50
SPEEDUP = 100.0
FLIGHT_S = 3600.0  # sim seconds of flight, at least
MIN_READINGS = 100  # and at least this many readings stored: a starved service flies on until it has them
DEADLINE_WALL_S = 240.0  # a bound on a hang, not a speed: on an idle machine the hour takes ~35 s
WARMUP_WALL_S = 6.0  # the first plans, first snapshots, imports: not a leak
MAX_GROWTH_BYTES = 10 << 20
CHURN = 60  # short-lived extra clients, one after the other (a count, not as many as the machine manages)



class Streams:
    """``CLIENTS`` WebSocket clients on the loop thread; each checks its own ``seq`` order."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.messages: Counter[int] = Counter()
        self.types: Counter[str] = Counter()
        self.errors: list[str] = []
        self.open = 0
        self.stop = asyncio.Event()
        self.tasks: list[asyncio.Task[None]] = []
        self.churned = 0
        self.churn_task: asyncio.Task[None] | None = None

    async def end_churn(self) -> None:
        """Wait for every short-lived client to have come and gone."""
        if self.churn_task is not None:
            await self.churn_task

    async def start(self) -> None:
        self.stop = asyncio.Event()
        self.tasks = [asyncio.create_task(self._client(i)) for i in range(CLIENTS)]
        while self.open < CLIENTS and not self.errors:
            await asyncio.sleep(0.05)
        self.churn_task = asyncio.create_task(self._churn())

    async def _churn(self) -> None:
        """Clients that come and go all along (headsets waking up, browsers reloading): the hub must forget them."""
        while self.churned < CHURN:
            try:
                async with connect(self.url, open_timeout=60, ping_interval=None) as ws:
                    await asyncio.wait_for(ws.recv(), 10)  # the snapshot
                    self.churned += 1
            except Exception as exc:  # noqa: BLE001 - reported by the test
                self.errors.append(f"churn: {exc!r}")
                return
            await asyncio.sleep(0.05)

    async def _client(self, i: int) -> None:
        try:
            # the server pings its clients itself (application "ping" messages); the library's own keepalive
            # would only measure how starved this test process is
            async with connect(self.url, max_size=None, open_timeout=60, ping_interval=None) as ws:
                self.open += 1
                last = 0
                while not self.stop.is_set():
                    try:
                        raw = await asyncio.wait_for(ws.recv(), 0.5)
                    except TimeoutError:
                        continue
                    msg = json.loads(raw)
                    self.messages[i] += 1
                    self.types[msg["type"]] += 1
                    if "seq" in msg:
                        ok = msg["seq"] >= last if msg["type"] == "snapshot" else msg["seq"] > last
                        if not ok:
                            self.errors.append(f"client {i}: seq {msg['seq']} after {last}")
                        last = msg["seq"]
                self.open -= 1
        except Exception as exc:  # noqa: BLE001 - any failure of a client is a finding, reported by the test
            self.errors.append(f"client {i}: {exc!r}")

    async def close(self) -> None:
        self.stop.set()
        await asyncio.gather(*self.tasks)


def test_one_hour_of_flight_with_4_vehicles_and_50_clients_keeps_memory_flat(loop: LoopThread, tmp_path: Path) -> None:
    scenario = Scenario.random(STUDY_GRID, 3, 21, n_drones=VEHICLES)
    settings = FlightSettings(takeoff_alt_m=scenario.survey_alt_m, battery_endurance_s=20 * FLIGHT_S)
    fleet = SimFleet(scenario, "udpin://127.0.0.1:0", VEHICLES, speedup=SPEEDUP, seed=21, settings=settings)
    loop.run(fleet.start())
    # the WebSocket library's keepalive closes a client whose pong the server has not read in MARS_WS_PING_S (20 s
    # by default); next to two busy processes this service fell that far behind its 50 clients: 60 s here, a bound
    # on a hang (the soak measures memory and streams, not how fast a starved service reads its sockets)
    serve = ServeProcess(tmp_path / "soak.db", tmp_path / "serve.log", vehicles=(fleet.gcs_url(),),
                         env={"MARS_WS_PING_S": "60"})
    streams = Streams(f"{serve.ws_base}/api/v1/missions/{MID}/stream?token={VIEWER}")
    proc = psutil.Process(serve.proc.pid)
    samples: list[tuple[float, float, int]] = []  # (wall s, sim s, rss bytes)
    try:
        # the default planner (belief sampling), what a field service runs: before session 9's speed-up it cost
        # about 7x the tuned MDP's CPU per plan with 4 drones and an unknown count and this soak named "mars"
        # (at load 10 the streams' keepalive pings timed out); now 1.4x (docs/planner.md, "Speed")
        r = serve.http.post("/api/v1/missions", json={
            "mission_id": MID, "pacing": "live", "drones": VEHICLES, "targets_known": False,
            "simulation": {"scenario": scenario.to_dict()}})
        assert r.status_code == 201, r.text
        loop.run(streams.start(), timeout_s=240)  # a hang bound: 50 handshakes took ~120 s at load 12
        assert not streams.errors and streams.open == CLIENTS
        t0 = time.monotonic()
        here = (0, 0)
        moves = 0
        stored = 0
        progress: list[tuple[float, ...]] = []
        while (sim_s := min(fleet.status(s).sim_time_s for s in fleet.vehicles)) < FLIGHT_S or stored < MIN_READINGS:
            assert time.monotonic() - t0 < DEADLINE_WALL_S, f"only {sim_s:.0f} sim s flown, {stored} readings stored"
            stored = serve.http.get(f"/api/v1/missions/{MID}").json()["readings"]
            step = "S" if moves % 8 < 4 else "N"  # the person walks up and down the west column
            if serve.http.post(f"/api/v1/missions/{MID}/actions", json={"action": step}).status_code == 200:
                here = (here[0] + (1 if step == "S" else -1), here[1])
            moves += 1
            samples.append((time.monotonic() - t0, sim_s, proc.memory_info().rss))
            if not progress or samples[-1][0] - progress[-1][0] >= 10:  # a timeline, printed if it fails
                progress.append((samples[-1][0], sim_s, sum(v.readings_made for v in fleet.vehicles.values()), stored,
                                 sum(len(v.detections) for v in fleet.vehicles.values()), fleet.datagrams_in,
                                 fleet.datagrams_out, sum(proc.cpu_times()[:2])))
                print("wall {:.0f} s, sim {:.0f} s, readings made {:.0f}, stored {:.0f}, unacknowledged {:.0f}, fleet "
                      "datagrams in {:.0f} out {:.0f}, service CPU {:.1f} s".format(*progress[-1]), flush=True)
            time.sleep(0.5)
        wall_s = time.monotonic() - t0
        loop.run(streams.end_churn(), timeout_s=120)
        # the server notices the last close and detaches the client: wait for the hub to count only the 50
        counted: list[int] = []
        with contextlib.suppress(AssertionError):  # reported below, with the errors of the clients
            wait_until(lambda: counted.append(serve.http.get("/api/v1/health").json()["stream_clients"])
                       or counted[-1] == CLIENTS, "the hub to forget every short-lived client", timeout_s=30)
        health = serve.http.get("/api/v1/health").json()
        mission = serve.http.get(f"/api/v1/missions/{MID}").json()
        vehicles = serve.http.get(f"/api/v1/missions/{MID}/vehicles").json()["items"]
        events = serve.http.get(f"/api/v1/missions/{MID}/events", params={"limit": 1}).json()["last_seq"]
        made = sum(v.readings_made for v in fleet.vehicles.values())  # at the same moment as the mission view
        loop.run(streams.close(), timeout_s=120)
    finally:
        serve.stop()
        loop.run(fleet.stop(), timeout_s=60)

    after_warmup = [s for s in samples if s[0] >= WARMUP_WALL_S]
    assert len(after_warmup) >= 10
    start_rss, end_rss = after_warmup[0][2], samples[-1][2]
    peak_rss = max(s[2] for s in after_warmup)
    given_up = sum(v.detections.dropped for v in fleet.vehicles.values())
    airborne = [fleet.status(s).in_air for s in fleet.vehicles]
    print(f"\nsoak: {FLIGHT_S:.0f} sim s x {VEHICLES} vehicles in {wall_s:.1f} s wall (speedup {SPEEDUP:g}), "
          f"{CLIENTS} clients, {events} events, {mission['readings']} readings stored of {made} made "
          f"({given_up} given up by the vehicles), {moves} person moves, {streams.churned} short-lived clients; "
          f"messages per client min {min(streams.messages.values())} max {max(streams.messages.values())}, "
          f"types {dict(streams.types)}; RSS at {after_warmup[0][0]:.0f} s {start_rss / 2**20:.1f} MiB, "
          f"end {end_rss / 2**20:.1f} MiB, peak {peak_rss / 2**20:.1f} MiB, first sample {samples[0][2] / 2**20:.1f} MiB")
    assert not streams.errors, streams.errors[:5]
    assert len(streams.messages) == CLIENTS and min(streams.messages.values()) > 100  # every client kept streaming
    assert streams.churned == CHURN  # every short-lived client came, took its snapshot and left
    assert health["stream_clients"] == CLIENTS, (counted[-5:], streams.open)  # and the hub forgot each one
    assert health["status"] == "ok" and all(v["link_state"] in ("connected", "reconnected") for v in vehicles)
    # Readings are re-planned one by one, so under CPU load the service falls behind the vehicles; they keep
    # unacknowledged readings and resend them, so nothing is lost, only delayed: ask for steady intake, none given up.
    assert mission["status"] == "running" and mission["readings"] > 100 and given_up == 0
    assert all(airborne)  # an hour in the air, all four
    assert end_rss - start_rss < MAX_GROWTH_BYTES, "resident memory grew over the soak"
    assert peak_rss - start_rss < 2 * MAX_GROWTH_BYTES

