"""Access: tokens compared in constant time and never logged, no CORS grant, size limits, the stream's token.

The product is ``mars serve``: the log and WebSocket-limit tests run it as a child process with its own uvicorn
configuration, the others run the same app in-process.
"""

from __future__ import annotations

import ast
import hmac
import inspect
import json
import re
import secrets
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

import api.deps
from tests.hardening.conftest import OP, OPERATOR, VIEW, VIEWER
from tests.hardening.serve import ROOT, ServeProcess

WRONG = ["", "x", OPERATOR[:-1], OPERATOR + "x", VIEWER.upper(), "é" * 12, OPERATOR[1:] + "?", "0" * 4096]


# -- constant-time comparison --------------------------------------------------------------------------------

def test_the_token_check_uses_compare_digest_and_no_plain_comparison() -> None:
    """By the code path: every token comparison in api/deps.py is a ``compare_digest`` call, none is ``==``."""
    assert secrets.compare_digest is hmac.compare_digest  # the C implementation whose time is length-only
    tree = ast.parse(inspect.getsource(api.deps))
    digest_calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                    and n.func.attr == "compare_digest"]
    assert len(digest_calls) >= 2  # operator and viewer
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            names = {n.attr if isinstance(n, ast.Attribute) else getattr(n, "id", "")
                     for side in [node.left, *node.comparators] for n in ast.walk(side)}
            secret_names = {n for n in names if "token" in n.lower()}
            if secret_names:  # only "token is None" is allowed: presence, not content
                assert all(isinstance(op, ast.Is | ast.IsNot) for op in node.ops), ast.unparse(node)
                assert any(isinstance(c, ast.Constant) and c.value is None for c in node.comparators), ast.unparse(node)


