"""Hostile input against the REST API: generated requests (schemathesis), bad grids, bad moves, bad bodies.

What a user would notice: the service never answers 5xx to anything a client sends, every answer matches the
OpenAPI it publishes, and every refusal says which field was wrong, while the mission's state stays untouched.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Any

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from schemathesis.core.failures import Failure
from schemathesis.openapi.checks import UndefinedStatusCode
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from tests.api.conftest import LiveServer
from tests.hardening.conftest import OP, OPERATOR

GRID = {"rows": 5, "cols": 9, "cell_size_m": 4.0, "origin_lat_deg": 47.397742, "origin_lon_deg": 8.545594}
EXAMPLES_PER_OPERATION = 12  # x 2 modes x 14 operations, each once against a real mission and once not


def _loc(response: httpx.Response) -> list[list[Any]]:
    return [list(d["loc"]) for d in response.json()["detail"]]


# -- schemathesis: generated requests, positive and negative -------------------------------------------------

@dataclass
class _Tally:
    failures: dict[str, list[str]] = dataclasses.field(default_factory=lambda: collections.defaultdict(list))
    statuses: collections.Counter[int] = dataclasses.field(default_factory=collections.Counter)
    undecodable_400: int = 0
    tried: collections.Counter[str] = dataclasses.field(default_factory=collections.Counter)


def _fuzz(op: schemathesis.APIOperation, mode: GenerationMode, base_url: str, tally: _Tally) -> None:
    """Run one operation's generated cases in one mode; record failures of the chosen checks in ``tally``."""
    checks = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]
    strategy = op.as_strategy(mode)
    if "{mission_id}" in op.path:  # half of the cases address a real mission, the rest a random id
        strategy = st.one_of(strategy, op.as_strategy(mode, path_parameters={"mission_id": "m1"}))

    @settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=strategy)
    def run(case: schemathesis.Case) -> None:
        response = case.call(base_url=base_url, headers={"Authorization": f"Bearer {OPERATOR}"}, timeout=20)
        tally.statuses[response.status_code] += 1
        tally.tried[f"{op.method.upper()} {op.path} [{mode.value}]"] += 1
        try:
            case.validate_response(response, checks=checks)
        except BaseExceptionGroup as group:
            found: list[BaseException] = list(group.exceptions)
        except Failure as failure:  # one failure comes alone
            found = [failure]
        else:
            return
        for failure in found:
            if isinstance(failure, UndefinedStatusCode) and response.status_code == 400 and not _is_json_text(case.body):
                tally.undecodable_400 += 1  # FastAPI's "error parsing the body": see docs/hardening.md
                continue
            key = f"{op.method.upper()} {op.path} [{mode.value}] {type(failure).__name__}"
            tally.failures[key].append(f"{response.status_code}: {str(failure)[:300]} body={case.body!r:.200}")

    run()


@pytest.mark.integration
@pytest.mark.timeout(1200)  # a hang bound: a few hundred generated requests, minutes when the cores are shared
def test_generated_requests_get_no_5xx_and_match_the_openapi(live: LiveServer) -> None:
    """Every operation, schema-valid and schema-invalid data, against a real uvicorn: no 5xx, documented status
    codes and content types, bodies that validate against the response schemas."""
    with live.http(OPERATOR) as h:
        for mid in ("m1", "m2"):
            assert h.post("/api/v1/missions", json={"mission_id": mid, "simulation": {"seed": 11}}).status_code == 201
    schema = schemathesis.openapi.from_url(live.url + "/openapi.json")
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 14
    tally = _Tally()
    t0 = time.monotonic()
    runs = []
    for op in operations:
        negatable = bool(len(op.query) or len(op.body))  # a bare path string has no invalid form
        for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE) if negatable else (GenerationMode.POSITIVE,):
            _fuzz(op, mode, live.url, tally)
            runs.append(f"{op.method.upper()} {op.path} [{mode.value}]")
    elapsed = time.monotonic() - t0
    statuses = tally.statuses
    print(f"\nschemathesis: {sum(statuses.values())} requests in {elapsed:.1f} s, statuses {dict(sorted(statuses.items()))}, "
          f"{tally.undecodable_400} undecodable bodies answered 400")
    assert not tally.failures, json.dumps({k: v[:2] for k, v in tally.failures.items()}, indent=1)
    assert statuses[500] == 0 and sum(statuses.values()) > 100
    assert [run for run in runs if not tally.tried[run]] == []  # every operation in every mode was called


