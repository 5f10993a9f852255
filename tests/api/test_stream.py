"""WebSocket protocol against a real uvicorn server on an ephemeral port."""

from __future__ import annotations

import contextlib
import json
import socket
import time
from pathlib import Path
from typing import Any

import pytest
from websockets.client import ClientProtocol
from websockets.exceptions import ConnectionClosed
from websockets.frames import Frame, Opcode
from websockets.sync.client import ClientConnection, connect
from websockets.uri import parse_uri

from tests.api.conftest import OPERATOR, LiveServer, make_settings

pytestmark = pytest.mark.integration


def recv(ws: ClientConnection, timeout: float = 30.0) -> dict[str, Any]:
    return json.loads(ws.recv(timeout=timeout))  # type: ignore[no-any-return]


def recv_until(ws: ClientConnection, type_: str, timeout: float = 30.0) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    seen = []
    deadline = time.monotonic() + timeout
    while True:
        msg = recv(ws, max(0.01, deadline - time.monotonic()))
        seen.append(msg)
        if msg["type"] == type_:
            return msg, seen


def numbered(msgs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [m for m in msgs if "seq" in m]


def new_mission(live: LiveServer, **body: Any) -> str:
    body.setdefault("simulation", {"targets": [[2, 2], [4, 0]]})
    with live.http() as h:
        r = h.post("/api/v1/missions", json=body)
        assert r.status_code == 201, r.text
        return str(r.json()["mission_id"])


def post_action(live: LiveServer, mid: str, action: str) -> dict[str, Any]:
    with live.http() as h:
        r = h.post(f"/api/v1/missions/{mid}/actions", json={"action": action})
        assert r.status_code == 200, r.text
        return r.json()  # type: ignore[no-any-return]


def test_snapshot_first_then_numbered_updates(live: LiveServer) -> None:
    mid = new_mission(live)
    with connect(live.ws_url(mid)) as ws:
        snap = recv(ws)
        assert snap["type"] == "snapshot" and snap["data"]["reason"] == "connect"
        data = snap["data"]
        assert data["condition"] == "combined" and "pmf" in data and "guidance" in data
        assert data["mission"]["person"]["row"] == 0 and len(data["drones"]) == 1
        assert len(data["pmf"]["p"]) == 5 and data["colormap"]["scale"] == "log10"
        post_action(live, mid, "E")
        post_action(live, mid, "S")
        _, first = recv_until(ws, "mission")
        _, second = recv_until(ws, "mission")
        msgs = first + second
        seqs = [m["seq"] for m in numbered(msgs)]  # a keep-alive ping carries no seq
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs) and seqs[0] > snap["seq"]
        assert {m["type"] for m in msgs} >= {"vehicle", "pmf", "guidance", "mission"}
        assert second[-1]["data"]["person"] == {**second[-1]["data"]["person"], "row": 1, "col": 1}
        guidance = [m for m in msgs if m["type"] == "guidance"][-1]["data"]
        with live.http() as h:
            assert h.get(f"/api/v1/missions/{mid}/guidance").json() == guidance


def test_since_resumes_with_exactly_the_missed_messages(live: LiveServer) -> None:
    mid = new_mission(live)
    with connect(live.ws_url(mid)) as watcher, connect(live.ws_url(mid)) as leaver:
        recv(watcher)
        last = recv(leaver)["seq"]
        leaver.close()
        post_action(live, mid, "E")
        post_action(live, mid, "E")
        _, a = recv_until(watcher, "mission")
        _, b = recv_until(watcher, "mission")
        live_msgs = numbered(a + b)
        with connect(live.ws_url(mid, since=last)) as back:
            replay = [recv(back) for _ in live_msgs]
        assert replay == live_msgs  # same numbers, same content, no snapshot
        with connect(live.ws_url(mid, since=live_msgs[-1]["seq"])) as current:
            post_action(live, mid, "S")
            assert recv(current)["type"] != "snapshot"
    for since in (10**9, -5):  # from the future (another server's numbers) or nonsense: a fresh snapshot
        with connect(live.ws_url(mid, since=since)) as ws:
            msg = recv(ws)
            assert msg["type"] == "snapshot" and msg["data"]["reason"] == "resume-gap"


