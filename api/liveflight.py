"""Simulated drones in real time, for ``live``-paced simulated missions without vehicles.

In ``live`` pacing nothing waits for the person: every drone flies its leg one cell per ``cell_size_m /
cruise_speed_m_s`` seconds (divided by ``speedup``), reads each cell it enters from the mission's environment
(reading number ``k`` of the mission draws the environment's ``k``-th noise, as in the turn), and each reading is
applied and re-planned the moment it arrives. A drone finishes the leg it is flying before it takes the newest plan's leg
("re-planned at the end of each leg"). The flight is a background task of the service; it stops when the
mission ends and pauses while the mission is paused.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import TYPE_CHECKING

from api.errors import MissionOverError
from mission import DroneMoved, Event, EventError, Reading
from mission.scenario import Cell

if TYPE_CHECKING:
    from api.service import MissionRuntime

log = logging.getLogger(__name__)


def cell_time_s(runtime: MissionRuntime, speedup: float) -> float:
    """Seconds a simulated drone takes per cell."""
    cfg = runtime.config
    return cfg.grid.cell_size_m / cfg.cruise_speed_m_s / speedup


async def fly(runtime: MissionRuntime, *, speedup: float = 1.0) -> None:
    """Fly the mission's drones until it ends (run as a task; cancel it to stop)."""
    environment = runtime.environment
    assert environment is not None
    flying: dict[int, list[Cell]] = {}
    period = cell_time_s(runtime, speedup)
    while not runtime.state.ended:
        await asyncio.sleep(period)
        state = runtime.state
        if state.paused or state.ended:
            continue
        t_s = time.time()
        index = state.readings
        batch: list[Event] = []
        for sid in sorted(state.drones):
            if not flying.get(sid):  # the leg is done: take the newest plan's
                flying[sid] = list(state.vehicles[sid].leg) if sid in state.vehicles else []
            if not flying[sid]:
                continue
            r, c = flying[sid].pop(0)
            batch.append(DroneMoved(t_s, sid, r, c))
            batch.append(Reading(t_s, r, c, environment.read(r, c, index), source="sim", system_id=sid))
            index += 1
        if not batch:
            continue
        try:
            await runtime.submit(batch, plan="legs")
        except MissionOverError:
            return
        except EventError:  # the person ended or reshaped the mission between our look and our submit
            log.debug("mission %s: simulated flight step refused", runtime.mission_id, exc_info=True)


class LiveFlights:
    """The simulated live flights of a service's missions, one background task each (the base of
    :class:`api.service.MissionService`)."""

    drone_source: str
    live_speedup: float

    def __init__(self) -> None:
        self._flights: dict[str, asyncio.Task[None]] = {}

    def _start_flight(self, runtime: MissionRuntime) -> None:
        """Live pacing, simulated drones, a scenario: fly the drones in real time (see :mod:`api.liveflight`)."""
        cfg = runtime.config
        if (cfg.pacing != "live" or self.drone_source != "simulated" or cfg.scenario is None or runtime.state.ended
                or runtime.mission_id in self._flights):
            return
        task = asyncio.create_task(fly(runtime, speedup=self.live_speedup), name=f"flight-{runtime.mission_id}")
        self._flights[runtime.mission_id] = task
        task.add_done_callback(lambda t: self._flight_done(runtime.mission_id, t))

    def _stop_flight(self, mission_id: str) -> None:
        task = self._flights.pop(mission_id, None)
        if task is not None:
            task.cancel()

    def _flight_done(self, mission_id: str, task: asyncio.Task[None]) -> None:
        self._flights.pop(mission_id, None)
        if not task.cancelled() and task.exception() is not None:
            log.error("mission %s: simulated flight stopped: %r", mission_id, task.exception())

    async def stop(self) -> None:
        """Stop the background flights (the lifespan calls this at shut-down)."""
        tasks = list(self._flights.values())
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
