"""kill -9 a ``mars serve`` mid-mission, start it again on the same store: same PMF, same guidance, nothing lost."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import ClassVar

import httpx
import pytest
from websockets.sync.client import connect

from bench._pgcluster import PgCluster
from tests.api.conftest import OPERATOR, VIEWER
from tests.pg import pg_cluster  # noqa: F401 -- the fixture
from tests.waiting import wait_until

# hang bounds: each test starts one or two `mars serve` children, which a starved machine starts slowly
pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]
ROOT = Path(__file__).resolve().parents[2]
START_BOUND_S = 120.0


@pytest.fixture(autouse=True)
def reap_servers() -> Iterator[None]:
    """Kill every ``mars serve`` child a test started and did not stop (a failed assertion, a start that timed
    out), so a failure does not leave a server running beside the tests after it."""
    yield
    while Serve.started:
        proc = Serve.started.pop()
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


class Serve:
    """``mars serve --port 0 --db DB [OPTIONS]`` as a child process, up once it answers; ``http`` is an operator
    client. On PostgreSQL it is server ``crash-test`` unless ``options`` name one: a restart is the same server,
    so it owns its missions again at once. Its stderr is drained from the start by a thread into ``lines`` (a
    full pipe would block the server; :meth:`line_with` waits for one)."""

    #: every child started and not yet reaped: :func:`reap_servers` kills what a failed test left running
    started: ClassVar[list[subprocess.Popen[str]]] = []

    def __init__(self, db: Path | str, *options: str) -> None:
        env = {**os.environ, "MARS_OPERATOR_TOKEN": OPERATOR, "MARS_VIEWER_TOKEN": VIEWER}
        if isinstance(db, str) and "--server-id" not in options:
            options = ("--server-id", "crash-test", *options)
        self.proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(db), *options],
                                     cwd=ROOT, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        Serve.started.append(self.proc)
        self.lines: list[str] = []
        self._more = threading.Condition()
        self._drain = threading.Thread(target=self._read_stderr, name="serve-stderr", daemon=True)
        self._drain.start()
        # hang bounds: a child on a starved machine takes tens of seconds to import numpy, FastAPI and the rest
        deadline = time.monotonic() + START_BOUND_S
        line = self.line_with("listening on ", timeout_s=START_BOUND_S, start=0)
        m = re.search(r"listening on (http://\S+)", line or "")
        self.url = m.group(1) if m else ""
        assert self.url, "".join(self.lines)
        self.http = httpx.Client(base_url=self.url, headers={"Authorization": f"Bearer {OPERATOR}"}, timeout=20)
        while True:  # uvicorn accepts once the lifespan (store replay) finished
            try:
                if self.http.get("/api/v1/health").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, "server did not come up"
            time.sleep(0.05)
        # printed before uvicorn ran, so drained by now
        assert self.line_with("viewer http", timeout_s=10, start=0), "".join(self.lines)
        assert "operator token" not in "".join(self.lines)  # tokens given: none printed

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:  # until the process is gone (EOF)
            with self._more:
                self.lines.append(line)
                self._more.notify_all()
        with self._more:
            self.lines.append("")  # EOF
            self._more.notify_all()

    def line_with(self, text: str, *, timeout_s: float = 60, start: int | None = None) -> str | None:
        """The first stderr line from ``start`` (default: the next one printed) holding ``text``, waiting up to
        ``timeout_s``; ``None`` if none came before the bound or the process ended."""
        deadline = time.monotonic() + timeout_s
        with self._more:
            i = len(self.lines) if start is None else start
            while True:
                while i < len(self.lines):
                    if self.lines[i] == "":
                        return None
                    if text in self.lines[i]:
                        return self.lines[i]
                    i += 1
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self._more.wait(remaining):
                    return None

    def _close_stderr(self) -> None:
        self._drain.join(timeout=10)  # the process is gone: the thread reads to EOF and ends
        if self.proc.stderr is not None and not self._drain.is_alive():
            self.proc.stderr.close()

    def kill9(self) -> None:
        self.http.close()
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)
        self._close_stderr()

    def stop(self) -> None:
        self.http.close()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._close_stderr()


def hammer_detections(url: str, mission_id: str, acked: list[int], stop: threading.Event) -> None:
    """Post detections to ``mission_id`` one after another until ``stop`` or the server is gone; ``acked`` gets the
    ``last_seq`` of each acknowledged one."""
    with httpx.Client(base_url=url, headers={"Authorization": f"Bearer {OPERATOR}"}, timeout=5) as h:
        i = 0
        while not stop.is_set():
            try:
                r = h.post(f"/api/v1/missions/{mission_id}/detections",
                           json={"row": i % 5, "col": (i * 2) % 9, "present": i % 3 == 0})
            except httpx.TransportError:
                return
            if r.status_code == 200:
                acked.append(r.json()["last_seq"])
            i += 1


@pytest.fixture(params=["sqlite", "postgresql"])
def db(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Path | str]:
    """The same crash tests on both stores: a SQLite file, and a fresh database on a real PostgreSQL server."""
    if request.param == "sqlite":
        yield tmp_path / "field.db"
    else:
        cluster: PgCluster = request.getfixturevalue("pg_cluster")
        yield cluster.create_database("crash")


def test_kill_9_mid_mission_then_resume(db: Path | str) -> None:
    first = Serve(db)
    try:
        r = first.http.post("/api/v1/missions", json={"mission_id": "crash", "simulation": {"seed": 21}})
        assert r.status_code == 201
        acked = []
        for action in ["E", "S", "E", "act", "S"]:
            r = first.http.post("/api/v1/missions/crash/actions", json={"action": action})
            if r.status_code == 422:  # an act on a resolved cell or a wall: try the next action
                continue
            assert r.status_code == 200, r.text
            acked.append(r.json()["last_seq"])
        r = first.http.post("/api/v1/missions/crash/detections", json={"row": 3, "col": 3, "present": True})
        acked.append(r.json()["last_seq"])
        before = {p: first.http.get(f"/api/v1/missions/crash{p}").json() for p in ("/pmf", "/guidance", "/vehicles", "")}
        log_before = first.http.get("/api/v1/missions/crash/events?limit=1000").json()["items"]
        with connect(f"{first.url.replace('http', 'ws')}/api/v1/missions/crash/stream?token={VIEWER}") as ws:
            last_seq = json.loads(ws.recv(timeout=10))["seq"]
    finally:
        first.kill9()

    second = Serve(db)
    try:
        after = {p: second.http.get(f"/api/v1/missions/crash{p}").json() for p in ("/pmf", "/guidance", "/vehicles", "")}
        assert after["/pmf"] == before["/pmf"]  # the same PMF, bit for bit
        assert after["/guidance"] == before["/guidance"]  # the same recommendation and explanation
        assert after["/vehicles"] == before["/vehicles"]
        assert after[""] == before[""]
        log_after = second.http.get("/api/v1/missions/crash/events?limit=1000").json()["items"]
        assert log_after == log_before and max(acked) <= log_after[-1]["seq"]  # no acknowledged event lost
        with connect(f"{second.url.replace('http', 'ws')}/api/v1/missions/crash/stream?token={VIEWER}&since={last_seq}") as ws:
            msg = json.loads(ws.recv(timeout=10))
            assert msg["type"] == "snapshot" or msg["seq"] > last_seq
            r = second.http.post("/api/v1/missions/crash/actions", json={"action": "N"})
            assert r.status_code == 200
            while msg.get("type") != "mission":
                msg = json.loads(ws.recv(timeout=10))
            assert msg["seq"] > last_seq  # numbering goes on increasing across the restart
    finally:
        second.stop()


def test_kill_9_while_requests_are_in_flight(db: Path | str) -> None:
    import numpy as np

    from mission import open_store, replay

    first = Serve(db)
    acked: list[int] = []
    stop = threading.Event()

    try:
        assert first.http.post("/api/v1/missions", json={"mission_id": "inflight"}).status_code == 201
        worker = threading.Thread(target=hammer_detections, args=(first.url, "inflight", acked, stop))
        worker.start()
        wait_until(lambda: len(acked) >= 5, "five acknowledged detections")  # then kill it mid-stream
    finally:
        first.kill9()
        stop.set()
    worker.join(timeout=10)
    assert len(acked) > 3
    second = Serve(db)
    try:
        log = second.http.get("/api/v1/missions/inflight/events?limit=1000").json()
        assert max(acked) <= log["last_seq"]  # every acknowledged detection is in the store
        pmf = np.array(second.http.get("/api/v1/missions/inflight/pmf").json()["p"])
        store = open_store(str(db), writer=False)
        try:
            expected = replay(store.load("inflight")).pmf()
        finally:
            store.close()
        assert np.array_equal(pmf, expected)  # the rebuilt state is the replay of what was stored
        g = second.http.get("/api/v1/missions/inflight/guidance").json()
        assert g["path"]  # and it plans on
        assert second.http.post("/api/v1/missions/inflight/actions",
                                json={"action": "act", "outcome": "empty"}).status_code == 200
    finally:
        second.stop()
