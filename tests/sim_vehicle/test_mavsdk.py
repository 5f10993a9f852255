"""MAVSDK 4.x (the PyPI ctypes binding) flies the simulated vehicle as it would a PX4 autopilot."""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.mission_raw import MissionItem as RawItem

from sim_vehicle import LinkFaults, SimFleet
from tests.sim_vehicle.conftest import mavsdk_gcs

pytestmark = [pytest.mark.integration, pytest.mark.anyio, pytest.mark.timeout(60)]


def _plan_items(lat: float, lon: float, n: int = 4, step_deg: float = 0.0002) -> list[MissionItem]:
    items = []
    for i in range(n):
        items.append(MissionItem(
            latitude_deg=lat + step_deg * (i + 1), longitude_deg=lon + (step_deg if i % 2 else 0.0),
            relative_altitude_m=10.0 + i, speed_m_s=8.0, is_fly_through=True, acceptance_radius_m=1.0,
            vehicle_action=MissionItem.VehicleAction.NONE))
    return items


async def _first(stream):
    async for value in stream:
        return value


async def _fly_to_finish(mission, timeout_s: float = 20.0) -> list[tuple[int, int]]:
    seen: list[tuple[int, int]] = []

    async def watch() -> None:
        async for p in mission.subscribe_mission_progress():
            seen.append((p.current, p.total))
            if p.total and p.current == p.total:
                return

    await asyncio.wait_for(watch(), timeout_s)
    return seen


async def test_connects_healthy_with_home_and_autopilot_version() -> None:
    async with SimFleet(n=1, speedup=10.0, seed=1) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        tel = TelemetryAsync(system)
        home = await asyncio.wait_for(_first(tel.subscribe_home()), 10.0)
        st = fleet.status(1)
        assert math.isclose(home.latitude_deg, st.lat_deg, abs_tol=1e-6)
        assert math.isclose(home.longitude_deg, st.lon_deg, abs_tol=1e-6)
        assert await asyncio.wait_for(_first(tel.subscribe_armed()), 5.0) is False
        health = await asyncio.wait_for(_first(tel.subscribe_health()), 5.0)
        assert health.is_armable and health.is_global_position_ok and health.is_home_position_ok
        assert (await asyncio.wait_for(_first(tel.subscribe_battery()), 5.0)).remaining_percent > 90


async def test_mission_plugin_upload_fly_and_download_equals_upload() -> None:
    async with SimFleet(n=1, speedup=20.0, seed=2) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        items = _plan_items(st.lat_deg, st.lon_deg)
        mission, action = MissionAsync(system), ActionAsync(system)
        await mission.upload_mission(MissionPlan(items))
        await action.arm()
        await action.takeoff()
        await mission.start_mission()
        seen = await _fly_to_finish(mission)
        assert seen[-1] == (len(items), len(items))
        assert [c for c, _ in seen] == sorted(c for c, _ in seen)  # progress never goes back
        assert await mission.is_mission_finished()
        last = items[-1]
        st = fleet.status(1)
        assert math.isclose(st.lat_deg, last.latitude_deg, abs_tol=2e-5)
        assert math.isclose(st.relative_alt_m, last.relative_altitude_m, abs_tol=1.0)
        down = (await mission.download_mission()).mission_items
        assert len(down) == len(items)
        for a, b in zip(items, down):
            assert math.isclose(a.latitude_deg, b.latitude_deg, abs_tol=1e-7)
            assert math.isclose(a.longitude_deg, b.longitude_deg, abs_tol=1e-7)
            assert math.isclose(a.relative_altitude_m, b.relative_altitude_m, abs_tol=1e-3)
            assert math.isclose(a.speed_m_s, b.speed_m_s, abs_tol=1e-3)


def _raw(seq: int, lat: float, lon: float, alt: float, command: int = 16, frame: int = 6) -> RawItem:
    return RawItem(seq, frame, command, 1 if seq == 0 else 0, 1, 0.0, 1.0, 0.0, float("nan"),
                   round(lat * 1e7), round(lon * 1e7), alt, 0)


