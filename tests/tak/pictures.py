"""A small mission picture for the TAK tests: a 5 x 9 grid, one drone on its leg, a plan with a path and a pin."""

from __future__ import annotations

import dataclasses
from typing import Any

from api.plan_view import AlertView, PlanView
from api.tak.publish import MissionPicture
from api.views import CellCentres
from mission import (
    BatteryStatus,
    GridSpec,
    LegAssigned,
    MissionConfig,
    MissionCreated,
    Reading,
    apply,
    initial_state,
)
from mission.grid import Grid

GRID = GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=47.397742, origin_lon_deg=8.545594, origin_alt_m=488.0)


def picture(*, battery: float | None = None, plan: PlanView | None = None, **config: Any) -> MissionPicture:
    cfg = MissionConfig(mission_id="m1", grid=GRID, drone_starts=((4, 8),), person_start=(0, 0), **config)
    state = initial_state(MissionCreated(1.0, cfg))
    for event in [Reading(2.0, 2, 3, True, source="http"), Reading(2.0, 2, 3, True, source="http"),
                  Reading(2.0, 0, 1, False, source="http"), LegAssigned(3.0, 1, ((4, 8), (4, 7), (4, 6)))]:
        state = apply(state, event)
    if battery is not None:
        state = apply(state, BatteryStatus(4.0, 1, battery, 12.1))
    if plan is None:
        plan = PlanView(robot_legs={1: ((4, 7), (4, 6))}, path=((0, 1), (1, 1), (2, 1), (2, 2), (2, 3)),
                        actions=("E", "S", "S", "E", "E", "act"), act_cell=(2, 3),
                        explanation=("act at (2, 3): closer to the likely cell",))
    alerts = (AlertView("likely_target", (2, 3), 0.9, "drone 1 read (2, 3) present twice"),)
    grid = Grid(GRID)
    return MissionPicture(state, plan, alerts, grid, CellCentres.of(grid), last_event_seq=9)


def with_state(pic: MissionPicture, **changes: Any) -> MissionPicture:
    return dataclasses.replace(pic, state=dataclasses.replace(pic.state, **changes))
