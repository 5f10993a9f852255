"""What a running mission shows (its mission, guidance, PMF, vehicles, turn and snapshot views, built by
:mod:`api.views`) and how each change is published on its :class:`~api.hub.Hub`: the base of
:class:`api.service.MissionRuntime`, which keeps the state these are made of.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any, Literal

from api.hub import ALL_CONDITIONS, Client, Hub, encode
from api.plan_view import AlertView, PlanView
from api.views import (
    PATH_CONDITIONS,
    PMF_CONDITIONS,
    CellCentres,
    guidance_view,
    mission_view,
    pmf_view,
    snapshot_view,
    turn_view,
    vehicle_view,
)
from mission import BatteryStatus, DroneMoved, Event, ItemReached, LegAssigned, LinkStateChanged, MissionState, Reading

DroneSource = Literal["simulated", "vehicles"]
#: Stream seq = SEQ_PER_EVENT * (store seq of the last event folded) + a counter: strictly increasing, and it
#: stays so across restarts because the store's seq does.
SEQ_PER_EVENT = 1000
_VEHICLE_EVENTS = (DroneMoved, LegAssigned, ItemReached, BatteryStatus, LinkStateChanged)


class RuntimeViews:
    """The views of one running mission and their publication (the attributes are the runtime's)."""

    mission_id: str
    state: MissionState
    plan: PlanView | None
    centres: CellCentres
    drone_source: DroneSource
    turns_flown: int
    alerts: deque[AlertView]
    hub: Hub
    last_event_seq: int
    owned_by: str | None

    def mission_view(self) -> dict[str, Any]:
        return mission_view(self.state, self.centres, last_event_seq=self.last_event_seq,
                            planner=self.plan.planner if self.plan else "none", drone_source=self.drone_source,
                            written_by=self.owned_by)

    def guidance_view(self) -> dict[str, Any]:
        return guidance_view(self.state, self.plan, self.centres)

    def pmf_view(self) -> dict[str, Any]:
        return pmf_view(self.state)

    def vehicles_view(self) -> list[dict[str, Any]]:
        src = "simulated" if self.drone_source == "simulated" else "vehicle"
        return [vehicle_view(self.state, sid, self.centres, source=src) for sid in sorted(self.state.drones)]

    def turn_view(self) -> dict[str, Any]:
        """The turn phase of a mission whose drones fly here (simulated): always the person's turn."""
        return turn_view(self.state, phase="person", turns_flown=self.turns_flown)

    def snapshot(self, condition: str) -> dict[str, Any]:
        return snapshot_view(condition, self.mission_view(), self.vehicles_view(),
                             self.pmf_view() if condition in PMF_CONDITIONS else None,
                             self.guidance_view(), self.alerts)

    def snapshot_text(self, client: Client, reason: str = "resync") -> str:
        """The wire text of a snapshot for ``client``; marks the client as up to date (no await inside).

        ``reason``: "connect" (a new client), "resume-gap" (``?since=`` could not be served from the history),
        "resync" (the client fell behind, asked for one, or the mission's condition changed).
        """
        client.last_seq = self.hub.last_seq
        data = {"reason": reason, **self.snapshot(client.condition)}
        return encode(self.hub.last_seq, "snapshot", self.mission_id, data)

    def _broadcast(self, before: MissionState, batch: Sequence[Event], replanned: bool) -> None:
        hub = self.hub
        hub.advance(self.last_event_seq * SEQ_PER_EVENT)
        if self.state.condition != before.condition:
            hub.set_condition(self.state.condition)
        # the recommendation first: it is what a headset waits for (arrow and combined)
        if replanned or self.state.ended != before.ended:
            hub.publish("guidance", self.guidance_view(), PATH_CONDITIONS)
        if replanned and self.plan is not None:
            for alert in self.plan.alerts:
                hub.publish("alert", alert.to_dict(), ALL_CONDITIONS)
        if self.state.belief is not before.belief:
            hub.publish("pmf", self.pmf_view(), PMF_CONDITIONS)
        moved = {e.system_id for e in batch if isinstance(e, _VEHICLE_EVENTS)}
        moved |= {sid for sid, status in self.state.vehicles.items() if before.vehicles.get(sid) != status}
        src = "simulated" if self.drone_source == "simulated" else "vehicle"
        for sid in sorted(moved):
            hub.publish("vehicle", vehicle_view(self.state, sid, self.centres, source=src))
        # readings alone change only counters: the pmf message carries them, no mission message is needed
        if (any(not isinstance(e, (*_VEHICLE_EVENTS, Reading)) for e in batch) or self.state.ended != before.ended
                or self.state.paused != before.paused):
            hub.publish("mission", self.mission_view(), ALL_CONDITIONS)
