"""``mars upload``, ``mars download`` and ``mars fly`` against ``mars sim`` running as a real process."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from mars.cli import main
from mavlink_io.files import read_mission
from mavlink_io.items import missions_match

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]


@pytest.fixture
def sim_url() -> Iterator[str]:
    cmd = [sys.executable, "-m", "mars", "sim", "--url", "udpin://127.0.0.1:0", "--speedup", "40", "--seed", "2",
           "--duration", "80"]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True) as proc:
        try:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            m = re.search(r"udpin://127\.0\.0\.1:(\d+)", line)
            assert m, f"no ready line from mars sim: {line!r}"
            yield f"udpout://127.0.0.1:{m.group(1)}"
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)


@pytest.fixture
def plan_file(tmp_path: Path) -> Path:
    out = tmp_path / "survey.plan"
    # The study grid of the simulator's default scenario, so its home is inside the fence; a short survey.
    assert main(["plan", "--grid", "9x5", "--cell-size", "4", "--origin", "47.397742,8.545594", "--alt", "10",
                 "--cells", "6", "-o", str(out)]) == 0
    return out


def test_upload_verify_then_download_round_trips(sim_url: str, plan_file: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["upload", str(plan_file), "--to", sim_url, "--verify"]) == 0
    assert "uploaded and verified" in capsys.readouterr().out
    for name, backend in (("down.plan", "ours"), ("down.waypoints", "mavsdk")):
        out = tmp_path / name
        assert main(["download", "--from", sim_url, "-o", str(out), "--backend", backend]) == 0
        sent, got = read_mission(plan_file), read_mission(out)
        assert missions_match(list(got.mission), list(sent.mission))
        assert missions_match(list(got.fence), list(sent.fence))
        assert missions_match(list(got.rally), list(sent.rally))


def test_fly_runs_the_mission_to_the_end(sim_url: str, plan_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fly", str(plan_file), "--to", sim_url, "--timeout", "60"]) == 0
    out, err = capsys.readouterr()
    assert "mission complete" in out
    n = len(read_mission(plan_file).mission)
    assert f"{n}/{n} items" in err


@pytest.mark.parametrize(("argv", "needle"), [
    (["upload", "missing.plan", "--to", "udpout://127.0.0.1:9"], "no such file"),
    (["upload", "{plan}", "--to", "http://127.0.0.1:5760"], "unsupported scheme"),
    (["download", "--from", "udpout://127.0.0.1:9", "-o", "x.docx"], "x.docx"),
    (["upload", "{plan}", "--to", "udpin://127.0.0.1:0", "--connect-timeout", "0.3"], "no heartbeat"),
])
def test_errors_are_one_line_with_exit_2(argv: list[str], needle: str, plan_file: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    argv = [a.replace("{plan}", str(plan_file)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_fly_says_why_the_vehicle_did_not_fly(sim_url: str, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A small grid whose fence leaves the simulator's home outside: the vehicle breaches it at once."""
    small = tmp_path / "small.plan"
    assert main(["plan", "--grid", "4x2", "--cell-size", "4", "--origin", "47.397742,8.545594", "--alt", "10",
                 "-o", str(small)]) == 0
    capsys.readouterr()
    assert main(["fly", str(small), "--to", sim_url, "--timeout", "30"]) == 3  # at once, not after the timeout
    err = capsys.readouterr().err.strip().splitlines()
    assert "mission stopped: the vehicle breached its fence" in err[-1], err
    assert "vehicle said: geofence breached" in err[-1]
