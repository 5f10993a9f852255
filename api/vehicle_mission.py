"""The vehicle adapter's view of one running mission (:class:`MissionLink`): its drones, its turn controller and
the detection seqs its store holds. :mod:`api.vehicles` keeps one per mission it flies."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

from api.vehicle_control import Leg, Phase, TurnControl
from mission import Grid, Reading

if TYPE_CHECKING:
    from api.service import MissionRuntime
    from api.vehicle_pilot import Drone
    from api.vehicles import VehicleAdapter


class MissionLink:
    """The adapter's view of one running mission: its drones, its turn controller and the detections stored."""

    def __init__(self, adapter: VehicleAdapter, runtime: MissionRuntime) -> None:
        self.adapter = adapter
        self.runtime = runtime
        self.mission_id = runtime.mission_id
        self.grid = Grid(runtime.config.grid)
        self.control = TurnControl(runtime.config.pacing, runtime.state.drones, leg_timeout_s=adapter.leg_timeout_s,
                                   stats=adapter.stats)
        self.timer: asyncio.Task[None] | None = None
        self._timed_turn = 0
        #: drone id -> the detection seqs of that drone this mission's store holds (the one de-duplication)
        self.stored: dict[int, set[int]] = {}
        for _, event in runtime.service.store.events(runtime.mission_id):
            if isinstance(event, Reading) and event.source == "mavlink" and event.seq is not None:
                self.stored.setdefault(event.system_id, set()).add(event.seq)

    @property
    def pacing(self) -> str:
        return self.control.pacing

    @property
    def phase(self) -> Phase:
        return self.control.phase

    @property
    def turns(self) -> int:
        return self.control.turns

    @property
    def legs(self) -> dict[int, Leg]:
        return self.control.legs

    def drones(self) -> list[Drone]:
        return [d for d in self.adapter.drones.values() if d.mission is self]
