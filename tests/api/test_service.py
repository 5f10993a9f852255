"""The mission service as a vehicle adapter uses it: submit, plan listeners, and planning failures."""

from __future__ import annotations

import itertools
import time
from pathlib import Path
from typing import Any

import anyio
import pytest

import api.runtime as runtime_module
from api.plan_view import PlanView
from api.service import MissionRuntime, MissionService
from mission import BatteryStatus, EventStore, MissionConfig, Reading, Scenario
from mission.scenario import STUDY_GRID

pytestmark = pytest.mark.anyio


def _config(mission_id: str = "svc") -> MissionConfig:
    return MissionConfig.for_scenario(mission_id, Scenario(grid=STUDY_GRID, targets=((1, 1), (3, 7))))


async def test_plan_listeners_see_every_plan_and_may_submit_in_turn(tmp_path: Path) -> None:
    with EventStore(tmp_path / "s.db") as store:
        service = MissionService(store, drone_source="vehicles")
        seen: list[tuple[str, dict[int, tuple[tuple[int, int], ...]], frozenset[int]]] = []

        async def listener(runtime: MissionRuntime, plan: PlanView, changed: frozenset[int]) -> None:
            seen.append((runtime.mission_id, plan.robot_legs, changed))
            if len(seen) == 2:  # an adapter reporting back from its listener must not deadlock
                await runtime.submit([BatteryStatus(time.time(), 1, 80.0, 15.1)], plan=None)

        service.add_plan_listener(listener)
        runtime = await service.create(_config())
        assert len(seen) == 1 and seen[0][2] == frozenset({1})  # the first leg is a change
        with anyio.fail_after(10):
            await runtime.submit([Reading(time.time(), 0, 1, True, source="http")], plan="legs")
        assert len(seen) == 2 and runtime.state.vehicles[1].battery_pct == 80.0
        # vehicles fly the legs: a person action does not simulate the flight
        await runtime.person_action("E")
        assert runtime.state.readings == 1 and runtime.state.drones[1] == (4, 8)


async def test_a_planning_failure_keeps_the_input_and_the_old_guidance(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    with EventStore(tmp_path / "s.db") as store:
        service = MissionService(store)
        runtime = await service.create(_config())
        before = runtime.guidance_view()
        read = runtime.state.readings  # the round's first drone turn read its legs' cells

        def broken(*_: Any, **__: Any) -> PlanView:
            raise RuntimeError("solver exploded")

        monkeypatch.setattr(runtime_module, "make_plan", broken)
        seqs = await runtime.submit([Reading(time.time(), 2, 2, True, source="http")])
        assert store.last_seq("svc") == seqs[-1]  # stored and applied
        assert runtime.state.readings == read + 1 and runtime.guidance_view() == before
        monkeypatch.undo()
        await runtime.submit([Reading(time.time(), 2, 2, True, source="http")])
        assert runtime.guidance_view() != before  # the next input plans again


async def test_live_pacing_flies_simulated_drones_in_real_time(tmp_path: Path) -> None:
    from mission import DroneMoved

    with EventStore(tmp_path / "s.db") as store:
        service = MissionService(store, live_speedup=100.0)  # 4 m cells at 3 m/s: a cell every 13 ms
        cfg = MissionConfig.for_scenario("live", Scenario(grid=STUDY_GRID, targets=((1, 1), (3, 7))), pacing="live")
        runtime = await service.create(cfg)
        try:
            with anyio.fail_after(20):
                while runtime.state.readings < 9:
                    await anyio.sleep(0.02)
            await runtime.person_action("E")  # the person acts whenever, the drones do not wait for it
        finally:
            await service.stop()
        moves = [e for _, e in store.events("live") if isinstance(e, DroneMoved)]
        cells = [(4, 8)] + [(m.row, m.col) for m in moves]
        assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in itertools.pairwise(cells))  # a cell at a time
        readings = [e for _, e in store.events("live") if isinstance(e, Reading)]
        assert [(r.row, r.col) for r in readings] == cells[1:] and {r.source for r in readings} == {"sim"}
        assert runtime.state.moves == 1
        n = runtime.state.readings
        await anyio.sleep(0.1)
        assert runtime.state.readings == n  # stopped with the service


def _legs_and_markers(store: EventStore, mission_id: str) -> list[str]:
    return [type(e).__name__ for _, e in store.events(mission_id) if type(e).__name__ in ("LegAssigned", "GuidancePlanned")]


async def _turn_flown(runtime: MissionRuntime) -> None:
    """The vehicles' turn as the adapter ends it: the drone over its leg's last cell, then the guidance plan."""
    from mission import DroneMoved, ItemReached

    assert runtime.plan is not None and runtime.plan.kind == "legs"
    r, c = runtime.plan.robot_legs[1][-1]
    await runtime.submit([DroneMoved(time.time(), 1, r, c), ItemReached(time.time(), 1, 3)], plan="guidance")


async def test_a_reading_after_the_turns_end_replans_the_guidance_and_a_restart_serves_the_same(tmp_path: Path) -> None:
    """A vehicle's reading resent after its turn ended: the person's guidance takes it now, no drone turn starts,
    and a restart rebuilds the PMF and the guidance that were served (not a legs plan the person did not ask for)."""
    with EventStore(tmp_path / "s.db") as store:
        runtime = await MissionService(store, drone_source="vehicles").create(_config())
        await _turn_flown(runtime)
        await runtime.submit([Reading(time.time(), 3, 8, False, source="mavlink", system_id=1, seq=5)])
        assert runtime.plan is not None and runtime.plan.kind == "guidance"
        assert _legs_and_markers(store, "svc") == ["LegAssigned", "GuidancePlanned", "GuidancePlanned"]
        served = (runtime.pmf_view(), runtime.guidance_view())
    with EventStore(tmp_path / "s.db") as store:
        service = MissionService(store, drone_source="vehicles")
        await service.start()
        again = service.get("svc")
        assert (again.pmf_view(), again.guidance_view()) == served
        assert _legs_and_markers(store, "svc") == ["LegAssigned", "GuidancePlanned", "GuidancePlanned"]


async def test_a_crash_between_a_late_reading_and_its_plan_plans_the_guidance_not_a_drone_turn(tmp_path: Path) -> None:
    with EventStore(tmp_path / "s.db") as store:
        runtime = await MissionService(store, drone_source="vehicles").create(_config())
        await _turn_flown(runtime)
        store.append_many("svc", [Reading(time.time(), 3, 8, False, source="mavlink", system_id=1, seq=5)])
    with EventStore(tmp_path / "s.db") as store:
        service = MissionService(store, drone_source="vehicles")
        await service.start()
        assert _legs_and_markers(store, "svc") == ["LegAssigned", "GuidancePlanned", "GuidancePlanned"]
        again = service.get("svc")
        assert again.plan is not None and again.plan.kind == "guidance" and again.state.readings == 1
