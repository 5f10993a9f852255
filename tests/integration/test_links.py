"""``mars sim``, ``mars upload``/``fly`` and ``mars serve`` over TCP and over a pair of pseudo-terminal serial
"radios" (57600 baud, frames split across reads), each as a real process."""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from mars.cli import main
from mavlink_io.files import read_mission
from mavlink_io.items import missions_match
from mavlink_io.signing import load_key
from mission import STUDY_GRID, Scenario
from sim_vehicle import SimFleet
from tests.integration.test_serve_vehicle import (
    MID,
    Serve,
    _act,
    _client,
    _flying,
    _link_back,
    _turn_over,
    _until,
)
from tests.mavlink_io.pty_radio import PtyRadio
from tests.mavlink_io.test_cli import plan_file

__all__ = ["plan_file"]  # the fixture, shared with the UDP CLI tests

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
ROOT = Path(__file__).resolve().parents[2]


class SimProcess:
    """``mars sim --url URL`` as a child process; ``where`` is the URL of its ready line."""

    def __init__(self, url: str, *extra: str) -> None:
        cmd = [sys.executable, "-m", "mars", "sim", "--url", url, "--speedup", "40", "--seed", "2",
               "--duration", "100", *extra]
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        m = re.search(r" on (\S+) \(", line)
        if not m:
            self.close()
            raise AssertionError(f"no ready line from mars sim: {line!r} {self.proc.stderr.read()[-2000:]}")
        self.where = m.group(1)
        self.ready = line

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()


@pytest.fixture
def tcp_sim() -> Iterator[SimProcess]:
    sim = SimProcess("tcpin://127.0.0.1:0")
    try:
        yield sim
    finally:
        sim.close()


def test_sim_upload_download_fly_over_tcp(tcp_sim: SimProcess, plan_file: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    m = re.fullmatch(r"tcpin://127\.0\.0\.1:(\d+)", tcp_sim.where)
    assert m, tcp_sim.where
    port = m.group(1)
    assert main(["upload", str(plan_file), "--to", f"tcpout://127.0.0.1:{port}", "--verify"]) == 0
    assert "uploaded and verified" in capsys.readouterr().out
    out = tmp_path / "down.plan"
    # MAVProxy's spelling works, with a hint naming MAVSDK's form
    assert main(["download", "--from", f"tcp:127.0.0.1:{port}", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"read as tcpout://127.0.0.1:{port}" in err
    assert missions_match(list(read_mission(out).mission), list(read_mission(plan_file).mission))
    assert main(["fly", str(plan_file), "--to", f"tcp://127.0.0.1:{port}", "--timeout", "60"]) == 0
    out_text, err = capsys.readouterr()
    n = len(read_mission(plan_file).mission)
    assert "mission complete" in out_text and f"{n}/{n} items" in err


def test_sim_and_fly_over_a_serial_radio_pair(plan_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with PtyRadio(57600, seed=3) as radio:
        sim = SimProcess(radio.url(0))
        try:
            assert sim.where == radio.url(0)
            assert main(["fly", str(plan_file), "--to", radio.url(1), "--timeout", "90"]) == 0
            out, err = capsys.readouterr()
            n = len(read_mission(plan_file).mission)
            assert "mission complete" in out and f"{n}/{n} items" in err
            import termios

            assert radio.speeds(0)[0] == termios.B57600
            assert radio.pieces > 200  # every frame went through in small pieces
        finally:
            sim.close()


@pytest.mark.parametrize("kind", ["tcp", "serial", "signed"])
def test_serve_flies_a_turn_over_tcp_and_serial(kind: str, tmp_path: Path) -> None:
    scenario = Scenario.random(STUDY_GRID, 3, 7)
    db, log = tmp_path / "field.db", tmp_path / "serve.log"
    key_file = _key_file(tmp_path)
    key = load_key(str(key_file)) if kind == "signed" else None
    extra = ("--signing-key", str(key_file)) if kind == "signed" else ()

    async def main_(sim_url: str, gcs_url: str | None) -> None:
        async with SimFleet(scenario, sim_url, 1, speedup=4.0, seed=7, signing_key=key) as fleet:
            vehicle = gcs_url or fleet.gcs_url()
            serve = await Serve.start(db, vehicle, log, *extra)
            try:
                async with await _client(serve) as http:
                    r = await http.post("/api/v1/missions", json={"mission_id": MID, "pacing": "turns",
                                                                  "simulation": {"scenario": scenario.to_dict()}})
                    assert r.status_code == 201, r.text
                    await _until(_link_back, http, 0)
                    last = await _act(http)  # turn 1: take-off and the first leg
                    await _until(lambda ev: _turn_over(ev) and _flying(ev), http, last, 60)
            finally:
                await serve.kill9()

    if kind in ("tcp", "signed"):
        asyncio.run(asyncio.wait_for(main_("tcpin://127.0.0.1:0", None), 280))
    else:
        with PtyRadio(57600, seed=4) as radio:
            asyncio.run(asyncio.wait_for(main_(radio.url(0), radio.url(1)), 280))


PASSPHRASE = "links test passphrase 7"


def _key_file(tmp_path: Path) -> Path:
    path = tmp_path / "fleet.key"
    path.write_text(PASSPHRASE + "\n")
    path.chmod(0o600)
    return path


def test_signed_sim_takes_signed_commands_only_and_the_key_is_never_printed(
        tmp_path: Path, plan_file: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    key_file = _key_file(tmp_path)
    sim = SimProcess("tcpin://127.0.0.1:0", "--signing-key", str(key_file))
    try:
        assert ", signed)" in sim.ready
        url = sim.where.replace("tcpin://", "tcpout://")
        assert main(["upload", str(plan_file), "--to", url, "--signing-key", str(key_file), "--verify"]) == 0
        monkeypatch.setenv("MARS_TEST_SIGNING_KEY", PASSPHRASE)
        out = tmp_path / "down.plan"
        assert main(["download", "--from", url, "--signing-key", "env:MARS_TEST_SIGNING_KEY", "-o", str(out)]) == 0
        assert missions_match(list(read_mission(out).mission), list(read_mission(plan_file).mission))
        capsys.readouterr()
        # without the key the vehicle is heard (a plain link reads signed frames) but takes no command
        assert main(["upload", str(plan_file), "--to", url]) == 2
        assert "timed out" in capsys.readouterr().err
        # debug logging of a signed session shows neither the passphrase nor the key
        run = subprocess.run([sys.executable, "-m", "mars", "-vv", "upload", str(plan_file), "--to", url,
                              "--signing-key", str(key_file)], cwd=ROOT, capture_output=True, text=True, timeout=60,
                             check=False)
        assert run.returncode == 0, run.stderr[-2000:]
        text = run.stdout + run.stderr
        assert "DEBUG" in text
        assert PASSPHRASE not in text and load_key(str(key_file)).hex() not in text
    finally:
        sim.close()


def test_setup_signing_provisions_a_sim_from_the_command_line(tmp_path: Path, plan_file: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    key_file = _key_file(tmp_path)
    sim = SimProcess("tcpin://127.0.0.1:0")
    try:
        url = sim.where.replace("tcpin://", "tcpout://")
        assert main(["setup-signing", "--to", url, "--new-key", str(key_file)]) == 0
        assert "vehicle 1 signs with the new key" in capsys.readouterr().out
        assert main(["upload", str(plan_file), "--to", url, "--signing-key", str(key_file), "--verify"]) == 0
        assert main(["upload", str(plan_file), "--to", url]) == 2  # unsigned: refused now
    finally:
        sim.close()
