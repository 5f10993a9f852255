"""``mars serve --tak`` as a user runs it: a real process publishing to a TAK server (the relay) and a pytak
team member receiving the mission; health shows the link; the KMZ overlay is served."""

from __future__ import annotations

import io
import subprocess
import sys
import zipfile
from pathlib import Path

import httpx
import pytest

from bench._tak_relay import TakRelay
from tests.tak.member import Member
from tests.tak.serve_proc import OP, ROOT, mars_serve

pytestmark = [pytest.mark.anyio, pytest.mark.integration]


async def test_mars_serve_publishes_missions_to_a_team_member(tmp_path: Path) -> None:
    async with (TakRelay() as relay, Member(f"tcp://127.0.0.1:{relay.port}") as member,
                mars_serve(tmp_path / "m.db", "--tak", f"tcp://127.0.0.1:{relay.port}") as base,
                httpx.AsyncClient(base_url=base, headers=OP, timeout=30) as http):
        r = await http.post("/api/v1/missions", json={"mission_id": "srv", "simulation": {"seed": 3}})
        assert r.status_code == 201, r.text
        await member.wait_for(lambda c: c.uid == "mars.srv.route" and "turn 0:" in c.xml_detail)
        guidance = (await http.get("/api/v1/missions/srv/guidance")).json()
        r = await http.post("/api/v1/missions/srv/actions", json={"action": guidance["next_action"] or "E"})
        assert r.status_code == 200, r.text
        await member.wait_for(lambda c: c.uid == "mars.srv.route" and "turn 1:" in c.xml_detail)
        await member.wait_for(lambda c: c.uid == "mars.srv.drone.1")
        await member.wait_for(lambda c: c.uid == "mars.srv.pin")
        health = (await http.get("/api/v1/health")).json()
        (link,) = health["adapters"]["tak"]["links"]
        assert link["state"] == "connected" and link["url"] == f"tcp://127.0.0.1:{relay.port}" and link["sent"] > 0
        r = await http.get("/api/v1/missions/srv/pmf", params={"format": "kmz"})
        assert r.status_code == 200 and r.headers["content-type"] == "application/vnd.google-earth.kmz"
        with zipfile.ZipFile(io.BytesIO(r.content)) as kmz:
            assert b"<GroundOverlay>" in kmz.read("doc.kml")


@pytest.mark.parametrize(("args", "says"), [
    (["--tak", "http://127.0.0.1:8087"], "--tak: 'http://127.0.0.1:8087': the scheme must be one of"),
    (["--tak", "tcp://127.0.0.1"], "give HOST:PORT"),
    (["--tak", "tls://127.0.0.1:8089"], "needs the client certificate"),
    (["--tak", "tls://127.0.0.1:8089", "--tak-cert", "/nonexistent.pem"], "--tak-cert: no such file"),
])
def test_bad_tak_options_are_one_clear_line(tmp_path: Path, args: list[str], says: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(tmp_path / "x.db"), *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and says in proc.stderr