def _is_json_text(body: object) -> bool:
    if not isinstance(body, bytes | str):
        return True  # serialised by schemathesis as JSON
    try:
        json.loads(body)
    except (ValueError, RecursionError):
        return False
    return True


# -- grid specs ------------------------------------------------------------------------------------------------

def _grid(**changes: Any) -> dict[str, Any]:
    return {**GRID, **changes}


NAN, INF = float("nan"), float("inf")
BAD_GRIDS = [
    ("rows zero", _grid(rows=0), "rows"),
    ("cols negative", _grid(cols=-3), "cols"),
    ("rows not an integer", _grid(rows=2.5), "rows"),
    ("cell size zero", _grid(cell_size_m=0), "cell_size_m"),
    ("cell size negative", _grid(cell_size_m=-4), "cell_size_m"),
    ("cell size NaN", _grid(cell_size_m=NAN), "cell_size_m"),
    ("cell size infinite", _grid(cell_size_m=INF), "cell_size_m"),
    ("cell size below 1 cm", _grid(cell_size_m=1e-9), "cell_size_m"),
    ("origin latitude NaN", _grid(origin_lat_deg=NAN), "origin_lat_deg"),
    ("origin latitude beyond the pole", _grid(origin_lat_deg=91), "origin_lat_deg"),
    ("origin longitude -inf", _grid(origin_lon_deg=-INF), "origin_lon_deg"),
    ("heading NaN", _grid(heading_deg=NAN), "heading_deg"),
    ("altitude NaN", _grid(origin_alt_m=NAN), "origin_alt_m"),
    ("huge: 4096 x 4096 cells", _grid(rows=4096, cols=4096, cell_size_m=1.0), "grid"),
    ("huge: 1000 x 1000 cells", _grid(rows=1000, cols=1000, cell_size_m=1.0), "grid"),
    ("huge: 10^6 columns", _grid(cols=1_000_000), "cols"),
    ("huge: 200 km side", _grid(rows=100, cols=100, cell_size_m=9000.0), "cell_size_m"),
]


@pytest.mark.anyio
@pytest.mark.parametrize(("case", "grid", "field"), BAD_GRIDS, ids=[c[0] for c in BAD_GRIDS])
async def test_an_invalid_grid_is_422_naming_the_field(client: httpx.AsyncClient, case: str, grid: dict[str, Any],
                                                       field: str) -> None:
    body = json.dumps({"grid": grid, "expected_targets": 1})  # NaN/Infinity as Python's json writes them
    r = await client.post("/api/v1/missions", headers={**OP, "content-type": "application/json"}, content=body)
    assert r.status_code == 422, r.text
    assert any(loc[-1] == field or field in str(loc[-1]) for loc in _loc(r)), (case, r.text)
    listed = (await client.get("/api/v1/missions", headers=OP)).json()["items"]
    assert [m["mission_id"] for m in listed] == ["m1"]  # nothing was created


@pytest.mark.anyio
@pytest.mark.parametrize(("body", "field"), [
    ({"simulation": {"scenario": {"grid": GRID, "targets": [1]}}}, "simulation.scenario"),
    ({"simulation": {"scenario": {"grid": GRID, "fp_rate": "high"}}}, "simulation.scenario"),
    ({"simulation": {"scenario": {"grid": GRID, "person_start": 5}}}, "simulation.scenario"),
    ({"simulation": {"scenario": {"grid": _grid(rows=4096, cols=4096, cell_size_m=1.0)}}}, "simulation.scenario"),
    ({"simulation": {"seed": -1}}, "seed"),
    ({"simulation": {"targets": [[99, 99]]}}, "targets"),
    ({"person_start": [-1, 0]}, "person_start"),
    ({"drones": 2, "drone_starts": [[0, 0]]}, "drone_starts"),
    ({"expected_targets": 1e308}, "expected_targets"),
])
async def test_an_invalid_mission_is_422_naming_the_field(client: httpx.AsyncClient, body: dict[str, Any],
                                                          field: str) -> None:
    r = await client.post("/api/v1/missions", headers=OP, json=body)
    assert r.status_code == 422, r.text
    assert any(field in str(loc[-1]) for loc in _loc(r)), r.text


