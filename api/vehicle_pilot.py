"""The vehicle adapter's pilot: flies one :class:`~api.vehicle_control.Leg` with one vehicle over MAVLink.

Arm and take off (the first time, and after a reboot), upload the rest of the leg with the search area's fence,
verify it by download, start it until the vehicle shows it flies it; after a loss or a reboot, wait for the
vehicle to be back and do it again. What the vehicle reports reaches the leg through
:class:`~api.vehicle_control.TurnControl` (in :mod:`api.vehicles`); the pilot only waits for it.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from api.vehicle_control import Leg, LegState
from api.vehicle_standing import VehicleStanding
from mavlink_io.client import MavlinkClient
from mavlink_io.telemetry import Position
from mavlink_io.command import ArduCopterMode, Px4Mode
from mavlink_io.enums import MavCmd, MavFrame
from mavlink_io.errors import CommandRejectedError, MavlinkIoError
from mavlink_io.geofence import area_fence_items
from mavlink_io.link import Link, LinkState, Subscription
from mavlink_io.telemetry import OBSERVED_TYPES, MissionStatusIn, TelemetryIn
from mavlink_io.waypoints import Flavour, Home, leg_mission
from mission import LinkStateChanged
from mission.config import MissionConfig
from mission.scenario import Cell

if TYPE_CHECKING:
    from api.vehicle_mission import MissionLink
    from api.vehicles import VehicleAdapter

log = logging.getLogger(__name__)


def now_s() -> float:
    return time.time()


class VehicleUnavailable(Exception):
    """A vehicle that cannot fly legs now (it refuses to arm, e.g. on a low battery): it is released from the
    mission's turns until it reboots or reconnects."""

    def __init__(self, system_id: int, reason: str) -> None:
        super().__init__(f"vehicle {system_id} cannot fly: {reason}")
        self.system_id = system_id
        self.reason = reason


class Drone:
    """One vehicle on one link, flying for mission drone ``drone_id``; its messages become observations (in
    ``tel``) queued for the adapter's reader."""

    def __init__(self, adapter: VehicleAdapter, link: Link, system_id: int, drone_id: int) -> None:
        self.adapter = adapter
        self.link = link
        self.system_id = system_id
        self.drone_id = drone_id
        self.client = MavlinkClient(link, link.vehicles[system_id], owns_link=False, timeouts=adapter.timeouts,
                                    command_timeout_s=adapter.command_timeout_s)
        self.tel = TelemetryIn(link.codec.mav)
        self.sub: Subscription = link.add_handler(self._observe, system_id=system_id, types=OBSERVED_TYPES)
        self.mission: MissionLink | None = None
        self.leg: Leg | None = None
        self.task: asyncio.Task[None] | None = None
        self.status = VehicleStanding()
        self.changed = asyncio.Event()  # something about this vehicle or its leg changed: waits look again
        self.current_at = 0.0  # loop time of the last MISSION_CURRENT
        self.current: MissionStatusIn | None = None
        self.received = self.processed = 0  # messages observed by the link / handled by the adapter's reader

    def _observe(self, msg: Any) -> None:
        """Called by the link for each message of this vehicle: its observation goes to the adapter's reader."""
        try:
            obs = self.tel.observe(msg, now_s())
        except Exception:  # one bad message must not stop the link
            log.exception("vehicle %d: cannot read a message", self.system_id)
            return
        self.received += 1
        self.adapter.observed(self, obs)

    @property
    def link_state(self) -> LinkState:
        return self.link.vehicles[self.system_id].state

    @property
    def online(self) -> bool:
        return self.link_state in (LinkState.CONNECTED, LinkState.RECONNECTED)

    @property
    def armed(self) -> bool:
        return self.link.vehicles[self.system_id].armed

    def airborne(self, alt_m: float) -> bool:
        pos = self.tel.positions.get(self.system_id)
        return bool(self.armed and pos is not None and pos.relative_alt_m > min(2.0, alt_m / 2))

    def fly(self, leg: Leg, pilot: Pilot) -> None:
        """Fly ``leg`` from now on (a leg in progress is abandoned)."""
        self.stop()
        self.leg = leg
        self.task = asyncio.create_task(pilot.fly(self, leg), name=f"mars-fly-{self.system_id}")

    def flying(self, leg: Leg) -> bool:
        """Whether a task of this vehicle flies ``leg`` now."""
        return self.leg is leg and self.task is not None and not self.task.done()

    def stop(self) -> None:
        if self.task is not None and not self.task.done():
            self.task.cancel()
        self.task = None

    @property
    def interrupted(self) -> bool:
        return self.status.interrupted

    def poke(self) -> None:
        self.changed.set()

    async def until(self, ready: Callable[[], bool], timeout_s: float | None = None) -> None:
        """Until ``ready()`` (looked at after each :meth:`poke`); ``TimeoutError`` after ``timeout_s``."""
        loop = asyncio.get_running_loop()
        deadline = None if timeout_s is None else loop.time() + timeout_s
        while not ready():
            self.changed.clear()
            remaining = None if deadline is None else deadline - loop.time()
            if remaining is not None and remaining <= 0:
                raise TimeoutError
            try:
                await asyncio.wait_for(self.changed.wait(), remaining)
            except TimeoutError:
                if not ready():
                    raise


