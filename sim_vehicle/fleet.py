"""The asyncio driver: N simulated vehicles behind one UDP socket.

All vehicles share one socket (one port), as several autopilots behind one telemetry radio or a SITL
multi-vehicle setup would: each answers only messages addressed to its own system id (or broadcast) and
replies to the sender's address and ids. Telemetry goes to every peer heard from in the last
``PEER_TIMEOUT_S`` seconds plus, for ``udpout://``, the configured ground station.
"""

from __future__ import annotations

import asyncio
import logging
import socket
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Self

import numpy as np

from mavlink_io import codec
from mavlink_io.urls import UdpMode, UdpUrl, parse_url
from mission.grid import Grid
from mission.scenario import STUDY_GRID, Scenario, default_starts
from sim_vehicle.errors import SimConfigError, SimStateError, UnknownVehicleError
from sim_vehicle.faults import FaultyChannel, LinkFaults
from sim_vehicle.flight import Settings
from sim_vehicle.modes import Flavour
from sim_vehicle.outbox import Out, Peer
from sim_vehicle.sensor import NoisySensor, PassTracker
from sim_vehicle.vehicle import DEFAULT_RATES_S, SimVehicle, VehicleConfig

log = logging.getLogger(__name__)

PEER_TIMEOUT_S = 30.0
MAX_VEHICLES = 250


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    """A snapshot of one vehicle, for tests and the CLI (not sent on the link)."""

    system_id: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    relative_alt_m: float
    armed: bool
    in_air: bool
    mode: str
    mission_state: int
    current_seq: int
    mission_count: int
    battery_pct: float
    gps_ok: bool
    readings: int
    unacked_detections: int
    sim_time_s: float


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, fleet: SimFleet) -> None:
        self.fleet = fleet

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.fleet._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:  # ICMP port unreachable from a peer that went away
        log.debug("udp error: %s", exc)