# -- moves, acts and the end --------------------------------------------------------------------------------

@pytest.mark.anyio
async def test_a_move_off_the_grid_is_refused_and_changes_nothing(client: httpx.AsyncClient) -> None:
    before = (await client.get("/api/v1/missions/m1", headers=OP)).json()
    assert (before["person"]["row"], before["person"]["col"]) == (0, 0)  # the north-west corner
    for action in ("N", "W"):
        r = await client.post("/api/v1/missions/m1/actions", headers=OP, json={"action": action})
        assert r.status_code == 422, r.text
        assert _loc(r) == [["body", "action"]] and "leave the 5x9 grid" in r.json()["detail"][0]["msg"]
    after = (await client.get("/api/v1/missions/m1", headers=OP)).json()
    assert after["last_event_seq"] == before["last_event_seq"] and after["person"] == before["person"]
    assert (await client.post("/api/v1/missions/m1/actions", headers=OP, json={"action": "S"})).status_code == 200


@pytest.mark.anyio
async def test_detections_off_the_grid_are_refused_whole(client: httpx.AsyncClient) -> None:
    seq = (await client.get("/api/v1/missions/m1", headers=OP)).json()["last_event_seq"]
    for body, field in (({"row": 5, "col": 0, "present": True}, "row"),
                        ({"lat_deg": 0.0, "lon_deg": 0.0, "present": True}, "lat_deg"),
                        ({"detections": [{"row": 0, "col": 0, "present": True}, {"row": 0, "col": 9, "present": True}]},
                         "detections[1].row")):
        r = await client.post("/api/v1/missions/m1/detections", headers=OP, json=body)
        assert r.status_code == 422 and _loc(r)[0][-1] == field, r.text
    assert (await client.get("/api/v1/missions/m1", headers=OP)).json()["last_event_seq"] == seq  # batch: none stored


@pytest.mark.anyio
async def test_after_the_end_every_input_is_409_and_reads_still_work(client: httpx.AsyncClient) -> None:
    r = await client.post("/api/v1/missions/m1/end", headers=OP, json={"reason": "operator"})
    assert r.status_code == 200 and r.json()["status"] == "ended"
    seq = r.json()["last_event_seq"]
    for path, body in (("actions", {"action": "S"}), ("actions", {"action": "act"}),
                       ("detections", {"row": 1, "col": 1, "present": True}),
                       ("detections", {"detections": [{"row": 1, "col": 1, "present": False}]}),
                       ("end", {"reason": "again"})):
        r = await client.post(f"/api/v1/missions/m1/{path}", headers=OP, json=body)
        assert r.status_code == 409, (path, r.text)
        assert "has ended" in r.json()["detail"]
    for path in ("", "/pmf", "/guidance", "/events", "/metrics", "/vehicles"):
        assert (await client.get(f"/api/v1/missions/m1{path}", headers=OP)).status_code == 200, path
    assert (await client.get("/api/v1/missions/m1", headers=OP)).json()["last_event_seq"] == seq


@pytest.mark.anyio
async def test_an_unknown_mission_is_404_everywhere(client: httpx.AsyncClient) -> None:
    gets = ["", "/pmf", "/pmf?format=png", "/pmf?format=geojson", "/guidance", "/events", "/metrics", "/vehicles"]
    posts = [("/actions", {"action": "E"}), ("/detections", {"row": 0, "col": 0, "present": True}),
             ("/end", {"reason": "x"}), ("/commands", {"command": "pause"})]
    for mid in ("nope", "m1x", "M1", "%2e%2e", "a" * 64):
        for path in gets:
            r = await client.get(f"/api/v1/missions/{mid}{path}", headers=OP)
            assert r.status_code == 404 and "no mission" in r.json()["detail"], (mid, path, r.text)
        for path, body in posts:
            r = await client.post(f"/api/v1/missions/{mid}{path}", headers=OP, json=body)
            assert r.status_code == 404, (mid, path, r.text)