def test_the_condition_filters_what_is_sent(live: LiveServer) -> None:
    mid = new_mission(live)
    with contextlib.ExitStack() as stack:
        conns = {c: stack.enter_context(connect(live.ws_url(mid, token=OPERATOR, condition=c)))
                 for c in ("arrow", "heatmap", "combined")}
        snaps = {c: recv(ws)["data"] for c, ws in conns.items()}
        assert "pmf" not in snaps["arrow"] and "guidance" in snaps["arrow"]
        assert "pmf" in snaps["heatmap"] and "guidance" not in snaps["heatmap"]
        assert "pmf" in snaps["combined"] and "guidance" in snaps["combined"]
        post_action(live, mid, "E")
        got = {c: {m["type"] for m in recv_until(ws, "mission")[1]} for c, ws in conns.items()}
        assert "pmf" not in got["arrow"] and "guidance" in got["arrow"]
        assert "guidance" not in got["heatmap"] and "pmf" in got["heatmap"]
        assert {"pmf", "guidance"} <= got["combined"]


def test_switching_the_mission_condition_resyncs_every_client(live: LiveServer) -> None:
    mid = new_mission(live, condition="arrow")
    with connect(live.ws_url(mid)) as ws:
        assert "pmf" not in recv(ws)["data"]
        with live.http() as h:
            r = h.post(f"/api/v1/missions/{mid}/commands", json={"command": "set_condition", "value": "heatmap"})
            assert r.status_code == 200
        snap, _ = recv_until(ws, "snapshot")
        assert snap["data"]["reason"] == "resync" and snap["data"]["condition"] == "heatmap"
        assert "pmf" in snap["data"] and "guidance" not in snap["data"]


def test_ping_pong_both_ways(live: LiveServer) -> None:
    mid = new_mission(live)
    with connect(live.ws_url(mid)) as ws:
        recv(ws)
        ws.send(json.dumps({"type": "ping", "t_s": 12.5}))
        pong, _ = recv_until(ws, "pong")
        assert pong["data"]["t_s"] == 12.5 and "seq" not in pong
        ping, _ = recv_until(ws, "ping", timeout=5)  # the server pings an idle stream (0.5 s in this fixture)
        assert "seq" not in ping
        ws.send("not json")
        err, _ = recv_until(ws, "error")
        assert "JSON" in err["data"]["detail"]
        ws.send(json.dumps({"type": "resync"}))
        snap, _ = recv_until(ws, "snapshot")
        assert snap["data"]["reason"] == "resync"


def test_refused_streams_close_with_a_reason(live: LiveServer) -> None:
    mid = new_mission(live)
    cases = [(live.ws_url(mid, token="wrong-token-x"), 4401, "invalid access token"),
             (live.ws_url(mid).replace("token=", "tok="), 4401, "missing access token"),
             (live.ws_url("no-such-mission"), 4404, "no mission"),
             (live.ws_url(mid, condition="hologram"), 4400, "condition"),
             (live.ws_url(mid, condition="arrow"), 4403, "only the operator")]
    for url, code, text in cases:
        with connect(url) as ws:
            with pytest.raises(ConnectionClosed) as info:
                ws.recv(timeout=5)
            assert info.value.rcvd is not None
            assert info.value.rcvd.code == code and text in info.value.rcvd.reason
    with connect(live.ws_url(mid, token=OPERATOR)) as ws:  # the operator token may watch too
        assert recv(ws)["type"] == "snapshot"
    with connect(live.ws_url(mid, condition="combined")) as ws:  # naming the mission's own condition is fine
        assert recv(ws)["type"] == "snapshot"