async def test_mission_raw_upload_download_and_fly_with_takeoff_and_land() -> None:
    async with SimFleet(n=1, speedup=20.0, seed=3) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        raw = MissionRawAsync(system)
        items = [
            _raw(0, st.lat_deg, st.lon_deg, 8.0, command=22),
            _raw(1, st.lat_deg + 0.0003, st.lon_deg, 8.0),
            _raw(2, st.lat_deg + 0.0003, st.lon_deg + 0.0003, 8.0),
            _raw(3, st.lat_deg, st.lon_deg + 0.0003, 0.0, command=21),
        ]
        await raw.upload_mission(items)
        down = await raw.download_mission()
        assert [(d.seq, d.command, d.frame, d.x, d.y) for d in down] == \
            [(i.seq, i.command, i.frame, i.x, i.y) for i in items]
        assert all(math.isclose(d.z, i.z, abs_tol=1e-4) for d, i in zip(down, items))
        await ActionAsync(system).arm()
        await raw.start_mission()

        async def landed() -> None:
            while fleet.status(1).armed or fleet.status(1).mission_state != 5:
                await asyncio.sleep(0.05)

        await asyncio.wait_for(landed(), 20.0)
        st2 = fleet.status(1)
        assert not st2.in_air
        assert math.isclose(st2.lon_deg, st.lon_deg + 0.0003, abs_tol=2e-5)