class SimFleet:
    """``n`` simulated vehicles (system ids 1..n) on one UDP socket.

    Use as ``async with SimFleet(...) as fleet:``. ``url`` is ``udpin://HOST:PORT`` (listen; port 0 picks a
    free one, see :attr:`port`) or ``udpout://HOST:PORT`` (send to a ground station listening there).
    ``speedup`` accelerates sim time (flight, battery) relative to the wall clock; link timing stays real.
    ``seed`` drives every random draw (sensor noise, link faults, the default scenario).
    """

    def __init__(self, scenario: Scenario | None = None, url: str = "udpin://127.0.0.1:0", n: int = 1, *,
                 speedup: float = 1.0, flavour: Flavour | str = Flavour.PX4, seed: int | None = None,
                 faults: LinkFaults | None = None, rates_s: dict[int, float] | None = None,
                 tick_hz: float = 50.0, settings: Settings | None = None, alt_tol_m: float = 2.0) -> None:
        if not 1 <= n <= MAX_VEHICLES:
            raise SimConfigError("n", f"must be in 1..{MAX_VEHICLES}, got {n}")
        if not 0.01 <= speedup <= 1000.0:
            raise SimConfigError("speedup", f"must be in [0.01, 1000], got {speedup}")
        if not 1.0 <= tick_hz <= 1000.0:
            raise SimConfigError("tick_hz", f"must be in [1, 1000], got {tick_hz}")
        try:
            self.flavour = Flavour(flavour)
        except ValueError:
            raise SimConfigError("flavour", f"must be px4 or ardupilot, got {flavour!r}") from None
        self.url: UdpUrl = parse_url(url)
        seq = np.random.SeedSequence(seed)
        scen_seed, link_in_seed, link_out_seed, *vehicle_seeds = seq.spawn(3 + n)
        self.scenario = scenario or Scenario.random(STUDY_GRID, 3, np.random.default_rng(scen_seed), n_drones=n)
        self.grid = Grid(self.scenario.grid)
        self.speedup = float(speedup)
        self.faults = faults or LinkFaults()
        self._in = FaultyChannel(self.faults, np.random.default_rng(link_in_seed))
        self._out = FaultyChannel(self.faults, np.random.default_rng(link_out_seed))
        self.tick_s = 1.0 / tick_hz
        rates = dict(DEFAULT_RATES_S)
        rates.update(rates_s or {})
        base = settings or Settings(takeoff_alt_m=self.scenario.survey_alt_m)
        starts = list(self.scenario.drone_starts)
        if len(starts) < n:
            starts += list(default_starts(self.scenario.grid, n)[1][len(starts):])
        targets = frozenset(self.scenario.targets)
        self.vehicles: dict[int, SimVehicle] = {}
        for i in range(n):
            sid = i + 1
            lat, lon = (float(v) for v in self.grid.cell_center(*starts[i]))
            cfg = VehicleConfig(system_id=sid, home_lat_deg=lat, home_lon_deg=lon,
                                home_alt_m=self.scenario.grid.origin_alt_m, flavour=self.flavour,
                                settings=Settings(**{k: getattr(base, k) for k in base.__dataclass_fields__}),
                                rates_s=tuple(rates.items()), survey_alt_m=self.scenario.survey_alt_m,
                                alt_tol_m=alt_tol_m)
            rng = np.random.default_rng(vehicle_seeds[i])
            sensor = NoisySensor(targets, fp_rate=self.scenario.sensor.fp_rate,
                                 fn_rate=self.scenario.sensor.fn_rate, rng=rng)
            tracker = PassTracker(self.grid, survey_alt_m=self.scenario.survey_alt_m, alt_tol_m=alt_tol_m)
            self.vehicles[sid] = SimVehicle(cfg, sensor=sensor, tracker=tracker)
        self._peers: dict[Any, float] = {}
        self._fixed_peers: list[Any] = []
        self._outage: dict[int, float] = {}  # system id -> wall time the outage ends (inf: until cleared)
        self._transport: asyncio.DatagramTransport | None = None
        self._task: asyncio.Task[None] | None = None
        self._t0 = 0.0
        self._last_tick = 0.0
        self.datagrams_in = 0
        self.datagrams_out = 0
        self.bad_datagrams = 0  # datagrams that held no valid MAVLink message
        self.bad_messages = 0  # valid messages a vehicle could not handle
        self._last_complaint_s = -1e9

    # -- lifecycle ----------------------------------------------------------------------------------
    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    async def start(self) -> None:
        if self._transport is not None:
            raise SimStateError("a stopped fleet", "a running one")
        loop = asyncio.get_running_loop()
        family = socket.AF_INET6 if self.url.is_ipv6 else socket.AF_INET
        if self.url.mode is UdpMode.IN:
            local: tuple[str, int] = (self.url.host, self.url.port)
        else:
            local = ("::1" if family == socket.AF_INET6 else "127.0.0.1", 0) if self.url.is_local() else ("", 0)
            self._fixed_peers = [self._resolve(self.url.host, self.url.port, family)]
        transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self), local_addr=local, family=family)
        self._transport = transport
        self._t0 = loop.time()
        self._last_tick = 0.0
        self._task = asyncio.create_task(self._run(), name="sim-fleet")

    @staticmethod
    def _resolve(host: str, port: int, family: int) -> Any:
        info = socket.getaddrinfo(host, port, family, socket.SOCK_DGRAM)
        return info[0][4]

    async def stop(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            try:
                await task
            except asyncio.CancelledError:
                pass
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    @property
    def address(self) -> tuple[str, int]:
        """The local ``(host, port)`` of the fleet's socket."""
        if self._transport is None:
            raise SimStateError("a running fleet", "a stopped one")
        sockname = self._transport.get_extra_info("sockname")
        return sockname[0], sockname[1]

    @property
    def port(self) -> int:
        return self.address[1]

    def gcs_url(self) -> str:
        """The URL a ground station uses to reach a ``udpin`` fleet (``udpout://HOST:PORT``)."""
        host, port = self.address
        host = f"[{host}]" if ":" in host else host
        return f"udpout://{host}:{port}"

    def wall_s(self) -> float:
        return asyncio.get_running_loop().time() - self._t0

    # -- faults and views ---------------------------------------------------------------------------
    def vehicle(self, system_id: int) -> SimVehicle:
        try:
            return self.vehicles[system_id]
        except KeyError:
            raise UnknownVehicleError(system_id) from None

    def reboot(self, system_id: int) -> None:
        """Restart one autopilot: it is silent for a moment, then comes back disarmed with no mission."""
        self.vehicle(system_id).reboot(self.wall_s())

    def set_link_outage(self, system_id: int, active: bool = True, *, duration_s: float | None = None) -> None:
        """Cut one vehicle's link both ways (until cleared, or for ``duration_s`` wall seconds)."""
        self.vehicle(system_id)
        if not active:
            self._outage.pop(system_id, None)
        else:
            self._outage[system_id] = float("inf") if duration_s is None else self.wall_s() + duration_s

    def set_faults(self, faults: LinkFaults) -> None:
        """Change the link faults from now on (both directions)."""
        self.faults = faults
        self._in.faults = faults
        self._out.faults = faults

    def gps_loss(self, system_id: int, lost: bool = True) -> None:
        """Lose (or regain) the GPS fix: no position is published, arming is refused, a flying vehicle lands."""
        self.vehicle(system_id).set_gps(not lost)

    def low_battery(self, system_id: int, remaining_pct: float = 8.0) -> None:
        """Set the remaining charge; below the critical threshold the vehicle returns, below emergency it lands."""
        self.vehicle(system_id).set_battery(remaining_pct)

    def status(self, system_id: int) -> VehicleStatus:
        v = self.vehicle(system_id)
        fc = v.fc
        lat, lon, alt = fc.position()
        return VehicleStatus(
            system_id=system_id, lat_deg=lat, lon_deg=lon, alt_m=alt, relative_alt_m=fc.rel_alt_m, armed=fc.armed,
            in_air=fc.in_air, mode=fc.mode.value, mission_state=int(fc.mission_state), current_seq=fc.current_seq,
            mission_count=len(fc.mission), battery_pct=fc.battery_frac * 100.0, gps_ok=fc.gps_ok,
            readings=v.readings_made, unacked_detections=len(v.detections), sim_time_s=v.sim_time_s,
        )

    def _in_outage(self, system_id: int, wall_s: float) -> bool:
        end = self._outage.get(system_id)
        if end is None:
            return False
        if wall_s >= end:
            del self._outage[system_id]
            return False
        return True

    # -- datagrams ----------------------------------------------------------------------------------
    def _on_datagram(self, data: bytes, addr: Any) -> None:
        for delay in self._in.deliveries():
            if delay <= 0:
                self._deliver(data, addr)
            else:
                asyncio.get_running_loop().call_later(delay, self._deliver, data, addr)

    def _deliver(self, data: bytes, addr: Any) -> None:
        if self._transport is None:
            return
        self.datagrams_in += 1
        wall = self.wall_s()
        msgs = codec.Codec.parse(data)
        if not msgs:
            self.bad_datagrams += 1
            self._complain(wall, "datagram(s) without a valid MAVLink message from %s", addr)
            return
        if addr not in self._peers:
            for vehicle in self.vehicles.values():
                vehicle.announce()  # a new ground station gets every stream at once, not within a second
        self._peers[addr] = wall
        for msg in msgs:
            peer = Peer(msg.get_srcSystem(), msg.get_srcComponent(), addr)
            for sid, vehicle in self.vehicles.items():
                if self._in_outage(sid, wall) or not vehicle.accepts(msg):
                    continue
                try:
                    outs = vehicle.handle(msg, peer, wall)
                except Exception:  # noqa: BLE001 - a malformed message must not take the fleet down
                    self.bad_messages += 1
                    self._complain(wall, "vehicle %d could not handle a %s", sid, msg.get_type(), exc_info=True)
                    continue
                self._send(vehicle, outs)

    def _complain(self, wall: float, fmt: str, *args: object, exc_info: bool = False) -> None:
        """Log bad input once per burst (at most every 5 s); the counters keep the totals."""
        if wall - self._last_complaint_s >= 5.0:
            self._last_complaint_s = wall
            log.warning(fmt + " (bad datagrams so far: %d, bad messages: %d)", *args, self.bad_datagrams,
                        self.bad_messages, exc_info=exc_info)

    def _targets(self, wall: float) -> list[Any]:
        stale = [a for a, t in self._peers.items() if wall - t > PEER_TIMEOUT_S]
        for a in stale:
            del self._peers[a]
        out = list(self._fixed_peers)
        out.extend(a for a in self._peers if a not in out)
        return out

    def _send(self, vehicle: SimVehicle, outs: Iterable[Out], broadcast_to: list[Any] | None = None) -> None:
        transport = self._transport
        if transport is None:
            return
        loop = asyncio.get_running_loop()
        for out in outs:
            data = vehicle.codec.pack(out.msg)
            if out.to is not None:
                addrs: list[Any] = [out.to.address]
            else:
                addrs = broadcast_to if broadcast_to is not None else self._targets(self.wall_s())
            for addr in addrs:
                for delay in self._out.deliveries():
                    self.datagrams_out += 1
                    if delay <= 0:
                        transport.sendto(data, addr)
                    else:
                        loop.call_later(delay, self._sendto, data, addr)

    def _sendto(self, data: bytes, addr: Any) -> None:
        if self._transport is not None:
            self._transport.sendto(data, addr)

    # -- the clock ----------------------------------------------------------------------------------
    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        next_t = loop.time()
        while True:
            wall = loop.time() - self._t0
            sim_dt = max(0.0, wall - self._last_tick) * self.speedup
            self._last_tick = wall
            targets = self._targets(wall)
            for sid, vehicle in self.vehicles.items():
                try:
                    outs = vehicle.tick(wall, sim_dt)
                except Exception:
                    log.exception("vehicle %d tick failed", sid)
                    continue
                if outs and not self._in_outage(sid, wall):
                    self._send(vehicle, outs, targets)
            next_t += self.tick_s
            now = loop.time()
            next_t = max(next_t, now)  # overloaded: do not try to catch up with a burst
            await asyncio.sleep(next_t - now)


__all__ = ["LinkFaults", "SimFleet", "VehicleStatus"]
