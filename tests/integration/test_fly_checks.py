"""``mars fly`` and ``mars upload`` check before they fly, and ``mars fly`` stops at once when the vehicle stops
flying the mission: a survey planned elsewhere (Munich, for a vehicle at Zurich) is refused before anything is
uploaded; a vehicle that lands early (flat battery), is disarmed, or breaches its fence ends ``mars fly`` with the
reason and exit status 3. Progress lines carry the items reached and an ETA."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from mars.cli import main
from mavlink_io.client import MavlinkClient
from mavlink_io.files import write_mission
from mavlink_io.link import Link
from mavlink_io.waypoints import build_plan, fence_items
from mission import STUDY_GRID
from mission.grid import Grid
from mission.scenario import Scenario
from sim_vehicle import SimFleet
from tests.hardening.conftest import loop
from tests.hardening.loop import LoopThread

__all__ = ["loop"]  # the hardening tests' module-scoped loop fixture

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]
ROOT = Path(__file__).resolve().parents[2]
GRID = Grid(STUDY_GRID)
PATH = [(0, c) for c in range(9)] + [(1, c) for c in range(8, -1, -1)]  # 18 cells, both rows
SCENARIO = dataclasses.replace(Scenario.random(STUDY_GRID, 3, 11), drone_starts=((0, 0),))


@pytest.fixture
def fleet(loop: LoopThread) -> Iterator[SimFleet]:
    f = SimFleet(SCENARIO, "udpin://127.0.0.1:0", speedup=6.0, seed=11)
    loop.run(f.start())
    try:
        yield f
    finally:
        loop.run(f.stop())


def _plan_file(tmp_path: Path, name: str = "survey.plan", **changes: object) -> Path:
    plan = build_plan(GRID, PATH, alt_m=10.0, speed_m_s=4.0)
    if changes:
        plan = dataclasses.replace(plan, **changes)
    out = tmp_path / name
    write_mission(out, plan)
    return out


def _fly(plan: Path, url: str, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "mars", "fly", str(plan), "--to", url, "--timeout", "100", *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _when_at_item(loop: LoopThread, fleet: SimFleet, seq: int, proc: subprocess.Popen[str],
                  then: Callable[[], None]) -> None:
    async def wait() -> None:
        import asyncio

        while fleet.status(1).current_seq < seq and proc.poll() is None:
            await asyncio.sleep(0.05)

    loop.run(wait(), timeout_s=90)
    then()


def test_a_mission_planned_elsewhere_is_refused_before_anything_is_uploaded(
        fleet: SimFleet, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    munich = Grid(dataclasses.replace(STUDY_GRID, origin_lat_deg=48.137154, origin_lon_deg=11.576124,
                                      origin_alt_m=519.0))
    far = tmp_path / "munich.plan"
    write_mission(far, build_plan(munich, PATH[:4], alt_m=10.0, speed_m_s=4.0))
    assert main(["fly", str(far), "--to", fleet.gcs_url()]) == 2
    err = capsys.readouterr().err
    assert re.search(r"first waypoint is 2\d\d\.\d km from the vehicle's home", err), err
    assert "--force" in err
    assert main(["upload", str(far), "--to", fleet.gcs_url()]) == 2
    assert "first waypoint is" in capsys.readouterr().err
    st = fleet.status(1)
    assert st.mission_count == 0 and not st.armed  # nothing reached the vehicle
    assert main(["upload", str(far), "--to", fleet.gcs_url(), "--force"]) == 0
    assert "(--force: going on)" in capsys.readouterr().err
    assert fleet.status(1).mission_count == 4 + 3  # takeoff, speed, 4 waypoints, RTL
    near = tmp_path / "near.plan"  # starts at cell (0, 8), 32 m east of the vehicle's home at (0, 0)
    write_mission(near, build_plan(GRID, PATH[8:], alt_m=10.0, speed_m_s=4.0, home=None))
    assert main(["upload", str(near), "--to", fleet.gcs_url(), "--max-start-distance", "20"]) == 2
    assert "first waypoint is 32 m from the vehicle's home" in capsys.readouterr().err
    assert main(["upload", str(near), "--to", fleet.gcs_url()]) == 0


def test_fly_shows_items_reached_and_an_eta(fleet: SimFleet, tmp_path: Path) -> None:
    plan = _plan_file(tmp_path)
    proc = _fly(plan, fleet.gcs_url())
    _, err = proc.communicate(timeout=110)
    assert proc.returncode == 0, err
    progress = re.findall(r"\] (\d+)/(\d+) items(?:, ETA (\d+) min (\d+) s)?", err)
    assert len(progress) >= 5
    done = [int(d) for d, *_ in progress]
    assert done == sorted(done) and done[-1] == int(progress[-1][1])  # up to every item
    etas = [int(m) * 60 + int(s) for _, _, m, s in progress if m]
    assert etas and etas[-1] < etas[0]  # counting down


@pytest.mark.parametrize("fault", ["landing", "disarm", "fence", "landing-mavsdk"])
def test_fly_ends_at_once_when_the_vehicle_stops_flying_the_mission(fault: str, loop: LoopThread, fleet: SimFleet,
                                                                    tmp_path: Path) -> None:
    plan = _plan_file(tmp_path)
    proc = _fly(plan, fleet.gcs_url(), *(("--backend", "mavsdk") if fault.endswith("mavsdk") else ()))
    try:
        if fault.startswith("landing"):
            _when_at_item(loop, fleet, 4, proc, lambda: loop.run(_async(fleet.low_battery, 1, 3.0)))
        elif fault == "disarm":
            _when_at_item(loop, fleet, 4, proc, lambda: loop.run(_force_disarm(fleet.gcs_url())))
        else:  # another ground station shrinks the fence to the first three columns: the survey flies out of it
            _when_at_item(loop, fleet, 4, proc, lambda: loop.run(_shrink_fence(fleet.gcs_url())))
        out, err = proc.communicate(timeout=100)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    st = fleet.status(1)
    print(f"\n{fault}: {[line for line in err.splitlines() if 'error' in line]}")
    expected = {"landing": r"the vehicle (is landing|landed) at item \d+", "disarm": r"the vehicle disarmed at item",
                "fence": r"the vehicle breached its fence"}[fault.removesuffix("-mavsdk")]
    assert proc.returncode == 3, err
    assert re.search(r"mars fly: error: mission stopped: " + expected, err), err
    assert "mission complete" not in out
    assert st.current_seq < len(PATH) + 2  # it never got to the end of the survey


async def _async(fn: Callable[..., object], *args: object) -> None:
    fn(*args)


async def _shrink_fence(url: str) -> None:
    small = Grid(dataclasses.replace(STUDY_GRID, cols=3))
    link = await Link.open(url, system_id=251)
    try:
        client = MavlinkClient(link, await link.wait_vehicle(1, timeout_s=5), owns_link=False)
        await client.upload(list(fence_items(small, 2.0)), verify=False)
    finally:
        await link.close()


async def _force_disarm(url: str) -> None:
    link = await Link.open(url, system_id=251)  # a second ground station, as a pilot with a handset would be
    try:
        await link.wait_vehicle(1, timeout_s=5)
        link.send(link.codec.mav.command_long_encode(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0))
        import asyncio

        while link.vehicles[1].armed:
            await asyncio.sleep(0.05)
    finally:
        await link.close()