def _qgc_plan(lat: float, lon: float, amsl: float) -> dict:
    def item(seq: int, command: int, frame: int, params: list) -> dict:
        return {"type": "SimpleItem", "autoContinue": True, "command": command, "doJumpId": seq + 1,
                "frame": frame, "params": params}
    return {
        "fileType": "Plan", "version": 1, "groundStation": "MARS test",
        "mission": {
            "version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 10, "hoverSpeed": 5,
            "plannedHomePosition": [lat, lon, amsl],
            "items": [
                item(0, 22, 3, [0, 0, 0, None, lat, lon, 10]),
                item(1, 16, 3, [0, 0, 0, None, lat + 0.0002, lon, 10]),
                item(2, 16, 3, [0, 0, 0, None, lat + 0.0002, lon + 0.0002, 12]),
                item(3, 20, 2, [0, 0, 0, 0, 0, 0, 0]),
            ],
        },
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


async def test_import_qgroundcontrol_plan_and_fly_it(tmp_path: Path) -> None:
    async with SimFleet(n=1, speedup=25.0, seed=4) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        path = tmp_path / "survey.plan"
        path.write_text(json.dumps(_qgc_plan(st.lat_deg, st.lon_deg, st.alt_m)), encoding="utf-8")
        raw = MissionRawAsync(system)
        imported = await raw.import_qgroundcontrol_mission(str(path))
        assert [i.command for i in imported.mission_items] == [22, 16, 16, 20]
        await raw.upload_mission(imported.mission_items)
        await ActionAsync(system).arm()
        await raw.start_mission()

        reached_far = False

        def far() -> bool:
            s = fleet.status(1)
            return s.relative_alt_m > 11.0 and s.lon_deg > st.lon_deg + 0.00015

        async def back_home() -> None:
            nonlocal reached_far
            while True:
                s = fleet.status(1)
                reached_far = reached_far or far()
                if reached_far and not s.armed:
                    return
                await asyncio.sleep(0.02)

        await asyncio.wait_for(back_home(), 25.0)
        end = fleet.status(1)
        assert math.isclose(end.lat_deg, st.lat_deg, abs_tol=2e-5)  # RTL brought it home
        assert math.isclose(end.lon_deg, st.lon_deg, abs_tol=2e-5)


async def test_upload_succeeds_with_20_percent_loss_each_way() -> None:
    faults = LinkFaults(loss=0.2)
    async with SimFleet(n=1, speedup=10.0, seed=5, faults=faults) as fleet, \
            mavsdk_gcs(fleet, timeout_s=25.0) as (_, [system]):
        st = fleet.status(1)
        items = _plan_items(st.lat_deg, st.lon_deg, n=8, step_deg=0.0001)
        mission = MissionAsync(system)
        await mission.upload_mission(MissionPlan(items))
        assert fleet.status(1).mission_count >= len(items)  # the Mission plugin adds speed items
        dropped = (fleet._in.dropped, fleet._out.dropped)
        fleet.set_faults(LinkFaults())  # MAVSDK's download gives up after 5 tries per item: verify cleanly
        down = (await mission.download_mission()).mission_items
        assert [round(d.latitude_deg, 7) for d in down] == [round(i.latitude_deg, 7) for i in items]
        assert dropped[0] > 0 and dropped[1] > 0


async def test_ardupilot_flavour_flies_a_mission_raw_with_home_at_seq_0() -> None:
    async with SimFleet(n=1, speedup=20.0, seed=6, flavour="ardupilot") as fleet, \
            mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        lat, lon = st.lat_deg, st.lon_deg
        items = [_raw(0, lat, lon, 0.0, frame=0), _raw(1, lat, lon, 10.0, command=22),
                 _raw(2, lat + 0.0003, lon, 10.0), _raw(3, lat + 0.0003, lon + 0.0003, 10.0), _raw(4, 0, 0, 0, 20)]
        raw = MissionRawAsync(system)
        await raw.upload_mission(items)
        down = await raw.download_mission()
        assert [(d.seq, d.command, d.frame) for d in down] == [(i.seq, i.command, i.frame) for i in items]
        await ActionAsync(system).arm()
        await raw.start_mission()
        seen = await _fly_to_finish(raw)
        assert seen[0][0] >= 1 and seen[-1] == (5, 5)  # execution starts after the home item

        async def landed() -> None:
            while fleet.status(1).armed:
                await asyncio.sleep(0.05)

        await asyncio.wait_for(landed(), 20)
        end = fleet.status(1)
        assert math.isclose(end.lat_deg, lat, abs_tol=2e-5) and math.isclose(end.lon_deg, lon, abs_tol=2e-5)


async def test_guided_goto_then_return_to_launch() -> None:
    async with SimFleet(n=1, speedup=20.0, seed=7) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        action = ActionAsync(system)
        await action.set_takeoff_altitude(12.0)
        await action.arm()
        await action.takeoff()

        async def until(pred, timeout_s: float = 15.0) -> None:  # type: ignore[no-untyped-def]
            async def loop() -> None:
                while not pred(fleet.status(1)):
                    await asyncio.sleep(0.02)
            await asyncio.wait_for(loop(), timeout_s)

        await until(lambda s: abs(s.relative_alt_m - 12.0) < 0.3)
        target = (st.lat_deg + 0.0004, st.lon_deg - 0.0003)
        await action.goto_location(target[0], target[1], st.alt_m + 15.0, float("nan"))
        await until(lambda s: abs(s.lat_deg - target[0]) < 1e-6 and abs(s.lon_deg - target[1]) < 1e-6
                    and abs(s.relative_alt_m - 15.0) < 0.3)
        await action.return_to_launch()
        await until(lambda s: not s.armed, 25.0)
        end = fleet.status(1)
        assert math.isclose(end.lat_deg, st.lat_deg, abs_tol=2e-6) and math.isclose(end.lon_deg, st.lon_deg, abs_tol=2e-6)


async def test_pause_set_current_and_resume_a_mission() -> None:
    async with SimFleet(n=1, speedup=10.0, seed=8) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        items = _plan_items(st.lat_deg, st.lon_deg, n=5, step_deg=0.0003)
        mission, action = MissionAsync(system), ActionAsync(system)
        await mission.upload_mission(MissionPlan(items))
        await action.arm()
        await mission.start_mission()

        async def until(pred, timeout_s: float = 15.0) -> None:  # type: ignore[no-untyped-def]
            async def loop() -> None:
                while not pred(fleet.status(1)):
                    await asyncio.sleep(0.02)
            await asyncio.wait_for(loop(), timeout_s)

        await until(lambda s: s.in_air and s.relative_alt_m > 5.0)
        await mission.pause_mission()
        await until(lambda s: s.mode == "hold" and s.mission_state == 4)
        paused_at = fleet.status(1)
        await asyncio.sleep(0.5)
        moved = fleet.status(1)
        assert abs(moved.lat_deg - paused_at.lat_deg) < 2e-5  # it holds (after braking)
        await mission.set_current_mission_item(3)
        await mission.start_mission()
        seen = await _fly_to_finish(mission)
        assert seen[-1] == (5, 5) and all(c >= 3 for c, _ in seen)
        end = fleet.status(1)
        assert math.isclose(end.lat_deg, items[-1].latitude_deg, abs_tol=2e-5)