class Pilot:
    """Executes ``FlyLeg`` for the adapter (its timeouts, hold time and counters)."""

    def __init__(self, adapter: VehicleAdapter) -> None:
        self.adapter = adapter

    async def fly(self, d: Drone, leg: Leg) -> None:
        """Upload, verify and start the rest of ``leg`` until nothing of it is left to fly (or the turn stops
        waiting for it); after a loss or a reboot, wait for the vehicle and do it again."""
        m = d.mission
        assert m is not None
        a = self.adapter
        cfg = m.runtime.config
        while leg.open:
            try:
                if d.interrupted or not d.online:
                    only_lost = d.status.only_lost
                    await self._wait_back(d)
                    if not leg.open:  # finished while out of contact
                        break
                    if only_lost and d.status.only_lost and self._flies_on(d, leg):
                        # it kept flying this upload while out of contact: uploading the rest again would only
                        # stop and restart it mid-leg (the person sees its path unchanged)
                        d.status.attempt()
                        log.info("vehicle %d is back and still flies its leg (item %d): not uploaded again",
                                 d.system_id, d.current.seq if d.current else -1)
                        await d.until(lambda: not leg.open or d.interrupted)
                        continue
                d.status.attempt()
                leg.retry()  # until the next upload is verified, nothing the vehicle says is about it
                await self._ensure_airborne(d, cfg.survey_alt_m)
                if leg.resumed and leg.uploads == 0:
                    await self._settle(d, since=0.0)
                    here = d.tel.cell_of(d.system_id)
                    if leg.open and leg.skip_to(here, d.current.seq if d.current else None, now_s()):
                        log.info("vehicle %d is over %s: resuming its leg after it", d.system_id, here)
                if not leg.open:
                    break
                if not leg.rest:
                    a.apply(m, m.control.flown(leg))
                    break
                items = self._leg_items(d, m, leg.rest)
                leg.begin_upload(next(i for i, it in enumerate(items)
                                      if it.command == MavCmd.NAV_WAYPOINT and it.frame == MavFrame.GLOBAL_RELATIVE_ALT),
                                 len(items))
                t0 = asyncio.get_running_loop().time()
                await d.client.upload([*items, *_fence(cfg)], verify=True)  # the fence goes first
                t1 = asyncio.get_running_loop().time()
                if not leg.open:
                    break
                leg.uploaded()
                a.stats["uploads"] += 1
                await self._start(d, leg)
                log.debug("vehicle %d: leg %s uploaded and verified in %.3f s, started in %.3f s", d.system_id,
                          leg.cells[leg.offset:], t1 - t0, asyncio.get_running_loop().time() - t1)
                if leg.uploads > 1 and m is d.mission:
                    await a.submit(m, [LinkStateChanged(now_s(), d.drone_id, "connected")], plan=None)
                await d.until(lambda: not leg.open or d.interrupted)
            except asyncio.CancelledError:
                raise
            except VehicleUnavailable as exc:
                log.warning("vehicle %d cannot fly (%s): released from its legs until it reboots or reconnects",
                            d.system_id, exc.reason)
                a.apply(m, m.control.cannot_fly(leg, exc.reason))
                return
            except (MavlinkIoError, TimeoutError) as exc:
                a.stats["upload_errors"] += 1
                log.warning("vehicle %d: leg %s: %s; trying again", d.system_id, leg.cells, exc)
                await asyncio.sleep(0.3)

    async def _start(self, d: Drone, leg: Leg) -> None:
        """``MISSION_START`` until the vehicle shows it flies the mission (an acknowledged start is not always a
        start: a vehicle may answer a resent command from its cache without acting on it)."""
        for attempt in range(1, 6):
            if attempt % 2:
                await d.client.start_mission()
            else:  # a different command, which no cache of the last MISSION_START can answer
                ardupilot = d.link.vehicles[d.system_id].is_ardupilot
                await d.client.set_mode(ArduCopterMode.AUTO if ardupilot else Px4Mode.AUTO_MISSION)
            try:
                await d.until(lambda: leg.state is not LegState.STARTING or d.interrupted,
                              self.adapter.start_check_s)
                return
            except TimeoutError:
                log.warning("vehicle %d acknowledged MISSION_START but does not fly the leg (attempt %d)",
                            d.system_id, attempt)
                self.adapter.stats["restarts"] += 1
        raise TimeoutError(f"vehicle {d.system_id} does not start its mission")

    def _leg_items(self, d: Drone, m: MissionLink, cells: Sequence[Cell]) -> list[Any]:
        cfg = m.runtime.config
        pos = d.tel.positions.get(d.system_id)
        if pos is not None:
            home = Home(pos.lat_deg, pos.lon_deg, cfg.grid.origin_alt_m)
        else:
            lat, lon = m.grid.cell_center(*m.runtime.state.drones[d.drone_id])
            home = Home(float(lat), float(lon), cfg.grid.origin_alt_m)
        flavour = Flavour.ARDUPILOT if d.link.vehicles[d.system_id].is_ardupilot else Flavour.PX4
        return leg_mission(m.grid, cells, alt_m=cfg.survey_alt_m, speed_m_s=cfg.cruise_speed_m_s, home=home,
                           flavour=flavour, takeoff=False, end=None, hold_s=self.adapter.hold_s)

    async def _ensure_airborne(self, d: Drone, alt_m: float) -> None:
        if d.airborne(alt_m):
            return
        a = self.adapter
        loop = asyncio.get_running_loop()
        give_up = loop.time() + a.arm_timeout_s
        while True:
            try:
                await d.client.arm()
                break
            except CommandRejectedError as exc:  # e.g. still booting; "battery too low" does not pass
                if loop.time() > give_up:
                    raise VehicleUnavailable(d.system_id, f"it refuses to arm ({exc})") from exc
                await asyncio.sleep(0.3)
        await d.client.takeoff(alt_m)
        deadline = loop.time() + a.takeoff_timeout_s
        while True:
            pos = d.tel.positions.get(d.system_id)
            if pos is not None and pos.relative_alt_m >= alt_m - 1.0:
                return
            if loop.time() > deadline:
                raise TimeoutError(f"vehicle {d.system_id} did not reach {alt_m:g} m in {a.takeoff_timeout_s:g} s")
            if d.interrupted:
                raise TimeoutError(f"vehicle {d.system_id} was interrupted during takeoff")
            await asyncio.sleep(0.05)

    async def _wait_back(self, d: Drone) -> None:
        """Until the vehicle has sent a heartbeat after the interruption and is connected again."""
        loop = asyncio.get_running_loop()
        since = d.status.interrupted_at
        stale = d.tel.positions.get(d.system_id)  # from before it was back
        while True:
            vehicle = d.link.vehicles[d.system_id]
            if d.online and vehicle.last_heartbeat_s > since:
                break
            await asyncio.sleep(0.05)
        await self._settle(d, since, stale)
        log.info("vehicle %d is back after %.1f s", d.system_id, loop.time() - since)

    @staticmethod
    def _flies_on(d: Drone, leg: Leg) -> bool:
        """Whether the vehicle, back after a link loss, still flies ``leg``'s last verified upload: armed, and its
        newest ``MISSION_CURRENT`` (sent after the loss) shows that mission active at one of the leg's waypoints.
        A vehicle that went into a failsafe mode (hold, return) reports its mission paused, and gets the rest of
        the leg uploaded and started again."""
        cur = d.current
        return bool(leg.started and d.armed and cur is not None and d.current_at > d.status.interrupted_at
                    and cur.active and cur.total == leg.n_items and leg.index_of(cur.seq) is not None)

    @staticmethod
    async def _settle(d: Drone, since: float, stale: Position | None = None) -> None:
        """Let the vehicle's mission status (sent after loop time ``since``) and a position newer than ``stale``
        arrive and be handled, in whatever order they come: what the vehicle did while out of contact may have
        finished the leg."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 2.5
        while loop.time() < deadline and (d.current_at <= since
                                          or d.tel.positions.get(d.system_id, stale) is stale):
            await asyncio.sleep(0.05)
        mark = d.received  # everything heard so far (the position's cell included) is handled by the reader
        while d.processed < mark and loop.time() < deadline:
            await asyncio.sleep(0.02)
        await asyncio.sleep(0.05)


def _fence(cfg: MissionConfig) -> tuple[Any, ...]:
    """A search area's geofence (inclusion polygon, no-go exclusions), uploaded with every leg (after a reboot
    the vehicle has lost it); none without an area."""
    return area_fence_items(cfg.area) if cfg.area is not None else ()
