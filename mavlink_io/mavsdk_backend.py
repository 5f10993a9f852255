"""The :class:`~mavlink_io.client.VehicleClient` interface through MAVSDK (PyPI ``mavsdk`` 4.x, a ctypes binding
of the C++ library; its blocking calls run in the default executor via ``mavsdk.asyncio``).

MissionRaw uploads, downloads and clears missions, fences and rally points; Action arms and takes off (with
``set_takeoff_altitude``); MissionRaw starts the mission; Telemetry and MissionRaw progress become events.
Differences from our own client, by design of MAVSDK: it identifies as system 245 component 190, it needs the
vehicle's ``AUTOPILOT_VERSION`` with the mission-int capability, and it has no view of the private dialect, so
``MARS_DETECTION`` readings are not delivered by this backend (use ``--backend ours`` for detections).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import AsyncIterator, Callable, Coroutine, Sequence
from typing import Any, TypeVar

from mavsdk import log_subscribe as mavsdk_log_subscribe
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.mission_raw import MissionItem as RawItem
from mavsdk.plugins.mission_raw import MissionRawError

from mavlink_io import codec
from mavlink_io.client import VehicleClient, compare, split_by_type
from mavlink_io.errors import BackendError, VehicleNotFoundError
from mavlink_io.items import MissionItem, MissionType
from mavlink_io.telemetry import MissionProgress
from mavlink_io.urls import parse_url
from mission.events import BatteryStatus, DroneMoved, Event, ItemReached, LinkStateChanged
from mission.grid import Grid

log = logging.getLogger(__name__)
#: MAVSDK's own levels (debug, info, warn, error) as Python's: its warnings ("vehicle type changed", "ignoring
#: unknown message") are routine on a working link, so only its errors reach a default (-v-less) run.
_LEVELS = {0: logging.DEBUG, 1: logging.INFO, 2: logging.INFO, 3: logging.WARNING}
_logs_routed = False


def _route_mavsdk_logs() -> None:
    """Send MAVSDK's log lines to :mod:`logging` (``-v`` shows them) instead of straight to stderr."""
    global _logs_routed
    if _logs_routed:
        return

    def forward(level: Any, message: str, file: str | None, line: int) -> bool:
        log.log(_LEVELS.get(int(level), logging.WARNING), "%s", message)
        return True  # handled: MAVSDK prints nothing itself

    mavsdk_log_subscribe(forward)
    _logs_routed = True


def to_raw(item: MissionItem) -> RawItem:
    return RawItem(seq=item.seq, frame=int(item.frame), command=int(item.command), current=int(item.current),
                   autocontinue=int(item.autocontinue), param1=item.param1, param2=item.param2,
                   param3=item.param3, param4=item.param4, x=codec.deg_to_e7(item.lat_deg),
                   y=codec.deg_to_e7(item.lon_deg), z=item.alt_m, mission_type=int(item.mission_type))


def from_raw(raw: Any) -> MissionItem:
    return MissionItem(seq=int(raw.seq), command=int(raw.command), frame=int(raw.frame), current=bool(raw.current),
                       autocontinue=bool(raw.autocontinue), param1=float(raw.param1), param2=float(raw.param2),
                       param3=float(raw.param3), param4=float(raw.param4), lat_deg=codec.e7_to_deg(raw.x),
                       lon_deg=codec.e7_to_deg(raw.y), alt_m=float(raw.z), mission_type=int(raw.mission_type))


def _with_one_current(items: list[MissionItem]) -> list[MissionItem]:
    """MissionRaw insists on exactly one item with ``current`` set."""
    if not items or sum(1 for it in items if it.current) == 1:
        return items
    from dataclasses import replace

    return [replace(it, current=i == 0) for i, it in enumerate(items)]


