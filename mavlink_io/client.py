"""One vehicle, one interface: :class:`VehicleClient`, and MARS's own implementation :class:`MavlinkClient`.

The interface is what the CLI, the benchmark and the mission service use; the MAVSDK implementation
(:class:`mavlink_io.mavsdk_backend.MavsdkClient`) has the same methods, chosen with ``--backend mavsdk``.
Open one with :func:`connect`::

    client = await connect("udpin://0.0.0.0:14550", backend="ours")
    await client.upload(items)            # verified by download unless verify=False
    await client.arm(); await client.takeoff(12.0); await client.start_mission()
    async for p in client.mission_progress(): ...
    await client.close()
"""

from __future__ import annotations

import abc
import asyncio
import logging
from collections.abc import AsyncIterator, Iterable, Sequence
from typing import Literal, Self

from mavlink_io import codec, driver, telemetry
from mavlink_io import command as cmd
from mavlink_io.errors import (
    CommandRejectedError,
    CommandResult,
    MissionTimeoutError,
    MissionVerifyError,
)
from mavlink_io.items import MissionItem, MissionType
from mavlink_io.link import Link, Vehicle
from mavlink_io.mission_download import Download
from mavlink_io.mission_protocol import Clear, Timeouts, Upload
from mavlink_io.telemetry import MissionProgress, TelemetryIn
from mavlink_io.urls import LinkUrl
from mission.events import Event
from mission.grid import Grid

log = logging.getLogger(__name__)
Backend = Literal["ours", "mavsdk"]
BACKENDS: tuple[str, ...] = ("ours", "mavsdk")


def split_by_type(items: Iterable[MissionItem]) -> dict[int, list[MissionItem]]:
    """Items grouped by mission type, each list renumbered from seq 0 in the given order; in upload order:
    the fence first (a vehicle checks a mission against the fence it has), then the mission, then rally."""
    groups: dict[int, list[MissionItem]] = {}
    for it in items:
        groups.setdefault(int(it.mission_type), []).append(it)
    order = sorted(groups, key=lambda t: (t != MissionType.FENCE, t))
    return {t: [it.with_seq(i) for i, it in enumerate(groups[t])] for t in order}


def compare(sent: Sequence[MissionItem], got: Sequence[MissionItem], *, skip_home: bool = False,
            mission_type: int = MissionType.MISSION) -> None:
    """Raise :class:`MissionVerifyError` naming the first item that differs (beyond wire precision).
    ``skip_home``: ArduPilot rewrites the mission's seq 0 with its home position, so it is not compared."""
    if len(sent) != len(got):
        raise MissionVerifyError(f"vehicle holds {len(got)} items, {len(sent)} were uploaded",
                                 mission_type=mission_type)
    for a, b in zip(sent, got):
        if skip_home and a.seq == 0 and mission_type == MissionType.MISSION:
            continue
        if not a.close_to(b):
            raise MissionVerifyError(f"item {a.seq} differs after upload: sent {a}, vehicle holds {b}",
                                     mission_type=mission_type, seq=a.seq)


def link_timeouts(url: LinkUrl) -> Timeouts:
    """The spec's timeouts; on a serial link below 230400 baud 4 download requests in flight instead of 32 (32
    answers take longer than the 250 ms re-ask time at 57600 baud, and the re-asks would crowd out the answers)."""
    if url.kind == "serial" and url.baud < 230400:
        return Timeouts(window=4)
    return Timeouts()


class VehicleClient(abc.ABC):
    """The operations MARS needs from one vehicle. Every method raises a :mod:`mavlink_io.errors` error on
    failure (timeouts included); none returns an error code."""

    system_id: int

    @abc.abstractmethod
    async def upload(self, items: Sequence[MissionItem], *, verify: bool = True) -> None:
        """Upload every mission type present in ``items`` (one transfer per type); with ``verify``, download
        each and compare."""

    @abc.abstractmethod
    async def download(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]: ...

    @abc.abstractmethod
    async def clear(self, mission_type: int = MissionType.ALL) -> None: ...

    @abc.abstractmethod
    async def arm(self) -> None: ...

    @abc.abstractmethod
    async def takeoff(self, alt_m: float) -> None:
        """Take off to ``alt_m`` above home."""

    @abc.abstractmethod
    async def start_mission(self) -> None: ...

    @abc.abstractmethod
    def mission_progress(self) -> AsyncIterator[MissionProgress]:
        """``MissionProgress`` updates until the stream is closed (the last one has ``complete`` set when the
        vehicle reports the mission finished)."""

    @abc.abstractmethod
    def telemetry(self, grid: Grid | None = None) -> AsyncIterator[Event]:
        """Domain events (cells, reached items, battery, link state, readings) of this vehicle."""

    def status_texts(self) -> AsyncIterator[str]:
        """The vehicle's ``STATUSTEXT`` messages of severity warning or worse (why it refused or aborted)."""
        return _no_texts()

    #: whether :meth:`flight_stops` watches anything (MAVSDK's backend does not)
    watches_flight = False

    def flight_stops(self, mission: Sequence[MissionItem]) -> AsyncIterator[str]:
        """Why the vehicle stopped flying ``mission`` early, as it happens (nothing, for a backend that cannot
        tell)."""
        return _no_texts()

    @abc.abstractmethod
    async def home(self) -> tuple[float, float, float] | None:
        """The vehicle's home as ``(lat_deg, lon_deg, alt_m above mean sea level)``, or ``None`` if unknown."""

    @property
    def is_ardupilot(self) -> bool:
        return False

    @abc.abstractmethod
    async def close(self) -> None: ...

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()


