"""``mars sim`` as a process: ready lines, a working link, the scenario export, clean exit on SIGTERM."""

from __future__ import annotations

import asyncio
import re
import signal
import sys
from pathlib import Path

import pytest

from mission.scenario import Scenario
from tests.sim_vehicle.rawgcs import RawGcs

pytestmark = [pytest.mark.integration, pytest.mark.anyio, pytest.mark.timeout(60)]

READY = re.compile(r"vehicle (\d+) ready: .* home (-?[\d.]+),(-?[\d.]+) .* \(local port (\d+),")


async def _start(*args: str) -> asyncio.subprocess.Process:
    return await asyncio.create_subprocess_exec(sys.executable, "-m", "mars", "sim", *args,
                                                stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)


async def _ready_lines(proc: asyncio.subprocess.Process, n: int) -> list[re.Match[str]]:
    assert proc.stdout is not None
    out = []
    while len(out) < n:
        line = (await asyncio.wait_for(proc.stdout.readline(), 20)).decode()
        assert line, "mars sim exited before it was ready"
        m = READY.search(line)
        assert m, line
        out.append(m)
    return out


async def test_mars_sim_serves_vehicles_exports_truth_and_stops_on_sigterm(tmp_path: Path) -> None:
    truth = tmp_path / "truth.json"
    proc = await _start("--url", "udpin://127.0.0.1:0", "--vehicles", "2", "--seed", "4", "--speedup", "2",
                        "--export-scenario", str(truth))
    try:
        ready = await _ready_lines(proc, 2)
        assert [int(m.group(1)) for m in ready] == [1, 2]
        port = int(ready[0].group(4))
        async with RawGcs(("127.0.0.1", port)) as gcs:
            await gcs.wait("HEARTBEAT", system_id=1)
            await gcs.wait("HEARTBEAT", system_id=2)
        scenario = Scenario.load(truth)
        assert len(scenario.drone_starts) == 2 and scenario.targets
        proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    # The exported truth, fed back in, gives the same vehicles in the same places.
    proc2 = await _start("--url", "udpin://127.0.0.1:0", "--vehicles", "2", "--scenario", str(truth),
                         "--duration", "0.5")
    ready2 = await _ready_lines(proc2, 2)
    assert [(m.group(2), m.group(3)) for m in ready2] == [(m.group(2), m.group(3)) for m in ready]
    assert await asyncio.wait_for(proc2.wait(), 10) == 0


async def test_mars_sim_rejects_bad_arguments_with_one_line() -> None:
    proc = await _start("--loss", "1.5")
    _, err = await asyncio.wait_for(proc.communicate(), 20)
    assert proc.returncode == 2
    assert err.decode().strip().splitlines() == ["mars sim: error: --loss: must be a probability in [0, 1), got 1.5"]