class MavsdkClient(VehicleClient):
    def __init__(self, mavsdk: Mavsdk, system: Any, system_id: int, *, owns_mavsdk: bool = True) -> None:
        self._mavsdk = mavsdk
        self._owns_mavsdk = owns_mavsdk
        self.system = system
        self.system_id = system_id
        self.mission_raw = MissionRawAsync(system)
        self.action = ActionAsync(system)
        self._telemetry = TelemetryAsync(system)
        self.ardupilot = False
        self._mission_count = 0  # items of the last mission uploaded through this client

    @classmethod
    async def connect(cls, url: str, *, system_id: int | None = None, timeout_s: float = 10.0) -> MavsdkClient:
        url = str(parse_url(url))  # the same URL rules as our own link, in MAVSDK's own form
        _route_mavsdk_logs()
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await mavsdk.add_any_connection(url)
            loop = asyncio.get_running_loop()
            deadline = loop.time() + timeout_s
            while True:
                remaining = deadline - loop.time()
                if remaining <= 0:
                    raise VehicleNotFoundError(system_id, timeout_s)
                system = await mavsdk.first_autopilot(timeout_s=min(remaining, 1.0))
                if system is not None:
                    sysid = await system.get_system_id()
                    if system_id is None or sysid == system_id:
                        break
                    for other in await mavsdk.get_systems():
                        if await other.get_system_id() == system_id:
                            system, sysid = other, system_id
                            break
                    else:
                        await asyncio.sleep(0.1)
                        continue
                    break
            client = cls(mavsdk, system, sysid)
            client.ardupilot = "ARDU" in str(await system.autopilot_type()).upper()
            return client
        except BaseException:
            mavsdk.destroy()
            raise

    @classmethod
    async def connect_many(cls, url: str, system_ids: Sequence[int], *,
                           timeout_s: float = 10.0) -> tuple[Mavsdk, list[MavsdkClient]]:
        """One MAVSDK instance, one client per vehicle in ``system_ids``; destroy the instance when done
        (``mavsdk.destroy()``; the clients do not own it)."""
        url = str(parse_url(url))
        _route_mavsdk_logs()
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await mavsdk.add_any_connection(url)
            loop = asyncio.get_running_loop()
            deadline = loop.time() + timeout_s
            found: dict[int, Any] = {}
            while len(found) < len(system_ids):
                if loop.time() > deadline:
                    missing = sorted(set(system_ids) - set(found))
                    raise VehicleNotFoundError(missing[0], timeout_s)
                for system in await mavsdk.get_systems():
                    sysid = await system.get_system_id()
                    if sysid in system_ids and await system.has_autopilot():
                        found[sysid] = system
                await asyncio.sleep(0.1)
            return mavsdk, [cls(mavsdk, found[s], s, owns_mavsdk=False) for s in system_ids]
        except BaseException:
            mavsdk.destroy()
            raise

    async def _call(self, operation: str, coro: Any) -> Any:
        try:
            return await coro
        except MissionRawError as exc:
            raise BackendError(operation, exc.result.name) from exc
        except Exception as exc:  # Action/Telemetry errors carry their result name in str()
            if type(exc).__name__.endswith("Error") and hasattr(exc, "result"):
                raise BackendError(operation, getattr(exc.result, "name", str(exc.result))) from exc
            raise

    async def upload(self, items: Sequence[MissionItem], *, verify: bool = True) -> None:
        groups = split_by_type(items) or {int(MissionType.MISSION): []}
        for mission_type, lst in groups.items():
            raw = [to_raw(it) for it in _with_one_current(lst)]
            if mission_type == MissionType.MISSION:
                await self._call("upload", self.mission_raw.upload_mission(raw))
                self._mission_count = len(raw)
            elif mission_type == MissionType.FENCE:
                await self._call("upload fence", self.mission_raw.upload_geofence(raw))
            else:
                await self._call("upload rally", self.mission_raw.upload_rally_points(raw))
            if verify:
                compare(lst, await self.download(mission_type), skip_home=self.ardupilot, mission_type=mission_type)

    async def download(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
        fetch = {MissionType.MISSION: self.mission_raw.download_mission,
                 MissionType.FENCE: self.mission_raw.download_geofence,
                 MissionType.RALLY: self.mission_raw.download_rallypoints}[MissionType(mission_type)]
        raw = await self._call("download", fetch())
        return [from_raw(r) for r in raw]

    async def clear(self, mission_type: int = MissionType.ALL) -> None:
        if mission_type not in (MissionType.ALL, MissionType.MISSION):
            raise BackendError("clear", "UNSUPPORTED", "MAVSDK's MissionRaw clears all types at once")
        await self._call("clear", self.mission_raw.clear_mission())

    async def arm(self) -> None:
        await self._call("arm", self.action.arm())

    async def takeoff(self, alt_m: float) -> None:
        await self._call("takeoff", self.action.set_takeoff_altitude(alt_m))
        await self._call("takeoff", self.action.takeoff())

    async def start_mission(self) -> None:
        await self._call("start mission", self.mission_raw.start_mission())

    async def mission_progress(self) -> AsyncIterator[MissionProgress]:
        async for p in self.mission_raw.subscribe_mission_progress():
            # MissionRaw's total is the size of its last transfer of any type (after a verified upload, the
            # rally list's): the mission uploaded here is the one being flown
            current, total = int(p.current), self._mission_count or int(p.total)
            yield MissionProgress(current, total, total > 0 and current >= total)

    async def telemetry(self, grid: Grid | None = None) -> AsyncIterator[Event]:
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[Event] = asyncio.Queue()
        sysid = self.system_id
        last_cell: list[tuple[int, int] | None] = [None]

        async def positions() -> None:
            async for pos in self._telemetry.subscribe_position():
                if grid is None or math.isnan(pos.latitude_deg):
                    continue
                cell = grid.cell_of(pos.latitude_deg, pos.longitude_deg)
                if cell is not None and cell != last_cell[0]:
                    queue.put_nowait(DroneMoved(loop.time(), sysid, cell[0], cell[1]))
                last_cell[0] = cell

        async def batteries() -> None:
            async for bat in self._telemetry.subscribe_battery():
                queue.put_nowait(BatteryStatus(loop.time(), sysid, float(bat.remaining_percent),
                                               float(bat.voltage_v)))

        async def progress() -> None:
            last = -1
            async for p in self.mission_progress():
                # MissionRaw reports the current item; the one before it has been reached.
                if p.seq - 1 > last:
                    last = p.seq - 1
                    queue.put_nowait(ItemReached(loop.time(), sysid, last))

        async def links() -> None:
            async for connected in self.system.is_connected_state():
                queue.put_nowait(LinkStateChanged(loop.time(), sysid, "connected" if connected else "lost"))

        async for event in _drain(queue, (positions, batteries, progress, links)):
            yield event

    watches_flight = True

    async def flight_stops(self, mission: Sequence[MissionItem]) -> AsyncIterator[str]:
        """Disarm and landing from MAVSDK's telemetry (:class:`mavlink_io.preflight.FlightWatch`); MAVSDK
        reports no fence breach, so that one is not watched here."""
        from mavlink_io.preflight import FlightWatch

        watch = FlightWatch(mission)
        queue: asyncio.Queue[str] = asyncio.Queue()
        landed = {"IN_AIR": 2, "ON_GROUND": 1, "LANDING": 4, "TAKING_OFF": 3}

        async def armed() -> None:
            async for value in self._telemetry.subscribe_armed():
                if (why := watch.on_armed(bool(value))) is not None:
                    queue.put_nowait(why)

        async def landing() -> None:
            async for state in self._telemetry.subscribe_landed_state():
                if (why := watch.on_landed_state(landed.get(getattr(state, "name", ""), 0))) is not None:
                    queue.put_nowait(why)

        async def progress() -> None:
            async for p in self.mission_progress():
                watch.on_current(p.seq, complete=p.complete)

        async for why in _drain(queue, (armed, landing, progress)):
            yield why

    async def status_texts(self) -> AsyncIterator[str]:
        async for st in self._telemetry.subscribe_status_text():
            if getattr(st.type, "name", "") in ("WARNING", "ERROR", "CRITICAL", "ALERT", "EMERGENCY"):
                yield str(st.text)

    async def home(self) -> tuple[float, float, float] | None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 6.0  # a vehicle may send HOME_POSITION only every 5 s
        while (left := deadline - loop.time()) > 0:
            try:
                h = await asyncio.wait_for(self._telemetry.home(), left)
            except TimeoutError:
                return None
            except Exception:  # noqa: BLE001 - MAVSDK not ready for it yet: ask again
                await asyncio.sleep(0.2)
                continue
            if not math.isnan(h.latitude_deg):
                return float(h.latitude_deg), float(h.longitude_deg), float(h.absolute_altitude_m)
            await asyncio.sleep(0.2)
        return None

    @property
    def is_ardupilot(self) -> bool:
        return self.ardupilot

    async def close(self) -> None:
        for plugin in (self.mission_raw, self.action, self._telemetry):
            with contextlib.suppress(Exception):
                plugin.destroy()
        if self._owns_mavsdk:
            self._mavsdk.destroy()


T = TypeVar("T")


async def _drain(queue: asyncio.Queue[T],
                 producers: Sequence[Callable[[], Coroutine[Any, Any, None]]]) -> AsyncIterator[T]:
    """Run ``producers`` (each fills ``queue``) and yield what they put, until the consumer stops."""
    tasks = [asyncio.create_task(f()) for f in producers]
    try:
        while True:
            yield await queue.get()
    finally:
        for t in tasks:
            t.cancel()
        for t in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
