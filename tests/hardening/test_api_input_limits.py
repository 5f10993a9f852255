"""Hostile and sloppy input, issue 11 item 7: never a 500, small 422s that name the real problem first, strict
detections, half-sent requests cut off, and a perfect sensor's contradiction flagged instead of hidden."""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.api.conftest import LiveServer
from tests.hardening.conftest import OP, hardening_settings

pytestmark = pytest.mark.anyio
GRID = {"rows": 5, "cols": 9, "cell_size_m": 4.0, "origin_lat_deg": 47.397742, "origin_lon_deg": 8.545594}
WRITES = ["/api/v1/missions", "/api/v1/missions/m1/detections", "/api/v1/missions/m1/actions",
          "/api/v1/missions/m1/end", "/api/v1/missions/m1/commands"]


def _raw(body: str) -> dict[str, object]:
    return {"headers": {**OP, "content-type": "application/json"}, "content": body.encode("utf-8", "surrogatepass")}


@pytest.mark.parametrize("path", WRITES)
@pytest.mark.parametrize("body", ["[" * 900 + "]" * 900, '{"a":' * 900 + "1" + "}" * 900],
                         ids=["list-900", "object-900"])
async def test_json_nested_900_deep_is_a_small_422(client: httpx.AsyncClient, path: str, body: str) -> None:
    r = await client.post(path, **_raw(body))  # type: ignore[arg-type]
    assert r.status_code == 422, r.text[:300]
    assert len(r.content) < 4096


@pytest.mark.parametrize(("path", "body", "field"), [
    ("/api/v1/missions", '{"mission_id": "\\ud800", "simulation": {"seed": 5}}', "mission_id"),
    ("/api/v1/missions", '{"mission_id": "ok2", "name": "a\\udfffb", "simulation": {"seed": 5}}', "name"),
    ("/api/v1/missions/m1/end", '{"reason": "\\ud800"}', "reason"),
])
async def test_lone_surrogates_are_422_naming_the_field(client: httpx.AsyncClient, path: str, body: str,
                                                        field: str) -> None:
    r = await client.post(path, **_raw(body))  # type: ignore[arg-type]
    assert r.status_code == 422, r.text[:300]
    first = r.json()["detail"][0]
    assert first["loc"][-1] == field
    r.content.decode("utf-8")  # valid UTF-8 all the way


async def test_a_batch_one_over_the_limit_says_so_first_in_a_small_body(client: httpx.AsyncClient) -> None:
    items = [{"row": 0, "col": 0, "present": True}] * 10_001
    r = await client.post("/api/v1/missions/m1/detections", headers=OP, json={"detections": items})
    assert r.status_code == 422
    assert "at most 10000 items" in r.json()["detail"][0]["msg"]
    assert len(r.content) < 2048


async def test_a_422_for_a_large_bad_body_stays_small(client: httpx.AsyncClient) -> None:
    items = [{"row": "r" * 50, "col": -1, "present": "maybe", "lat_deg": 1} for _ in range(9_000)]
    body = json.dumps({"detections": items})
    assert len(body) > 900_000
    r = await client.post("/api/v1/missions/m1/detections", **_raw(body))  # type: ignore[arg-type]
    assert r.status_code == 422
    assert len(r.content) < 16_384, len(r.content)
    assert r.json()["detail"][-1]["msg"].startswith("and ")  # says how many more problems it left out


@pytest.mark.parametrize(("item", "field"), [({"row": "1", "col": 1, "present": True}, "row"),
                                             ({"row": 1, "col": 1, "present": "yes"}, "present"),
                                             ({"row": 1, "col": 1.5, "present": True}, "col"),
                                             ({"row": 1, "col": 1, "present": 1}, "present")])
async def test_detections_take_strict_types(client: httpx.AsyncClient, item: dict[str, object], field: str) -> None:
    before = (await client.get("/api/v1/missions/m1", headers=OP)).json()["readings"]
    for body in (item, {"detections": [item]}):
        r = await client.post("/api/v1/missions/m1/detections", headers=OP, json=body)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"][-1] == field
    assert (await client.get("/api/v1/missions/m1", headers=OP)).json()["readings"] == before  # nothing stored


async def test_a_perfect_sensor_contradicted_is_flagged_not_reset(client: httpx.AsyncClient) -> None:
    r = await client.post("/api/v1/missions", headers=OP, json={"mission_id": "perfect", "grid": GRID, "fp_rate": 0,
                                                                "fn_rate": 0, "expected_targets": 2})
    assert r.status_code == 201, r.text
    base = "/api/v1/missions/perfect"
    assert (await client.post(f"{base}/detections", headers=OP, json={"row": 2, "col": 2, "present": True,
                                                                       "system_id": 1})).status_code == 200
    assert (await client.get(f"{base}/pmf", headers=OP)).json()["p"][2][2] == 1.0
    r = await client.post(f"{base}/detections", headers=OP, json={"row": 2, "col": 2, "present": False, "system_id": 1})
    assert r.status_code == 200
    assert (await client.get(f"{base}/pmf", headers=OP)).json()["p"][2][2] == 1.0  # not silently back at the prior
    events = (await client.get(f"{base}/events", headers=OP)).json()["items"]
    readings = [e["event"] for e in events if e["event"]["type"] == "Reading"]
    assert [e["contradicts"] for e in readings] == [False, True]
    explanation = (await client.get(f"{base}/guidance", headers=OP)).json()["explanation"]
    assert "Cell (2, 2): drone 1 read absent, the opposite" in explanation[0]


@pytest.fixture
def impatient(tmp_path: Path) -> Iterator[LiveServer]:
    server = LiveServer(hardening_settings(tmp_path / "mars.db", request_timeout_s=0.5)).start()
    try:
        yield server
    finally:
        server.stop()


@pytest.mark.integration
@pytest.mark.parametrize("anyio_backend", ["asyncio"])
def test_half_sent_requests_get_408_and_are_closed(impatient: LiveServer, anyio_backend: str) -> None:
    body = json.dumps({"action": "N"}).encode()
    partial = [
        b"",  # connects, says nothing
        b"POST /api/v1/missions/m1/actions HTTP/1.1\r\nHost: x\r\n",  # half the headers
        b"POST /api/v1/missions/m1/actions HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n"
        b"content-length: " + str(len(body)).encode() + b"\r\n\r\n" + body[:5],  # half the body
    ]
    socks = []
    for data in partial * 20:
        s = socket.create_connection(("127.0.0.1", impatient.port), timeout=30)
        s.sendall(data)
        socks.append(s)
    try:
        for s in socks:
            got = b""
            while chunk := s.recv(4096):  # bounded by the socket timeout: a server that waits forever fails here
                got += chunk
            assert got.startswith(b"HTTP/1.1 408"), got[:80]
    finally:
        for s in socks:
            s.close()
    # whole requests on a kept-alive connection still work
    with httpx.Client(base_url=impatient.url) as c:
        assert c.get("/api/v1/health").json()["status"] == "ok"
        assert c.get("/api/v1/health").status_code == 200