# -- malformed and oversized bodies ------------------------------------------------------------------------------

MALFORMED = [
    ("truncated JSON", b'{"action": ', 422),
    ("a JSON array", b"[1, 2]", 422),
    ("JSON null", b"null", 422),
    ("empty", b"", 422),
    ("a string where an enum goes", b'{"action": 7}', 422),
    ("an unknown field", b'{"action": "E", "teleport": true}', 422),
    ("NaN outcome", b'{"action": "act", "outcome": NaN}', 422),
    ("not UTF-8", b"\xff\xfe{\x00", 400),
    ("nested 100000 deep", b"[" * 100_000 + b"]" * 100_000, 400),
]
# FastAPI answers 400 "There was an error parsing the body" when the bytes are not JSON text at all (not UTF-8,
# nested beyond the parser's recursion limit) and 422 when they are JSON that does not fit: both say why.


@pytest.mark.anyio
@pytest.mark.parametrize(("case", "body", "status"), MALFORMED, ids=[m[0] for m in MALFORMED])
async def test_a_malformed_body_is_refused_with_a_reason(client: httpx.AsyncClient, case: str, body: bytes,
                                                         status: int) -> None:
    seq = (await client.get("/api/v1/missions/m1", headers=OP)).json()["last_event_seq"]
    for path in ("actions", "detections"):
        r = await client.post(f"/api/v1/missions/m1/{path}", headers={**OP, "content-type": "application/json"},
                              content=body)
        assert r.status_code == status or (status == 400 and r.status_code == 422), (case, path, r.text)
        assert r.json()["detail"]
    assert (await client.get("/api/v1/missions/m1", headers=OP)).json()["last_event_seq"] == seq


@pytest.mark.anyio
async def test_an_oversized_body_is_413_however_it_arrives(client: httpx.AsyncClient) -> None:
    limit = 1 << 20
    read = (await client.get("/api/v1/missions/m1", headers=OP)).json()["readings"]  # the first drone turn's
    big = b'{"detections": [' + b",".join([b'{"row":0,"col":0,"present":true}'] * 40_000) + b"]}"
    assert len(big) > limit

    async def chunks() -> AsyncIterator[bytes]:  # no Content-Length: counted while it streams
        for i in range(0, len(big), 64 * 1024):
            yield big[i:i + 64 * 1024]

    headers = {**OP, "content-type": "application/json"}
    for kwargs in ({"content": big}, {"content": chunks()}):
        r = await client.post("/api/v1/missions/m1/detections", headers=headers, **kwargs)  # type: ignore[arg-type]
        assert r.status_code == 413 and f"{limit} bytes" in r.json()["detail"], r.text
    r = await client.post("/api/v1/missions/m1/actions", headers={**headers, "content-length": str(10 * limit)},
                          content=b'{"action": "S"}')  # a declared length over the limit is refused unread
    assert r.status_code == 413
    # a list beyond the schema's 10000 items but under the byte limit is a 422, not a slow accept
    many = {"detections": [{"row": 0, "col": 0, "present": True}] * 10_001}
    r = await client.post("/api/v1/missions/m1/detections", headers=OP, json=many)
    assert r.status_code == 422
    assert (await client.get("/api/v1/missions/m1", headers=OP)).json()["readings"] == read


@pytest.mark.anyio
async def test_pathological_query_values_are_422_not_500(client: httpx.AsyncClient) -> None:
    for query in ("since=-1", f"since={2**64}", "since=1e9", "limit=0", "limit=100000", "since=NaN"):
        r = await client.get(f"/api/v1/missions/m1/events?{query}", headers=OP)
        assert r.status_code == 422, (query, r.text)
    assert (await client.get(f"/api/v1/missions/m1/events?since={2**63 - 1}", headers=OP)).json()["items"] == []
    for query in ("format=svg", "format=png&cell_px=0", "format=png&cell_px=100000", "format=png&legend=maybe"):
        assert (await client.get(f"/api/v1/missions/m1/pmf?{query}", headers=OP)).status_code == 422, query
    assert math.isfinite((await client.get("/api/v1/missions/m1/pmf", headers=OP)).json()["max_p"])
