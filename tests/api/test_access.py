"""Access: the viewer token reads, the operator token also writes; 401/403 say what is wrong."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from api.errors import SettingsError
from api.settings import Settings
from tests.api.conftest import OP, OPERATOR, VIEW, VIEWER

pytestmark = pytest.mark.anyio


async def _mission(client: httpx.AsyncClient) -> str:
    r = await client.post("/api/v1/missions", json={"simulation": {"seed": 1}}, headers=OP)
    return str(r.json()["mission_id"])


async def test_no_token_is_401_with_a_hint(client: httpx.AsyncClient) -> None:
    r = await client.get("/api/v1/missions")
    assert r.status_code == 401
    assert "missing access token" in r.json()["detail"] and "Bearer" in r.json()["detail"]
    assert r.headers["www-authenticate"].startswith("Bearer")


async def test_an_unknown_token_is_401(client: httpx.AsyncClient) -> None:
    for headers in ({"Authorization": "Bearer not-the-token"}, {"Authorization": "Basic abc"}):
        r = await client.get("/api/v1/missions", headers=headers)
        assert r.status_code == 401 and "invalid access token" in r.json()["detail"]


async def test_the_viewer_token_reads_but_may_not_write(client: httpx.AsyncClient) -> None:
    mid = await _mission(client)
    for path in ("", "/pmf", "/pmf?format=png", "/guidance", "/events", "/metrics", "/vehicles"):
        r = await client.get(f"/api/v1/missions/{mid}{path}", headers=VIEW)
        assert r.status_code == 200, path
    writes = [("/api/v1/missions", {"simulation": {"seed": 2}}),
              (f"/api/v1/missions/{mid}/actions", {"action": "E"}),
              (f"/api/v1/missions/{mid}/detections", {"row": 0, "col": 0, "present": True}),
              (f"/api/v1/missions/{mid}/commands", {"command": "pause"}),
              (f"/api/v1/missions/{mid}/end", {})]
    for path, body in writes:
        r = await client.post(path, json=body, headers=VIEW)
        assert r.status_code == 403, path
        assert "operator token" in r.json()["detail"]
    r = await client.get(f"/api/v1/missions/{mid}", headers=OP)
    assert r.json()["actions"] == 0  # nothing the viewer tried happened


async def test_the_token_may_travel_as_a_query_parameter(client: httpx.AsyncClient) -> None:
    mid = await _mission(client)
    assert (await client.get(f"/api/v1/missions/{mid}/pmf?format=png&token={VIEWER}")).status_code == 200
    r = await client.post(f"/api/v1/missions/{mid}/actions?token={OPERATOR}", json={"action": "E"})
    assert r.status_code == 200


async def test_health_colormap_and_viewer_need_no_token(client: httpx.AsyncClient) -> None:
    assert (await client.get("/api/v1/health")).status_code == 200
    assert (await client.get("/api/v1/colormap")).json()["scale"] == "log10"
    r = await client.get("/")
    assert r.status_code == 200 and "MARS" in r.text
    assert (await client.get("/viewer.js")).status_code == 200


def test_settings_fail_fast(tmp_path: Path) -> None:
    with pytest.raises(SettingsError, match="viewer_token"):
        Settings(operator_token="same-token", viewer_token="same-token")
    with pytest.raises(SettingsError, match="operator_token"):
        Settings(operator_token="short", viewer_token="long-enough")
    with pytest.raises(SettingsError, match="MARS_PORT"):
        Settings.from_env({"MARS_PORT": "eighty"})
    s = Settings.from_env({"MARS_OPERATOR_TOKEN": "env-operator", "MARS_VIEWER_TOKEN": "env-viewer",
                           "MARS_DB": str(tmp_path / "x.db")}, port=0)
    assert (s.operator_token, s.viewer_token, s.db_path, s.port, s.host) == (
        "env-operator", "env-viewer", tmp_path / "x.db", 0, "127.0.0.1")
    assert "env-operator" not in repr(s)  # tokens stay out of logs
    a, b = Settings(), Settings()
    assert a.operator_token != b.operator_token  # random per run when not configured


async def test_whoami_names_the_role(client: httpx.AsyncClient) -> None:
    assert (await client.get("/api/v1/whoami", headers=VIEW)).json() == {"role": "viewer", "may_write": False}
    assert (await client.get("/api/v1/whoami", headers=OP)).json() == {"role": "operator", "may_write": True}
    assert (await client.get("/api/v1/whoami")).status_code == 401
