"""The stream's numbering across a restart of the service: the snapshot right after it carries the seq the store
says (``SEQ_PER_EVENT`` x the last event's store seq), never a reset to 0, and what follows goes on increasing."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from websockets.sync.client import connect

from api.runtime_views import SEQ_PER_EVENT
from tests.api.conftest import LiveServer, make_settings

pytestmark = pytest.mark.integration
MID = "seqs"


def _first(server: LiveServer) -> dict[str, Any]:
    with connect(server.ws_url(MID)) as ws:
        return json.loads(ws.recv(timeout=10))  # type: ignore[no-any-return]


def test_the_snapshot_after_a_restart_is_numbered_from_the_store(tmp_path: Path) -> None:
    settings = make_settings(tmp_path)
    first = LiveServer(settings).start()
    try:
        with first.http() as h:
            assert h.post("/api/v1/missions", json={"mission_id": MID}).status_code == 201
            fresh = _first(first)  # a new mission numbers from its MissionCreated (store seq 1), not from 0
            assert fresh["type"] == "snapshot" and fresh["seq"] >= SEQ_PER_EVENT
            for action in ("E", "S", "E"):
                assert h.post(f"/api/v1/missions/{MID}/actions", json={"action": action}).status_code == 200
            last_event = h.get(f"/api/v1/missions/{MID}/events", params={"limit": 1}).json()["last_seq"]
        before = _first(first)
    finally:
        first.stop()
    assert before["type"] == "snapshot" and before["seq"] >= last_event * SEQ_PER_EVENT

    second = LiveServer(settings).start()
    try:
        after = _first(second)
        assert after["type"] == "snapshot"
        assert after["seq"] == last_event * SEQ_PER_EVENT  # rebuilt from the store: not 0, not a new count
        with connect(second.ws_url(MID)) as ws, second.http() as h:
            assert json.loads(ws.recv(timeout=10))["type"] == "snapshot"
            assert h.post(f"/api/v1/missions/{MID}/actions", json={"action": "N"}).status_code == 200
            nxt = json.loads(ws.recv(timeout=10))
        assert nxt["seq"] > before["seq"]  # a client that saw the last message before the restart sees a higher one
    finally:
        second.stop()
