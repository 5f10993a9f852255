"""End to end over real MAVLink UDP: simulated vehicles, the service on a real uvicorn server, a person on HTTP."""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import pytest

from mars.commands.demo import metrics_table
from mars.demo_run import DemoOptions, DemoRun
from mission import LinkStateChanged, Reading
from tests.waiting import until

pytestmark = pytest.mark.integration
ROOT = Path(__file__).resolve().parents[2]


def _readings(run: DemoRun) -> list[Reading]:
    return [e for _, e in run.store.events(run.mission_id) if isinstance(e, Reading)]


async def _settled(run: DemoRun) -> None:
    """The round is over: wait until every vehicle has had its last detections acknowledged (stored, so)."""
    await until(lambda: all(len(v.detections) == 0 for v in run.fleet.vehicles.values()),
                "every detection acknowledged")


def _assert_each_detection_stored_once(run: DemoRun) -> None:
    readings = _readings(run)
    assert readings and all(r.source == "mavlink" and r.seq is not None for r in readings)
    keys = Counter((r.system_id, r.seq) for r in readings)
    assert max(keys.values()) == 1, "a detection was stored twice"
    for sid, vehicle in run.fleet.vehicles.items():
        stored = {seq for (s, seq) in keys if s == sid}
        made = vehicle.readings_made
        # every reading the vehicle made is stored, unless it gave up resending it (counted by the vehicle)
        assert len(vehicle.detections) == 0
        assert len(stored) + vehicle.detections.dropped == made
        assert vehicle.detections.dropped == 0
        assert stored == set(range(made))


def test_demo_round_flies_the_vehicles_and_stores_every_detection_once() -> None:
    async def main() -> tuple[Any, int]:
        opts = DemoOptions(seed=11, speedup=25.0, drones=2, targets=3)
        async with DemoRun(opts) as run:
            lines: list[str] = []
            result = await run.play(out=lines.append)
            await _settled(run)
            _assert_each_detection_stored_once(run)
            assert len(lines) == len(result.turns)
            async with httpx.AsyncClient(base_url=run.base_url) as http:
                url = f"/api/v1/missions/{run.mission_id}/turn"
                assert (await http.get(url)).status_code == 401
                view = (await http.get(url, params={"token": run.settings.viewer_token})).json()
                assert view["phase"] == "person" and view["status"] == "ended"
                # the round's first drone turn flies before the person's first action, then one per action
                assert view["turns_flown"] == 1 + len([t for t in result.turns if t.legs])
                assert (await http.get("/api/v1/missions/nope/turn", params={"token": run.settings.viewer_token})
                        ).status_code == 404
            return result, run.adapter.stats["uploads"]

    result, uploads = asyncio.run(asyncio.wait_for(main(), 80))
    assert result.ended and result.mission["ended_reason"] == "all targets resolved"
    assert result.mission["targets_found"] + result.mission["detonations"] == 3
    flown = [t for t in result.turns if t.legs]
    assert len(flown) >= len(result.turns) - 1  # every turn but the one that ended the round flew both drones
    assert all(set(t.legs) == {"1", "2"} and all(len(c) == 3 for c in t.legs.values()) for t in flown)
    assert uploads >= 2 * len(flown)
    # each drone reads the 3 cells of its leg per turn (plus its start cell after take-off)
    assert result.mission["readings"] >= 2 * 3 * len(flown)
    table = metrics_table(result.metrics)
    assert "total moves" in table and str(result.metrics["total_moves"]) in table
    assert result.metrics["total_moves"] == len(result.turns)


