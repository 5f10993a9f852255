"""The asyncio driver: N simulated vehicles behind one link (UDP, TCP or serial).

All vehicles share one link (one port, one connection or one serial device), as several autopilots behind one
telemetry radio or a SITL multi-vehicle setup would: each answers only messages addressed to its own system id
(or broadcast) and replies to the sender's address and ids. Telemetry goes to every peer heard from in the last
``PEER_TIMEOUT_S`` seconds plus the peer the URL names (``udpout``, ``tcpout``, ``serial``) and every connected
TCP client (``tcpin``). With a signing key (``signing_key``, or one provisioned with ``SETUP_SIGNING``) a vehicle
signs what it sends and takes only frames signed with its key and a fresh timestamp.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Self

import numpy as np

from mavlink_io import codec
from mavlink_io.signing import FrameVerifier, Verdict, sign_outgoing
from mavlink_io.transport import Transport, open_transport
from mavlink_io.urls import LinkUrl, Scheme, parse_url
from mission.environment import Environment
from mission.grid import Grid
from mission.scenario import STUDY_GRID, Scenario, default_starts
from sim_vehicle.clock import DETECTION_RESEND_WALL_S, next_tick_at, sim_step
from sim_vehicle.errors import SimConfigError, SimStateError, UnknownVehicleError
from sim_vehicle.faults import FaultyChannel, LinkFaults
from sim_vehicle.flight_state import FlightSettings
from sim_vehicle.modes import Flavour
from sim_vehicle.outbox import Out, Peer
from sim_vehicle.reports import DEFAULT_RATES_S
from sim_vehicle.sensor import NoisySensor, PassTracker
from sim_vehicle.vehicle import SimVehicle, VehicleConfig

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


class SimFleet:
    """``n`` simulated vehicles (system ids 1..n) on one UDP socket.

    Use as ``async with SimFleet(...) as fleet:``. ``url`` is any :mod:`mavlink_io.urls` form:
    ``udpin://HOST:PORT`` or ``tcpin://HOST:PORT`` (listen; port 0 picks a free one, see :attr:`port`),
    ``udpout://`` or ``tcpout://HOST:PORT`` (reach a ground station there), ``serial:///dev/DEVICE:BAUD``.
    ``speedup`` accelerates sim time (flight, battery) relative to the wall clock; link timing stays real.
    ``seed`` drives every random draw (sensor noise, link faults, the default scenario).
    """

    def __init__(self, scenario: Scenario | None = None, url: str = "udpin://127.0.0.1:0", n: int = 1, *,
                 speedup: float = 1.0, flavour: Flavour | str = Flavour.PX4, seed: int | None = None,
                 faults: LinkFaults | None = None, rates_s: dict[int, float] | None = None,
                 tick_hz: float = 50.0, settings: FlightSettings | None = None, alt_tol_m: float = 2.0,
                 signing_key: bytes | None = None) -> None:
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
        self.url: LinkUrl = parse_url(url)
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
        base = settings or FlightSettings(takeoff_alt_m=self.scenario.survey_alt_m)
        starts = list(self.scenario.drone_starts)
        if len(starts) < n:
            starts += list(default_starts(self.scenario.grid, n)[1][len(starts):])
        environment = Environment(self.scenario, seed=0)  # the truth; each vehicle's sensor draws its own noise
        self.vehicles: dict[int, SimVehicle] = {}
        for i in range(n):
            sid = i + 1
            lat, lon = (float(v) for v in self.grid.cell_center(*starts[i]))
            cfg = VehicleConfig(system_id=sid, home_lat_deg=lat, home_lon_deg=lon,
                                home_alt_m=self.scenario.grid.origin_alt_m, flavour=self.flavour,
                                settings=FlightSettings(**{k: getattr(base, k) for k in base.__dataclass_fields__}),
                                rates_s=tuple(rates.items()), survey_alt_m=self.scenario.survey_alt_m,
                                alt_tol_m=alt_tol_m, detection_min_resend_s=DETECTION_RESEND_WALL_S * self.speedup)
            rng = np.random.default_rng(vehicle_seeds[i])
            sensor = NoisySensor(environment, rng=rng)
            tracker = PassTracker(self.grid, survey_alt_m=self.scenario.survey_alt_m, alt_tol_m=alt_tol_m)
            self.vehicles[sid] = SimVehicle(cfg, sensor=sensor, tracker=tracker)
        self._verifiers: dict[int, FrameVerifier] = {}  # system id -> its signing key's checker
        if signing_key is not None:
            for sid in self.vehicles:
                self.set_signing_key(sid, signing_key)
        self._peers: dict[Any, float] = {}
        self._outage: dict[int, float] = {}  # system id -> wall time the outage ends (inf: until cleared)
        self._transport: Transport | None = None
        self._task: asyncio.Task[None] | None = None
        self._t0 = 0.0
        self._last_tick = 0.0
        self.datagrams_in = 0
        self.datagrams_out = 0
        self.bad_datagrams = 0  # datagrams that held no valid MAVLink message
        self.bad_messages = 0  # valid messages a vehicle could not handle
        self.refused: dict[str, int] = {v.value: 0 for v in Verdict if v is not Verdict.OK}  # by signing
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
        transport = open_transport(self.url, self._on_datagram)
        await transport.open()
        self._transport = transport
        self._t0 = loop.time()
        self._last_tick = 0.0
        self._task = asyncio.create_task(self._run(), name="sim-fleet")

    async def stop(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            try:
                await task
            except asyncio.CancelledError:
                pass
        if self._transport is not None:
            await self._transport.close()
            self._transport = None

    @property
    def address(self) -> tuple[str, int]:
        """The local ``(host, port)`` of the fleet's socket (``("serial", device)`` on a serial link)."""
        if self._transport is None:
            raise SimStateError("a running fleet", "a stopped one")
        sockname = self._transport.local_address
        return sockname[0], sockname[1]

    @property
    def port(self) -> int:
        port = self.address[1]
        assert isinstance(port, int), "a serial link has no port"
        return port

    def listen_url(self) -> str:
        """Where the fleet is: the URL with the port it bound (``udpin``/``tcpin`` port 0 picks one)."""
        if not self.url.listens:
            return str(self.url)
        host = self.address[0]
        return str(LinkUrl(self.url.scheme, host=host, port=self.port))

    def gcs_url(self) -> str:
        """The URL a ground station uses to reach a listening fleet (``udpout://`` or ``tcpout://HOST:PORT``)."""
        host = self.address[0]
        scheme = Scheme.TCPOUT if self.url.kind == "tcp" else Scheme.UDPOUT
        return str(LinkUrl(scheme, host=host, port=self.port))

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
        frames = codec.split_frames(data) if self._verifiers else None
        if frames:  # with signing, each vehicle with a key checks each frame itself
            msgs = [(m, f) for f in frames for m in codec.Codec.parse(f)]
        else:
            msgs = [(m, data) for m in codec.Codec.parse(data)]
        if not msgs:
            self.bad_datagrams += 1
            self._complain(wall, "datagram(s) without a valid MAVLink message from %s", addr)
            return
        if addr not in self._peers:
            for vehicle in self.vehicles.values():
                vehicle.announce()  # a new ground station gets every stream at once, not within a second
        self._peers[addr] = wall
        for msg, frame in msgs:
            peer = Peer(msg.get_srcSystem(), msg.get_srcComponent(), addr)
            for sid, vehicle in self.vehicles.items():
                if self._in_outage(sid, wall) or not vehicle.accepts(msg) or not self._signed_ok(sid, frame, wall):
                    continue
                if msg.get_type() == "SETUP_SIGNING":
                    self._setup_signing(sid, msg)
                    continue
                try:
                    outs = vehicle.handle(msg, peer, wall)
                except Exception:  # noqa: BLE001 - a malformed message must not take the fleet down
                    self.bad_messages += 1
                    self._complain(wall, "vehicle %d could not handle a %s", sid, msg.get_type(), exc_info=True)
                    continue
                self._send(vehicle, outs)

    # -- signing ------------------------------------------------------------------------------------
    def set_signing_key(self, system_id: int, key: bytes | None) -> None:
        """Give vehicle ``system_id`` a signing key (``None``: none): from now on it signs what it sends and
        takes only frames signed with that key."""
        vehicle = self.vehicle(system_id)
        sign_outgoing(vehicle.codec.mav, key)
        if key is None:
            self._verifiers.pop(system_id, None)
        else:
            self._verifiers[system_id] = FrameVerifier(key)

    def signing_key(self, system_id: int) -> bytes | None:
        verifier = self._verifiers.get(system_id)
        return verifier.key if verifier is not None else None

    def _signed_ok(self, system_id: int, frame: bytes, wall: float) -> bool:
        verifier = self._verifiers.get(system_id)
        if verifier is None:
            return True
        verdict = verifier.check(frame)
        if verdict is Verdict.OK:
            return True
        self.refused[verdict.value] += 1
        self._complain(wall, "vehicle %d refused a frame: %s (refused so far: %s)", system_id, verdict.value,
                       {k: v for k, v in self.refused.items() if v})
        return False

    def _setup_signing(self, system_id: int, msg: Any) -> None:
        """``SETUP_SIGNING``: a vehicle without a key takes one from anyone (provisioning, as over USB); a vehicle
        with one takes a new key only in a frame signed with the current one (checked above). An all-zero key
        turns signing off."""
        key = bytes(msg.secret_key)
        log.info("vehicle %d: signing %s by SETUP_SIGNING", system_id, "off" if not any(key) else "key set")
        self.set_signing_key(system_id, key if any(key) else None)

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
        out = self._transport.peers() if self._transport is not None else []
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
            started = loop.time()
            wall = started - self._t0
            sim_dt = sim_step(wall - self._last_tick, self.speedup, self.tick_s)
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
            now = loop.time()
            next_t = next_tick_at(next_t + self.tick_s, started, now)  # overloaded: no burst to catch up, a rest
            await asyncio.sleep(next_t - now)


__all__ = ["LinkFaults", "SimFleet", "VehicleStatus"]