class StalledClient:
    """A WebSocket client on a raw socket with a tiny receive buffer that reads nothing until :meth:`drain`."""

    def __init__(self, url: str) -> None:
        uri = parse_uri(url)
        self.proto = ClientProtocol(uri, max_size=None)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.connect((uri.host, uri.port))
        self.proto.send_request(self.proto.connect())
        self.sock.sendall(b"".join(self.proto.data_to_send()))
        self.sock.settimeout(10)
        while self.proto.handshake_exc is None and self.proto.state.name == "CONNECTING":
            self.proto.receive_data(self.sock.recv(65536))
        assert self.proto.state.name == "OPEN", self.proto.handshake_exc
        self.pending = [e for e in self.proto.events_received() if isinstance(e, Frame)]

    def drain(self, until_seq: int, timeout_s: float = 60.0) -> list[dict[str, Any]]:
        """Read everything until a message numbered from event ``until_seq`` (the stream is current) has come,
        for at most ``timeout_s`` (a busy server may pause for seconds between writes)."""
        deadline = time.monotonic() + timeout_s
        frames = list(self.pending)
        msgs = [json.loads(f.data) for f in frames if f.opcode == Opcode.TEXT]
        while not any(m.get("seq", 0) // 1000 >= until_seq for m in msgs):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self.sock.settimeout(remaining)
            try:
                data = self.sock.recv(1 << 20)
            except TimeoutError:
                break
            if not data:
                break
            self.proto.receive_data(data)
            frames += [e for e in self.proto.events_received() if isinstance(e, Frame)]
            msgs = [json.loads(f.data) for f in frames if f.opcode == Opcode.TEXT]
        return msgs

    def close(self) -> None:
        self.sock.close()


@pytest.mark.timeout(600)  # a hang bound: 30 re-plans of a 100 x 100 grid and the backlog, on a starved machine
def test_a_slow_client_is_resynced_and_never_stalls_the_others(tmp_path: Path) -> None:
    # a 100 x 100 grid makes each pmf message ~0.23 MB; a client that reads nothing fills the socket buffers
    # (at most ~4 MB on Linux), then its 4-message queue, and is marked for a resync, while a reading client
    # gets every message the moment it is sent
    live = LiveServer(make_settings(tmp_path, ws_queue_size=4)).start()
    slow = None
    try:
        grid = {"rows": 100, "cols": 100, "cell_size_m": 2, "origin_lat_deg": 10, "origin_lon_deg": 10}
        # the cheapest planners: this test is about the stream, and 30 re-plans of a 100 x 100 grid by the default
        # planner took over 60 s in a loaded full run
        mid = new_mission(live, grid=grid, simulation=None, expected_targets=20, drones=1, guidance="mars",
                          drone_planner="lawnmower")
        slow = StalledClient(live.ws_url(mid))
        with connect(live.ws_url(mid), max_size=None) as fast:
            recv(fast)
            posts = 30
            with live.http() as h:
                for i in range(posts):
                    r = h.post(f"/api/v1/missions/{mid}/detections", json={"row": i, "col": 3, "present": True})
                    assert r.status_code == 200
                    msg, _ = recv_until(fast, "guidance", timeout=5)  # held before the next post
                    assert msg["seq"] // 1000 == r.json()["last_seq"] + 1  # the plan's marker follows the reading
                last_event = h.get(f"/api/v1/missions/{mid}").json()["last_event_seq"]
        msgs = slow.drain(until_seq=last_event, timeout_s=240)  # a hang bound: megabytes through an 8 KB window
        seqs = [m["seq"] for m in msgs if "seq" in m]
        assert max(seqs) // 1000 == last_event, (max(seqs), last_event, len(msgs))  # it ends up current
        snaps = [m for m in msgs if m["type"] == "snapshot"]
        assert snaps[0]["data"]["reason"] == "connect"
        assert [m["data"]["reason"] for m in snaps[1:]].count("resync") >= 1, [m["type"] for m in msgs]
        assert seqs == sorted(seqs)  # still strictly increasing through the resync
        assert len(msgs) < 5 * posts  # it was not sent the whole backlog
    finally:
        if slow is not None:
            slow.close()
        live.stop()