async def _past_first_cell(run: DemoRun) -> Any:
    """This turn's leg of drone 1 once its upload is verified and the vehicle has reached its first cell."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + 60  # a hang bound
    leg = run.adapter.missions[run.mission_id].legs[1]
    while (leg.uploads < 1 or leg.reached < 0) and loop.time() < deadline:
        await asyncio.sleep(0.005)
    return leg


def test_vehicle_reboot_mid_leg_is_detected_and_its_leg_reuploaded() -> None:
    seen: dict[str, Any] = {}

    async def reboot_mid_leg(run: DemoRun, turn: int) -> None:
        if turn != 3:
            return
        seen["leg"] = await _past_first_cell(run)
        seen["reached_before"] = seen["leg"].reached
        run.fleet.reboot(1)

    async def main() -> Any:
        opts = DemoOptions(seed=5, speedup=20.0, drones=1, targets=2)
        async with DemoRun(opts) as run:
            result = await run.play(out=lambda _l: None, on_action=reboot_mid_leg)
            await _settled(run)
            events = [e for _, e in run.store.events(run.mission_id)]
            states = [e.state for e in events if isinstance(e, LinkStateChanged)]
            assert "rebooted" in states and states.index("connected", states.index("rebooted")) > 0
            assert run.adapter.stats["reboots"] == 1
            leg = seen["leg"]
            assert leg.uploads == 2 and leg.done and not leg.timed_out  # uploaded again, verified, flown
            assert 0 <= seen["reached_before"] < len(leg.cells) - 1
            assert run.fleet.status(1).in_air and run.fleet.status(1).armed
            _assert_each_detection_stored_once(run)
            return result

    result = asyncio.run(asyncio.wait_for(main(), 80))
    assert result.ended
    third = result.turns[2]
    assert len(third.legs["1"]) == 3


def test_mars_demo_once_prints_turns_metrics_and_viewer_url(tmp_path: Path) -> None:
    db = tmp_path / "demo.db"
    proc = subprocess.run([sys.executable, "-m", "mars", "demo", "--once", "--port", "0", "--seed", "2",
                           "--grid", "5x3", "--targets", "2", "--speedup", "40", "--db", str(db)],
                          check=False, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    turns = re.findall(r"^turn +(\d+) +person (\S+).*found (\d)/2 +detonations (\d)$", out, re.MULTILINE)
    assert turns and [int(t[0]) for t in turns] == list(range(1, len(turns) + 1))
    assert int(turns[-1][2]) + int(turns[-1][3]) == 2
    assert re.search(rf"^total moves +{len(turns)}$", out, re.MULTILINE)
    assert re.search(r"^viewer: http://127\.0\.0\.1:\d+/\?mission=demo-2-\d+&token=\S+$", out, re.MULTILINE)
    assert re.search(r"^headset \(WebXR\): http://127\.0\.0\.1:\d+/xr/\?mission=demo-2-\d+&token=\S+$", out, re.MULTILINE)
    assert db.exists()


def test_live_pacing_replans_each_drone_at_the_end_of_its_leg() -> None:
    async def main() -> Any:
        opts = DemoOptions(seed=8, speedup=25.0, drones=2, targets=2, pacing="live", live_step_s=0.25)
        async with DemoRun(opts) as run:
            result = await run.play(out=lambda _l: None)
            await _settled(run)
            stats = run.adapter.stats
            m = run.adapter.missions[run.mission_id]
            assert stats["turns"] == 0 and stats["leg_timeouts"] == 0
            assert stats["legs"] >= 2 * 3 and stats["uploads"] >= stats["legs"] - 2  # the last legs may be cut short
            readings = _readings(run)
            keys = Counter((r.system_id, r.seq) for r in readings)
            assert max(keys.values()) == 1
            for sid, vehicle in run.fleet.vehicles.items():
                stored = {seq for (s, seq) in keys if s == sid}
                assert stored <= set(range(vehicle.readings_made))
                # only what came after the end of the round is not stored (acknowledged and dropped)
                assert len(stored) >= vehicle.readings_made - 3
            assert set(m.legs) == {1, 2}
            return result

    result = asyncio.run(asyncio.wait_for(main(), 60))
    assert result.ended


def _positions_held_until_after_the_first_status(drone: Any) -> None:
    """From now on, hold drone's positions back until 0.4 s after its first MISSION_CURRENT once its link is lost
    (the first one after the outage), then let them in: the order a loaded link may give them after an outage
    (the mission status first, the position later)."""
    observe, held, loop = drone.tel.observe, [], asyncio.get_running_loop()
    holding = [True, False]  # holding, release scheduled

    def release() -> None:
        holding[0] = False
        for msg in held:
            drone._observe(msg)

    def late_positions(msg: Any, t_s: float) -> Any:
        if holding[0] and msg.get_type() == "GLOBAL_POSITION_INT":
            held.append(msg)
            return None
        if holding[0] and not holding[1] and msg.get_type() == "MISSION_CURRENT" and drone.status.losses:
            holding[1] = True
            loop.call_later(0.4, release)
        return observe(msg, t_s)

    drone.tel.observe = late_positions


@pytest.mark.parametrize(("speedup", "positions_late"), [(3.5, False), (1.0, False), (3.5, True)],
                         ids=["leg-ends-in-the-outage", "back-mid-leg", "leg-ends-in-the-outage-position-late"])
def test_vehicle_dropping_out_mid_leg_comes_back_and_the_turn_goes_on(speedup: float, positions_late: bool) -> None:
    seen: dict[str, Any] = {}

    async def back(run: DemoRun, leg: Any, drone: Any) -> None:
        await until(lambda: drone.status.losses == 1, "the link to be lost", timeout_s=20)
        await until(lambda: drone.online, "the link to be back", timeout_s=20)
        seen["reached_when_back"] = leg.reached

    async def outage(run: DemoRun, turn: int) -> None:
        if turn != 2:
            return
        seen["leg"] = leg = await _past_first_cell(run)
        drone = next(d for d in run.adapter.missions[run.mission_id].drones() if d.drone_id == 1)
        run.fleet.set_link_outage(1, duration_s=3.5)  # longer than the 3 s after which a link is lost
        if positions_late:
            _positions_held_until_after_the_first_status(drone)
        seen["watch"] = asyncio.create_task(back(run, leg, drone))

    async def main() -> Any:
        # the vehicle resends an unacknowledged detection for 40 x 0.5 s of sim time (5.7 s of wall time at
        # speedup 3.5), beyond the outage, so nothing it detected meanwhile is given up
        opts = DemoOptions(seed=6, speedup=speedup, drones=1, targets=2, max_turns=4 if speedup > 2 else 2)
        async with DemoRun(opts) as run:
            result = await run.play(out=lambda _l: None, on_action=outage)
            await _settled(run)
            await seen["watch"]
            states = [e.state for _, e in run.store.events(run.mission_id) if isinstance(e, LinkStateChanged)]
            assert "lost" in states and "reconnected" in states[states.index("lost"):], states
            assert run.adapter.stats["losses"] == 1
            leg = seen["leg"]
            assert leg.done and not leg.timed_out
            if speedup < 2:  # slow enough that it is back before the end of its leg
                assert seen["reached_when_back"] < len(leg.cells) - 1, seen
            # it flew on with its leg while out of contact (to the end, or still flying it when back): it is
            # not uploaded again, which would stop and restart it mid-leg
            assert leg.uploads == 1, leg.to_dict()
            assert result.turns[1].legs["1"] == [list(c) for c in leg.cells]
            assert len(result.turns) == opts.max_turns or result.ended  # the round went on after the outage
            _assert_each_detection_stored_once(run)
            return result

    asyncio.run(asyncio.wait_for(main(), 60 if speedup > 2 else 90))


def test_turns_complete_over_a_lossy_link() -> None:
    """20% of the datagrams lost each way, some duplicated and reordered: every leg is still verified, flown and
    ended, and every detection is stored once (a bounded version of the hardening suite's full mission)."""

    async def main() -> Any:
        opts = DemoOptions(seed=3, speedup=20.0, drones=1, cols=5, rows=3, targets=1, max_turns=3,
                           loss=0.2, duplicate=0.05, reorder=0.05)
        async with DemoRun(opts) as run:
            result = await run.play(out=lambda _l: None)
            await _settled(run)
            stats = run.adapter.stats
            assert stats["leg_timeouts"] == 0
            assert all(leg.done for leg in run.adapter.missions[run.mission_id].legs.values())
            assert stats["uploads"] >= len([t for t in result.turns if t.legs])
            _assert_each_detection_stored_once(run)
            return result

    result = asyncio.run(asyncio.wait_for(main(), 60))
    assert result.ended or len(result.turns) == 3


def test_a_vehicle_that_cannot_fly_is_released_and_the_turns_go_on() -> None:
    async def flat_battery(run: DemoRun, turn: int) -> None:
        if turn == 2:
            run.fleet.low_battery(1, 3.0)  # below the emergency level: it lands, and then refuses to arm

    async def main() -> Any:
        opts = DemoOptions(seed=9, speedup=20.0, drones=1, cols=5, rows=3, targets=2, max_turns=5)
        async with DemoRun(opts) as run:
            run.adapter.arm_timeout_s = 2.0
            result = await run.play(out=lambda _l: None, on_action=flat_battery)
            states = [e.state for _, e in run.store.events(run.mission_id) if isinstance(e, LinkStateChanged)]
            assert "unavailable" in states
            assert run.adapter.stats["released"] == 1 and run.adapter.stats["leg_timeouts"] == 0
            view = run.adapter.turn_view(run.mission_id)
            assert "arm" in view["vehicles"]["1"]["unavailable"]
            return result

    result = asyncio.run(asyncio.wait_for(main(), 60))
    assert len(result.turns) == 5 or result.ended  # the person kept playing: no turn waited for the drone


def test_a_vehicle_lost_past_the_leg_timeout_flies_the_next_turns_leg_once_it_is_back() -> None:
    """The turn whose vehicle stays out of contact ends by the leg timeout; the person acts again while the vehicle
    is still lost, and once it is back it flies that new leg (not the rest of the abandoned one)."""
    seen: dict[str, Any] = {}

    async def outage(run: DemoRun, turn: int) -> None:
        if turn not in (2, 3):
            return
        m = run.adapter.missions[run.mission_id]
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 10
        while m.turns < turn and loop.time() < deadline:  # until this turn's leg is owed
            await asyncio.sleep(0.005)
        if turn == 2:
            seen["lost_leg"] = m.legs[1]
            run.fleet.set_link_outage(1)  # until cleared
        else:
            assert not run.adapter.drones[1].online  # the new leg is owed while the vehicle is still lost
            seen["next_leg"] = m.legs[1]
            run.fleet.set_link_outage(1, active=False)

    async def main() -> Any:
        opts = DemoOptions(seed=6, speedup=10.0, drones=1, targets=2, max_turns=3, leg_timeout_s=6.0)
        async with DemoRun(opts) as run:
            result = await run.play(out=lambda _l: None, on_action=outage)
            assert run.adapter.stats["leg_timeouts"] == 1
            lost, nxt = seen["lost_leg"], seen["next_leg"]
            assert lost.timed_out and not lost.done
            assert nxt.done and not nxt.timed_out and nxt.uploads >= 1, nxt.to_dict()
            assert result.turns[2].legs["1"] == [list(c) for c in nxt.cells]
            return result

    result = asyncio.run(asyncio.wait_for(main(), 60))
    assert len(result.turns) == 3 or result.ended
