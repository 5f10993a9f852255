"""The vehicle adapter's detection intake: the one place a ``MARS_DETECTION`` is stored and acknowledged.

A detection is acknowledged only after its reading is durable in the store, or at once when it can never be
stored; a detection (drone, seq) already in the store (:attr:`api.vehicles.MissionLink.stored`, seeded from the
store, so also across a restart) is acknowledged again but not stored again.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
from typing import TYPE_CHECKING

from api.vehicle_pilot import Drone
from mavlink_io.errors import MavlinkIoError
from mavlink_io.telemetry import DetectionIn

if TYPE_CHECKING:
    from api.vehicle_mission import MissionLink
    from api.vehicles import VehicleAdapter

log = logging.getLogger(__name__)

#: Unstorable detections closer together than this form one burst, logged once per reason.
BURST_QUIET_S = 10.0


class DetectionIntake:
    """Detections of ``adapter``'s vehicles into its missions' stores; ``unstorable``: those that can never be
    stored, by reason (acknowledged, counted, shown in ``GET /health``)."""

    def __init__(self, adapter: VehicleAdapter) -> None:
        self.adapter = adapter
        self.unstorable: dict[str, int] = {}
        self._unstorable_at: dict[str, float] = {}

    async def take(self, d: Drone, det: DetectionIn) -> None:
        """The one place a detection is acknowledged: once its reading is durable in the store (or was already),
        or at once when it can never be stored. A reading refused for a passing reason (no vehicle binding yet,
        the store failing) gets no acknowledgement, so the vehicle resends it until it is stored."""
        if det.reading is None:
            self._unstorable(d, det.seq, det.unstorable or "unplaceable")
        else:
            m = d.mission
            if m is None:
                if self._listed(d):
                    return  # listed by a mission not bound yet: not acknowledged, the vehicle resends it
                m = self._ended_home(d)  # a reading resent after its mission ended (a restart between)
                if m is None:
                    self._unstorable(d, det.seq, "no_mission")
                    self._ack(d, det)
                    return
            if m.runtime.owned_by is not None:
                return  # another server writes the mission (a shared store): that server stores and acknowledges
            stored = m.stored.setdefault(d.drone_id, set())
            if det.seq in stored:
                self.adapter.stats["duplicates"] += 1  # stored before (perhaps before a restart): acknowledge again
            else:
                # live: a reading re-plans now; turns: the turn's end plans the guidance on all its readings, and a
                # reading resent after that end re-plans the guidance (planner.turns.input_plan, as a replay does)
                seqs = await self.adapter.submit(m, [dataclasses.replace(det.reading, system_id=d.drone_id)], plan="input")
                if seqs is None:
                    return  # the store failed: no acknowledgement, the vehicle resends
                if not seqs:
                    self._unstorable(d, det.seq, "refused")
                else:
                    stored.add(det.seq)
                    self.adapter.stats["readings"] += 1
        self._ack(d, det)

    def _listed(self, d: Drone) -> bool:
        """Whether a running mission of the service flies drone ``d`` (it may not have been bound to it yet, or
        another server writes it: either way the reading is not this server's to acknowledge now)."""
        return any(not r.state.ended and r.drone_source == "vehicles" and d.drone_id in r.state.drones
                   for r in self.adapter.service.missions())

    def _ended_home(self, d: Drone) -> MissionLink | None:
        """The newest ended mission that flew drone ``d``: a reading it still resends belongs there (stored as a
        late reading, so that what is acknowledged is stored even across a restart after the end)."""
        runtimes = [r for r in self.adapter.service.missions()
                    if r.state.ended and r.drone_source == "vehicles" and d.drone_id in r.state.drones]
        if not runtimes:
            return None
        return self.adapter.mission_of(max(runtimes, key=lambda r: r.state.t_start_s))

    def _unstorable(self, d: Drone, seq: int, reason: str) -> None:
        """Count a detection that can never be stored (it is acknowledged so it is not resent forever); the
        first of each burst per reason is logged."""
        self.unstorable[reason] = self.unstorable.get(reason, 0) + 1
        self.adapter.stats["dropped_readings"] += 1
        now = asyncio.get_running_loop().time()
        last = self._unstorable_at.get(reason)
        self._unstorable_at[reason] = now
        if last is None or now - last > BURST_QUIET_S:
            log.warning("vehicle %d: detection %d can never be stored (%s): acknowledged and dropped; further ones "
                        "in this burst are only counted (GET /api/v1/health)", d.system_id, seq, reason)

    @staticmethod
    def _ack(d: Drone, det: DetectionIn) -> None:
        with contextlib.suppress(MavlinkIoError):
            d.link.send(det.ack)