@pytest.mark.anyio
async def test_every_request_is_decided_by_compare_digest(client: httpx.AsyncClient,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """By behaviour: a spy around the real ``hmac.compare_digest`` sees every presented token, as bytes, and
    its answer alone decides the role (the spy inverts nothing; it only records)."""
    calls: list[tuple[bytes, bytes]] = []

    def spy(a: bytes, b: bytes) -> bool:
        assert isinstance(a, bytes) and isinstance(b, bytes)  # str would raise on non-ASCII input
        calls.append((a, b))
        return hmac.compare_digest(a, b)

    monkeypatch.setattr(api.deps, "secrets", types.SimpleNamespace(compare_digest=spy))
    assert (await client.get("/api/v1/missions", headers=OP)).status_code == 200
    assert calls == [(OPERATOR.encode(), OPERATOR.encode())]
    calls.clear()
    assert (await client.get("/api/v1/missions", headers=VIEW)).status_code == 200
    assert [a for a, _ in calls] == [VIEWER.encode(), VIEWER.encode()]  # tried as operator, then as viewer
    for wrong in WRONG:
        calls.clear()
        r = await client.get("/api/v1/missions", params={"token": wrong})
        assert r.status_code == 401 and "invalid access token" in r.json()["detail"], wrong
        assert [a for a, _ in calls] == [wrong.encode()] * 2 and {b for _, b in calls} == {OPERATOR.encode(),
                                                                                         VIEWER.encode()}
        assert wrong not in r.text or wrong == ""  # the reply does not echo what was presented


# -- never logged ------------------------------------------------------------------------------------------------

@pytest.mark.integration
def test_mars_serve_never_writes_a_token_to_its_log(tmp_path: Path) -> None:
    """``mars -vv serve`` (debug logging) with tokens in headers, in ``?token=``, on the stream, wrong ones."""
    log = tmp_path / "serve.log"
    with ServeProcess(tmp_path / "mars.db", log, verbose=2) as serve:
        h = serve.http
        assert h.post("/api/v1/missions", json={"mission_id": "m1", "simulation": {"seed": 2}}).status_code == 201
        assert h.post("/api/v1/missions/m1/actions", json={"action": "S"}).status_code == 200
        assert httpx.get(f"{serve.url}/api/v1/missions/m1/guidance?token={VIEWER}").status_code == 200
        assert httpx.get(f"{serve.url}/api/v1/missions?token={VIEWER}x").status_code == 401
        with connect(f"{serve.ws_base}/api/v1/missions/m1/stream?token={VIEWER}") as ws:
            assert json.loads(ws.recv(timeout=10))["type"] == "snapshot"
        with connect(f"{serve.ws_base}/api/v1/missions/m1/stream?token={OPERATOR}x") as ws, \
                pytest.raises(ConnectionClosed):
            ws.recv(timeout=10)
    with ServeProcess(tmp_path / "mars.db", log, verbose=2) as serve:  # a restart logs the rebuilt mission
        assert serve.http.get(f"/api/v1/missions/m1/events?token={OPERATOR}").status_code == 200
    text = log.read_text(errors="replace")
    assert "DEBUG" in text and "rebuilt mission m1" in text  # it did log, at debug level
    for token in (OPERATOR, VIEWER):
        assert token not in text


# -- CORS --------------------------------------------------------------------------------------------------------

@pytest.mark.anyio
async def test_no_cross_origin_grant_the_viewer_does_not_need_one(client: httpx.AsyncClient) -> None:
    """The viewer is served from the API's own origin and fetches relative paths: no CORS header is needed, and
    none is given to another origin, for simple requests or preflights."""
    evil = {"Origin": "https://evil.example"}
    for method, path, kwargs in (("GET", "/api/v1/missions", {"headers": {**OP, **evil}}),
                                 ("GET", "/api/v1/health", {"headers": evil}),
                                 ("POST", "/api/v1/missions/m1/actions", {"headers": {**OP, **evil},
                                                                         "json": {"action": "S"}})):
        r = await client.request(method, path, **kwargs)
        assert not [k for k in r.headers if k.lower().startswith("access-control-")], (path, r.headers)
    pre = await client.options("/api/v1/missions/m1/actions", headers={
        **evil, "Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "authorization"})
    assert pre.status_code >= 400 and "access-control-allow-origin" not in pre.headers
    page = await client.get("/")
    assert page.status_code == 200 and "viewer.js" in page.text
    js = (ROOT / "api" / "static" / "viewer.js").read_text()
    assert not re.search(r"""fetch\(\s*["']https?://""", js) and "new WebSocket(" in js  # same origin only


# -- the stream's token and message size ---------------------------------------------------------------------------

def _closed_code(ws: ClientConnection) -> int | None:
    try:
        while True:
            ws.recv(timeout=10)
    except ConnectionClosed as exc:
        return exc.rcvd.code if exc.rcvd is not None else None


@pytest.fixture(scope="module")
def serve(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServeProcess]:
    tmp = tmp_path_factory.mktemp("serve")
    with ServeProcess(tmp / "mars.db", tmp / "serve.log") as s:
        assert s.http.post("/api/v1/missions", json={"mission_id": "m1", "simulation": {"seed": 4}}).status_code == 201
        yield s


@pytest.mark.integration
@pytest.mark.parametrize(("query", "headers"), [
    ("", {}), ("?token=", {}), ("?token=nope-nope-nope", {}), (f"?token={OPERATOR}x", {}),
    ("", {"Authorization": "Bearer wrong-token-123"}), ("", {"Authorization": f"Basic {VIEWER}"}),
    ("", {"Authorization": "Bearer "}),
], ids=["none", "empty", "unknown", "near-miss", "wrong-bearer", "not-bearer", "empty-bearer"])
def test_the_stream_refuses_a_missing_or_wrong_token(serve: ServeProcess, query: str, headers: dict[str, str]) -> None:
    with connect(f"{serve.ws_base}/api/v1/missions/m1/stream{query}", additional_headers=headers) as ws:
        assert _closed_code(ws) == 4401


@pytest.mark.integration
@pytest.mark.parametrize("how", ["query-viewer", "query-operator", "header-viewer"])
def test_the_stream_accepts_either_token(serve: ServeProcess, how: str) -> None:
    token = OPERATOR if how.endswith("operator") else VIEWER
    url = f"{serve.ws_base}/api/v1/missions/m1/stream"
    kwargs: dict[str, Any] = {"additional_headers": {"Authorization": f"Bearer {token}"}} if how.startswith("header") \
        else {}
    with connect(url if kwargs else f"{url}?token={token}", **kwargs) as ws:
        assert json.loads(ws.recv(timeout=10))["type"] == "snapshot"


@pytest.mark.integration
def test_an_oversized_or_junk_stream_message_costs_only_its_sender(serve: ServeProcess) -> None:
    url = f"{serve.ws_base}/api/v1/missions/m1/stream?token={VIEWER}"
    with connect(url) as bystander:
        assert json.loads(bystander.recv(timeout=10))["type"] == "snapshot"
        with connect(url, max_size=None) as big:
            big.recv(timeout=10)
            big.send("x" * (1 << 16 + 1))  # 128 KiB, over mars serve's 64 KiB frame limit
            assert _closed_code(big) == 1009  # "message too big"
        with connect(url) as junk:
            junk.recv(timeout=10)
            for i in range(300):  # not JSON, JSON of the wrong shape, unknown types
                junk.send(["{", "[]", '{"type": 5}', '{"type": "fly"}', "\x00" * 100][i % 5])
            errors = 0
            while errors < 5:
                msg = json.loads(junk.recv(timeout=10))
                errors += msg["type"] == "error"
            junk.send(json.dumps({"type": "ping", "t_s": 1.0}))
            while (msg := json.loads(junk.recv(timeout=10)))["type"] != "pong":
                pass
        assert serve.http.post("/api/v1/missions/m1/actions", json={"action": "S"}).status_code == 200
        while (msg := json.loads(bystander.recv(timeout=10)))["type"] != "mission":
            pass  # the bystander still gets its updates
    assert serve.http.get("/api/v1/health").json()["status"] == "ok"


@pytest.mark.integration
@pytest.mark.parametrize(("query", "code"), [
    ("since=abc", 4400), ("since=1e3", 4400), ("condition=evil", 4400), ("condition=", 4400),
], ids=["since-not-int", "since-float", "unknown-condition", "empty-condition"])
def test_a_bad_stream_query_is_refused_with_a_reason(serve: ServeProcess, query: str, code: int) -> None:
    with connect(f"{serve.ws_base}/api/v1/missions/m1/stream?token={VIEWER}&{query}") as ws:
        assert _closed_code(ws) == code


@pytest.mark.integration
@pytest.mark.parametrize("since", ["-5", str(10**30), "0", "999999999"])
def test_an_absurd_resume_point_gets_a_snapshot(serve: ServeProcess, since: str) -> None:
    with connect(f"{serve.ws_base}/api/v1/missions/m1/stream?token={VIEWER}&since={since}") as ws:
        first = json.loads(ws.recv(timeout=10))
        assert first["type"] == "snapshot" or first["seq"] > int(since), first["type"]


@pytest.mark.integration
def test_the_stream_of_an_unknown_mission_is_4404(serve: ServeProcess) -> None:
    with connect(f"{serve.ws_base}/api/v1/missions/nope/stream?token={VIEWER}") as ws:
        assert _closed_code(ws) == 4404
