"""MAVProxy (PyPI ``mavproxy``), driven through standard input: ``wp load`` / ``wp list`` / ``wp save`` round trip,
while it sends its own parameter, data-stream and FTP requests."""

from __future__ import annotations

import asyncio
import contextlib
import shutil
import sys
import time
from pathlib import Path

import pytest

from sim_vehicle import SimFleet

pytestmark = [pytest.mark.integration, pytest.mark.anyio, pytest.mark.timeout(60)]

MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent))


def _wpl(home: tuple[float, float, float]) -> str:
    lat, lon, alt = home
    rows = [
        (0, 1, 0, 16, 0, 0, 0, 0, lat, lon, alt, 1),
        (1, 0, 3, 22, 0, 0, 0, 0, lat, lon, 10.0, 1),
        (2, 0, 3, 16, 2.5, 1.0, 0, 0, lat + 0.00012, lon + 0.00005, 10.0, 1),
        (3, 0, 3, 178, 1, 6.0, -1, 0, 0, 0, 0, 1),
        (4, 0, 3, 16, 0, 0, 0, 0, lat + 0.00022, lon + 0.00015, 12.5, 1),
        (5, 0, 3, 20, 0, 0, 0, 0, 0, 0, 0, 1),
    ]
    lines = ["QGC WPL 110"]
    for r in rows:
        lines.append("\t".join([str(v) for v in r[:4]] + [f"{v:.6f}" for v in r[4:8]] + [f"{v:.7f}" for v in r[8:10]]
                               + [f"{r[10]:.6f}", str(r[11])]))
    return "\n".join(lines) + "\n"


def _rows(path: Path) -> list[list[float]]:
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("QGC WPL 110")
    return [[float(x) for x in ln.split("\t")] for ln in lines[1:] if ln.strip()]


class _MavProxy:
    def __init__(self, proc: asyncio.subprocess.Process) -> None:
        self.proc = proc
        self.lines: list[str] = []
        self._task = asyncio.create_task(self._read())

    async def _read(self) -> None:
        assert self.proc.stdout is not None
        while line := await self.proc.stdout.readline():
            self.lines.append(f"{time.monotonic():.2f} " + line.decode(errors="replace").rstrip())

    async def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command.encode() + b"\n")
        await self.proc.stdin.drain()

    async def expect(self, text: str, timeout_s: float = 15.0, start: int = 0) -> int:
        deadline = time.monotonic() + timeout_s
        while True:
            for i in range(start, len(self.lines)):
                if text in self.lines[i]:
                    return i
            if time.monotonic() > deadline or self.proc.returncode is not None:
                raise AssertionError(f"MAVProxy never printed {text!r}; output:\n" + "\n".join(self.lines[-40:]))
            await asyncio.sleep(0.05)

    async def close(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            self.proc.terminate()
        try:
            await asyncio.wait_for(self.proc.wait(), 1.0)  # it unloads its modules slowly; nothing to keep
        except TimeoutError:
            self.proc.kill()
            await self.proc.wait()
        self._task.cancel()


@pytest.mark.skipif(MAVPROXY is None, reason="mavproxy.py is not installed in this environment")
@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_wp_load_list_save_round_trip(tmp_path: Path, flavour: str) -> None:
    async with SimFleet(n=1, seed=11, flavour=flavour) as fleet:
        st = fleet.status(1)
        mission = tmp_path / "mission.txt"
        mission.write_text(_wpl((st.lat_deg, st.lon_deg, st.alt_m)), encoding="utf-8")
        proc = await asyncio.create_subprocess_exec(
            str(MAVPROXY), f"--master=udpout:127.0.0.1:{fleet.port}", "--no-state", "--nowait",
            stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
            cwd=str(tmp_path))
        mp = _MavProxy(proc)
        try:
            await mp.expect("online system 1", 20)
            params = await mp.expect("Received ", 15)  # its parameter download (after FTP was refused)
            assert mp.lines[params].split()[-2] == str(len(fleet.vehicle(1).params))
            await mp.send("wp load mission.txt")
            await mp.expect("Sent all 6 waypoints")
            await mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
            await mp.send("wp list")
            listed = await mp.expect("Requesting 6 waypoints")
            await mp.expect("20 3 0.0000000000 0.0000000000", start=listed)  # the last item was printed
            await mp.send("wp save down.txt")
            await mp.expect("Saved 6 waypoints to down.txt")
        finally:
            await mp.close()
    up, down = _rows(mission), _rows(tmp_path / "down.txt")
    assert len(up) == len(down) == 6
    for a, b in zip(up, down):
        assert a[0] == b[0] and a[2:4] == b[2:4] and a[11] == b[11]  # seq, frame, command, autocontinue
        assert b[4:8] == pytest.approx(a[4:8], abs=1e-5)
        assert b[8:10] == pytest.approx(a[8:10], abs=6e-7)  # the file keeps 6 decimals
        assert b[10] == pytest.approx(a[10], abs=1e-3)
    stored = fleet.vehicle(1).server.items()
    assert [it.command for it in stored] == [16, 22, 16, 178, 16, 20]
