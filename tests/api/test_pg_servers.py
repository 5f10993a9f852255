"""Two ``mars serve`` on one PostgreSQL (a command post, issue #17 item 4), as real processes on a throwaway
cluster: each owns the missions it created and serves the other's read-only; a headset on server B watches a
mission of server A and receives every guidance A's own headset receives; A killed with SIGKILL, its lease runs
out, B takes the mission over and the mission goes on there with nothing acknowledged lost."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from websockets.sync.client import ClientConnection, connect

from bench._pgcluster import PgCluster
from mission.pgstore import PgStore
from tests.api.conftest import VIEWER
from tests.api.test_crash import ROOT, Serve, hammer_detections, reap_servers  # noqa: F401 -- the fixture
from tests.pg import pg_cluster  # noqa: F401 -- the fixture
from tests.waiting import wait_until

# hang bounds: each test starts one or two `mars serve` children, which a starved machine starts slowly
pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]
LEASE_S = "3"  # short, so that the test waits little for A's lease to run out; A renews it every second


def _headset(stack: contextlib.ExitStack, server: Serve, mission_id: str) -> ClientConnection:
    ws = stack.enter_context(connect(f"{server.url.replace('http', 'ws')}/api/v1/missions/{mission_id}/stream?"
                                     f"token={VIEWER}"))
    first = json.loads(ws.recv(timeout=30))
    assert first["type"] == "snapshot"
    return ws


def _next_guidance(ws: ClientConnection) -> dict[str, Any]:
    while True:
        msg = json.loads(ws.recv(timeout=30))
        if msg.get("type") == "guidance":
            return msg  # type: ignore[no-any-return]


def _kill_and_take_over(a: Serve, b: Serve, mission_id: str) -> dict[str, Any]:
    """SIGKILL ``a``; once its lease of ``mission_id`` ran out, take the mission over on ``b``."""
    a.kill9()
    wait_until(lambda: b.http.get(f"/api/v1/missions/{mission_id}/lease").json()["expired"], "A's lease to run out",
               timeout_s=60)
    took = b.http.post(f"/api/v1/missions/{mission_id}/takeover")
    assert took.status_code == 200, took.text
    return took.json()  # type: ignore[no-any-return]


def _listed(server: Serve) -> set[str]:
    return {m["mission_id"] for m in server.http.get("/api/v1/missions").json()["items"]}


def _views(server: Serve, mission_id: str) -> dict[str, Any]:
    return {p: server.http.get(f"/api/v1/missions/{mission_id}{p}").json() for p in ("/pmf", "/guidance", "/vehicles")}


def test_a_headset_on_b_follows_a_mission_of_a_then_b_takes_it_over(pg_cluster: PgCluster) -> None:  # noqa: F811
    url = pg_cluster.create_database("post")
    a = Serve(url, "--server-id", "team-a", "--lease-s", LEASE_S)
    b = Serve(url, "--server-id", "team-b", "--lease-s", LEASE_S)
    stack = contextlib.ExitStack()
    try:
        assert a.http.post("/api/v1/missions", json={"mission_id": "red", "simulation": {"seed": 21}}).status_code == 201
        assert b.http.post("/api/v1/missions", json={"mission_id": "blue"}).status_code == 201
        # every server lists every mission (each learns of the other's by its commit's hint)
        wait_until(lambda: _listed(a) == _listed(b) == {"red", "blue"}, "both missions on both servers", timeout_s=60)
        lease = b.http.get("/api/v1/missions/red/lease").json()
        assert lease["owner"] == "team-a" and lease["read_only"] and not lease["here"] and lease["server_id"] == "team-b"
        assert a.http.get("/api/v1/missions/red/lease").json()["here"]
        shared = b.http.get("/api/v1/health").json()["adapters"]["shared_store"]
        assert shared["server_id"] == "team-b" and shared["owned"] == 1 and shared["followed"] == 1
        assert shared["listening"] and shared["hints"] >= 1

        on_a, on_b = _headset(stack, a, "red"), _headset(stack, b, "red")
        acked: list[int] = []
        guidance_b: list[dict[str, Any]] = []
        for action in ["E", "S", "E", "act", "S"]:
            r = a.http.post("/api/v1/missions/red/actions", json={"action": action})
            if r.status_code == 422:  # an act on a resolved cell or a wall: try the next action
                continue
            assert r.status_code == 200, r.text
            acked.append(r.json()["last_seq"])
            seen_a, seen_b = _next_guidance(on_a), _next_guidance(on_b)
            assert seen_b["data"] == seen_a["data"]  # the headset on B gets each guidance A's headset gets
            guidance_b.append(seen_b)
        assert len(acked) >= 3
        assert [g["seq"] for g in guidance_b] == sorted({g["seq"] for g in guidance_b})  # strictly increasing
        wait_until(lambda: b.http.get("/api/v1/missions/red").json()["last_event_seq"] == acked[-1],
                   "B to fold A's last action")
        assert _views(b, "red") == _views(a, "red")  # B reads A's mission as A serves it

        refused = b.http.post("/api/v1/missions/red/actions", json={"action": "N"})
        assert refused.status_code == 409 and "owned by server 'team-a'" in refused.json()["detail"]
        assert "read-only" in refused.json()["detail"]
        early = b.http.post("/api/v1/missions/red/takeover")  # A is alive and renews its lease
        assert early.status_code == 409 and "lease runs" in early.json()["detail"]
        log_before = a.http.get("/api/v1/missions/red/events?limit=1000").json()["items"]
        views_before = _views(a, "red")
        views_mission = a.http.get("/api/v1/missions/red").json()
    except BaseException:
        stack.close()
        a.stop()
        b.stop()
        raise
    try:
        took = _kill_and_take_over(a, b, "red")
        assert took["previous_owner"] == "team-a" and took["here"] and not took["read_only"]
        assert _views(b, "red") == views_before
        log_after = b.http.get("/api/v1/missions/red/events?limit=1000").json()["items"]
        assert log_after[:len(log_before)] == log_before and max(acked) <= log_after[-1]["seq"]  # nothing lost

        r = b.http.post("/api/v1/missions/red/actions", json={"action": "N"})  # the mission goes on, on B
        assert r.status_code == 200, r.text
        assert r.json()["first_seq"] == log_after[-1]["seq"] + 1  # gap-free across the owners
        assert r.json()["mission"]["actions"] == views_mission["actions"] + 1
        after = _next_guidance(on_b)  # the same headset, still connected, gets B's own guidance now
        assert after["seq"] > guidance_b[-1]["seq"]
    finally:
        stack.close()
        b.stop()


def test_force_takes_a_live_mission_and_its_old_owner_follows_it_read_only(pg_cluster: PgCluster) -> None:  # noqa: F811
    url = pg_cluster.create_database("force")
    a = Serve(url, "--server-id", "team-a", "--lease-s", LEASE_S)
    b = Serve(url, "--server-id", "team-b", "--lease-s", LEASE_S)
    try:
        assert a.http.post("/api/v1/missions", json={"mission_id": "green", "simulation": {"seed": 5}}).status_code == 201
        wait_until(lambda: b.http.get("/api/v1/missions/green").status_code == 200, "B to list A's mission",
                   timeout_s=60)
        viewer = b.http.post("/api/v1/missions/green/takeover?force=true", headers={"Authorization": f"Bearer {VIEWER}"})
        assert viewer.status_code == 403  # taking a mission over is the operator's
        took = b.http.post("/api/v1/missions/green/takeover?force=true")
        assert took.status_code == 200 and took.json()["previous_owner"] == "team-a"
        # A's heartbeat finds its lease gone: A serves the mission read-only from then on, and its writes are refused
        wait_until(lambda: a.http.get("/api/v1/missions/green/lease").json()["read_only"], "A to follow the mission",
                   timeout_s=60)
        refused = a.http.post("/api/v1/missions/green/actions", json={"action": "E"})
        assert refused.status_code == 409 and "owned by server 'team-b'" in refused.json()["detail"]
        r = b.http.post("/api/v1/missions/green/actions", json={"action": "E"})
        assert r.status_code == 200, r.text
        last = r.json()["last_seq"]
        wait_until(lambda: a.http.get("/api/v1/missions/green").json()["last_event_seq"] == last,
                   "A to fold B's action")
        assert _views(a, "green") == _views(b, "green")
    finally:
        a.stop()
        b.stop()


def test_leases_are_for_a_shared_postgresql_store(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(tmp_path / "x.db"),
                           "--server-id", "a"], cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2 and "--server-id and --lease-s are for a shared PostgreSQL store" in proc.stderr
    one = Serve(tmp_path / "field.db")  # a SQLite server owns every mission: no leases, no takeover
    try:
        assert one.http.post("/api/v1/missions", json={"mission_id": "solo"}).status_code == 201
        r = one.http.post("/api/v1/missions/solo/takeover")
        assert r.status_code == 404 and "only on a shared PostgreSQL store" in r.json()["detail"]
    finally:
        one.stop()


def test_a_live_mission_taken_over_flies_on_from_the_new_owner(pg_cluster: PgCluster,  # noqa: F811
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MARS_LIVE_SPEEDUP", "5")  # the simulated drones fly a cell in about 0.4 s
    url = pg_cluster.create_database("live")
    a = Serve(url, "--server-id", "team-a", "--lease-s", LEASE_S)
    b = Serve(url, "--server-id", "team-b", "--lease-s", LEASE_S)
    try:
        body = {"mission_id": "live", "pacing": "live", "simulation": {"seed": 2}}
        assert a.http.post("/api/v1/missions", json=body).status_code == 201

        def seq_on_b() -> int:
            r = b.http.get("/api/v1/missions/live")
            return int(r.json()["last_event_seq"]) if r.status_code == 200 else 0

        wait_until(lambda: seq_on_b() > 10, "B to follow A's drones", timeout_s=60)
    except BaseException:
        a.stop()
        b.stop()
        raise
    try:
        at = _kill_and_take_over(a, b, "live")["last_event_seq"]
        wait_until(lambda: seq_on_b() > at + 4, "B's own drones to fly on", timeout_s=60)  # nobody else writes
        kinds = {e["event"]["type"] for e in b.http.get(f"/api/v1/missions/live/events?since={at}").json()["items"]}
        assert "DroneMoved" in kinds and "Reading" in kinds
    finally:
        b.stop()


def _stderr_until(server: Serve, text: str, timeout_s: float = 60) -> str:
    """The first line of ``server``'s stderr holding ``text``, waiting for it up to ``timeout_s`` (an
    AssertionError with all it printed after the bound)."""
    line = server.line_with(text, timeout_s=timeout_s, start=0)
    if line is None:
        raise AssertionError(f"{text!r} never appeared in:\n{''.join(server.lines)}")
    return line


def test_a_server_restarted_under_another_id_serves_its_old_missions_read_only_and_says_so(
        pg_cluster: PgCluster) -> None:  # noqa: F811
    url = pg_cluster.create_database("orphan")
    first = Serve(url, "--server-id", "first", "--lease-s", "0.5")
    try:
        assert first.http.post("/api/v1/missions", json={"mission_id": "old"}).status_code == 201
    finally:
        first.kill9()
    with PgStore(url, writer=False) as reader:
        wait_until(lambda: reader.lease("old").expired, "the first server's lease to run out")  # type: ignore[union-attr]
    second = Serve(url, "--server-id", "second")
    try:
        line = _stderr_until(second, "mission old is owned by server 'first', whose lease ran out")
        assert "--server-id first" in line
        assert second.http.post("/api/v1/missions/old/end", json={"reason": "x"}).status_code == 409
        assert second.http.post("/api/v1/missions/old/takeover").status_code == 200
        assert second.http.post("/api/v1/missions/old/end", json={"reason": "done"}).status_code == 200
    finally:
        second.stop()


def test_a_killed_mid_stream_of_detections_b_takes_over_every_acknowledged_one(pg_cluster: PgCluster) -> None:  # noqa: F811
    import threading

    import numpy as np

    from mission import replay

    url = pg_cluster.create_database("inflight")
    a = Serve(url, "--server-id", "team-a", "--lease-s", LEASE_S)
    b = Serve(url, "--server-id", "team-b", "--lease-s", LEASE_S)
    acked: list[int] = []
    stop = threading.Event()

    worker = threading.Thread(target=hammer_detections, args=(a.url, "field", acked, stop))
    try:
        assert a.http.post("/api/v1/missions", json={"mission_id": "field"}).status_code == 201
        worker.start()
        wait_until(lambda: len(acked) >= 5, "five acknowledged detections")
        wait_until(lambda: b.http.get("/api/v1/missions/field").status_code == 200, "B to follow A's mission")
    except BaseException:
        stop.set()
        a.stop()
        b.stop()
        raise
    try:
        _kill_and_take_over(a, b, "field")  # A dies between detections, with some in flight
        stop.set()
        worker.join(timeout=10)
        log = b.http.get("/api/v1/missions/field/events?limit=1000").json()
        assert max(acked) <= log["last_seq"]  # every detection A acknowledged is in B's mission
        with PgStore(url, writer=False) as reader:
            expected = replay(reader.load("field")).pmf()
        assert np.array_equal(np.array(b.http.get("/api/v1/missions/field/pmf").json()["p"]), expected)
        r = b.http.post("/api/v1/missions/field/detections", json={"row": 0, "col": 0, "present": True})
        assert r.status_code == 200 and r.json()["last_seq"] > log["last_seq"]
    finally:
        stop.set()
        b.stop()
