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

from api.errors import MissionEnded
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
        except MissionEnded:
            return
        except EventError:  # the person ended or reshaped the mission between our look and our submit
            log.debug("mission %s: simulated flight step refused", runtime.mission_id, exc_info=True)