class MavlinkClient(VehicleClient):
    """:class:`VehicleClient` over MARS's own link and protocol machines."""

    def __init__(self, link: Link, vehicle: Vehicle, *, timeouts: Timeouts | None = None,
                 command_timeout_s: float = 1.0, command_retries: int = 3, owns_link: bool = True) -> None:
        self.link = link
        self.vehicle = vehicle
        self.system_id = vehicle.system_id
        self.timeouts = timeouts or link_timeouts(link.url)
        self.command_timeout_s = command_timeout_s
        self.command_retries = command_retries
        self._owns_link = owns_link
        self._home: tuple[float, float, float] | None = None
        self._home_sub = link.subscribe(self.system_id, {"HOME_POSITION"}, maxsize=4)

    # --- missions -----------------------------------------------------------------------------------------
    async def _upload_one(self, items: list[MissionItem], mission_type: int, verify: bool) -> None:
        machine = Upload(self.link.codec.mav, items, target_system=self.system_id, mission_type=mission_type,
                         timeouts=self.timeouts)
        try:
            await driver.run(self.link, machine, system_id=self.system_id)
        except MissionTimeoutError as exc:
            # The final ACK can be lost for good while the vehicle holds the whole mission: the download tells.
            if not (verify and exc.stage == "MISSION_ACK"):
                raise
            log.warning("upload: no final MISSION_ACK; verifying by download")
        if verify:
            got = await self.download(mission_type)
            compare(items, got, skip_home=self.vehicle.is_ardupilot, mission_type=mission_type)

    async def upload(self, items: Sequence[MissionItem], *, verify: bool = True) -> None:
        groups = split_by_type(items)
        if not groups:
            groups = {int(MissionType.MISSION): []}
        for mission_type, lst in groups.items():
            await self._upload_one(lst, mission_type, verify)

    async def download(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
        machine = Download(self.link.codec.mav, target_system=self.system_id, mission_type=mission_type,
                           timeouts=self.timeouts)
        result: list[MissionItem] = await driver.run(self.link, machine, system_id=self.system_id)
        return result

    async def clear(self, mission_type: int = MissionType.ALL) -> None:
        machine = Clear(self.link.codec.mav, target_system=self.system_id, mission_type=mission_type,
                        timeouts=self.timeouts)
        await driver.run(self.link, machine, system_id=self.system_id)

    # --- commands -----------------------------------------------------------------------------------------
    async def command(self, spec: cmd.CommandSpec) -> CommandResult | int:
        machine = cmd.CommandTransaction(self.link.codec.mav, spec, target_system=self.system_id,
                                         timeout_s=self.command_timeout_s, retries=self.command_retries)
        result: CommandResult | int = await driver.run(self.link, machine, system_id=self.system_id,
                                                       types=frozenset({"COMMAND_ACK"}))
        return result

    async def arm(self) -> None:
        await self.command(cmd.arm())

    async def disarm(self) -> None:
        await self.command(cmd.disarm())

    @property
    def is_ardupilot(self) -> bool:
        return self.vehicle.is_ardupilot

    async def home(self) -> tuple[float, float, float] | None:
        """From ``HOME_POSITION`` (asked for with ``REQUEST_MESSAGE`` when none has been heard)."""
        msg = None
        while not self._home_sub.queue.empty():
            msg = self._home_sub.queue.get_nowait()
        if msg is None and self._home is None:
            try:
                await self.command(cmd.request_message(242))  # HOME_POSITION
                msg = await self._home_sub.get(1.0)
            except (CommandRejectedError, TimeoutError):
                log.info("vehicle %d: home position unknown", self.system_id)
        if msg is not None:
            self._home = (codec.e7_to_deg(msg.latitude), codec.e7_to_deg(msg.longitude), codec.mm_to_m(msg.altitude))
        return self._home

    async def _home_amsl(self) -> float | None:
        home = await self.home()
        return None if home is None else home[2]

    async def takeoff(self, alt_m: float) -> None:
        if self.vehicle.is_ardupilot:
            await self.command(cmd.set_mode_ardupilot(cmd.ArduCopterMode.GUIDED))
            await self.command(cmd.takeoff(alt_m, ardupilot=True))
        else:
            await self.command(cmd.takeoff(alt_m, ardupilot=False, home_amsl_m=await self._home_amsl()))

    async def set_mode(self, mode: cmd.Px4Mode | cmd.ArduCopterMode) -> None:
        if isinstance(mode, cmd.ArduCopterMode):
            await self.command(cmd.set_mode_ardupilot(mode))
        else:
            await self.command(cmd.set_mode_px4(mode))

    async def start_mission(self) -> None:
        """``MAV_CMD_MISSION_START``; a vehicle that refuses it is switched to its mission mode instead."""
        try:
            await self.command(cmd.mission_start())
        except CommandRejectedError as exc:
            if exc.result not in (CommandResult.UNSUPPORTED, CommandResult.DENIED):
                raise
            log.info("MISSION_START refused (%s): switching to the mission mode", exc.result)
            await self.set_mode(cmd.ArduCopterMode.AUTO if self.vehicle.is_ardupilot else cmd.Px4Mode.AUTO_MISSION)

    async def set_current(self, seq: int) -> None:
        await self.command(cmd.set_current(seq))

    async def reposition(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        await self.command(cmd.reposition(lat_deg, lon_deg, alt_m))

    # --- streams ------------------------------------------------------------------------------------------
    async def mission_progress(self) -> AsyncIterator[MissionProgress]:
        with self.link.subscribe(self.system_id, {"MISSION_CURRENT", "MISSION_ITEM_REACHED"}) as sub:
            tel = TelemetryIn(self.link.codec.mav)
            while True:
                msg = await sub.get()
                tel.handle(msg, 0.0)
                if msg.get_type() == "MISSION_CURRENT":
                    yield tel.progress[self.system_id]

    def telemetry(self, grid: Grid | None = None) -> AsyncIterator[Event]:
        return telemetry.events(self.link, TelemetryIn(self.link.codec.mav, grid=grid), system_id=self.system_id)

    watches_flight = True

    async def flight_stops(self, mission: Sequence[MissionItem]) -> AsyncIterator[str]:
        """Why the vehicle stopped flying ``mission`` early (disarmed, landed, fence breached), as it happens
        (:class:`mavlink_io.preflight.FlightWatch`)."""
        from mavlink_io.preflight import WATCHED, FlightWatch

        watch = FlightWatch(mission)
        with self.link.subscribe(self.system_id, WATCHED) as sub:
            while True:
                reason = watch.feed(await sub.get())
                if reason is not None:
                    yield reason

    async def status_texts(self) -> AsyncIterator[str]:
        with self.link.subscribe(self.system_id, {"STATUSTEXT"}) as sub:
            while True:
                msg = await sub.get()
                if int(msg.severity) <= 4:  # MAV_SEVERITY_WARNING
                    yield str(msg.text)

    async def close(self) -> None:
        self._home_sub.close()
        if self._owns_link:
            await self.link.close()


async def _no_texts() -> AsyncIterator[str]:
    await asyncio.Event().wait()  # a backend without status texts: nothing, until closed
    yield ""  # pragma: no cover


async def connect(url: str, *, backend: str = "ours", system_id: int | None = None, timeout_s: float = 10.0,
                  timeouts: Timeouts | None = None, signing_key: bytes | None = None) -> VehicleClient:
    """Open ``url`` and wait for a vehicle (``system_id``, or the first one heard); ``signing_key`` signs the
    link (our backend only)."""
    if backend == "mavsdk":
        if signing_key is not None:
            raise ValueError("the MAVSDK backend cannot sign: use backend='ours' with a signing key")
        from mavlink_io.mavsdk_backend import MavsdkClient

        return await MavsdkClient.connect(url, system_id=system_id, timeout_s=timeout_s)
    if backend != "ours":
        raise ValueError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    link = await Link.open(url, signing_key=signing_key)
    try:
        vehicle = await link.wait_vehicle(system_id, timeout_s=timeout_s)
    except BaseException:
        await link.close()
        raise
    return MavlinkClient(link, vehicle, timeouts=timeouts)
