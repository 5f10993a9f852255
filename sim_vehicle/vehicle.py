"""One simulated vehicle on the wire: MAVLink in, MAVLink out, no sockets.

:meth:`SimVehicle.handle` takes one parsed message and its sender and returns the replies;
:meth:`SimVehicle.tick` advances the physics by a slice of sim time and returns the telemetry due. Link-level
timing (heartbeat and stream rates, mission-protocol timeouts) runs on the wall clock the caller passes in, so
a time-accelerated vehicle still looks like a 1 Hz heartbeat to a ground station; flight, battery and the
detection resend interval run on sim time. The messages it sends are built by :mod:`sim_vehicle.reports`, the
commands it flies are applied by :mod:`sim_vehicle.commands`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from mavlink_io import codec
from mavlink_io.enums import AMSL_FRAMES, MavCmd, MavFrame, MavMissionType, MavResult
from mavlink_io.items import MissionItem
from sim_vehicle.commands import Command, fly, param_int
from sim_vehicle.fence import fence_from_items, mission_problem
from sim_vehicle.flight import FlightController
from sim_vehicle.flight_state import EventKind, FlightEvent, FlightSettings
from sim_vehicle.kinematics import Limits, LocalFrame, State
from sim_vehicle.mission_server import MissionServer, ServerConfig
from sim_vehicle.modes import Flavour, decode
from sim_vehicle.outbox import Out, Peer
from sim_vehicle.params import ParamTable
from sim_vehicle.reports import AUTOPILOT_VERSION, DEFAULT_RATES_S, HEARTBEAT, Reports, time_boot_ms
from sim_vehicle.sensor import DetectionOutbox, NoisySensor, PassTracker, SensorReading

log = logging.getLogger(__name__)

COMPONENT_ID = 1
MAX_PHYSICS_STEP_S = 0.05

@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """Everything that defines one simulated vehicle. Positions in degrees, altitudes in metres AMSL."""

    system_id: int
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float = 0.0
    flavour: Flavour = Flavour.PX4
    limits: Limits = field(default_factory=Limits)
    settings: FlightSettings = field(default_factory=FlightSettings)
    rates_s: tuple[tuple[int, float], ...] = tuple(DEFAULT_RATES_S.items())
    survey_alt_m: float = 20.0
    alt_tol_m: float = 2.0
    boot_s: float = 1.0  # wall seconds of silence after a reboot
    detection_resend_s: float = 0.5  # sim seconds between resends of an unacknowledged detection
    detection_max_sends: int | None = None  # None: resend (with back-off) until acknowledged
    detection_min_resend_s: float = 0.0  # sim seconds at least between two sends of one detection


#: Mission commands whose position the flight passes through (waypoints, loiters, land, takeoff).
_FENCED_COMMANDS = frozenset({MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM, MavCmd.NAV_LOITER_TURNS,
                              MavCmd.NAV_LOITER_TIME, MavCmd.NAV_LAND, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LOITER_TO_ALT})


class SimVehicle:
    """A MAVLink 2 multicopter autopilot (system ``config.system_id``, component 1)."""

    def __init__(self, config: VehicleConfig, *, sensor: NoisySensor | None = None,
                 tracker: PassTracker | None = None) -> None:
        self.config = config
        self.system_id = config.system_id
        self.flavour = config.flavour
        self.codec = codec.Codec(config.system_id, COMPONENT_ID)
        self.mav = self.codec.mav
        self.sensor = sensor
        self.tracker = tracker
        self.detections = DetectionOutbox(resend_s=config.detection_resend_s, max_sends=config.detection_max_sends,
                                          min_interval_s=config.detection_min_resend_s)
        self.readings_made = 0
        self.uid = 0x4D415253_0000_0000 | config.system_id
        self.reports = Reports(self.mav, config.flavour, self.uid)
        self._frame = LocalFrame(config.home_lat_deg, config.home_lon_deg, config.home_alt_m)
        self._start_state = State()
        self._boot(0.0)

    # -- lifecycle ----------------------------------------------------------------------------------
    def _boot(self, wall_s: float, state: State | None = None) -> None:
        cfg = self.config
        settings = FlightSettings(**{k: getattr(cfg.settings, k) for k in cfg.settings.__dataclass_fields__})
        self.fc = FlightController(self._frame, flavour=cfg.flavour, limits=cfg.limits, settings=settings,
                                   start=state or self._start_state)
        if state is not None:
            self.fc.ground_up_m = self._start_state.up_m
        self.params = ParamTable(cfg.flavour, self.fc.settings, system_id=cfg.system_id)
        home_item = self._home_item if cfg.flavour is Flavour.ARDUPILOT else None
        self.server = MissionServer(self.mav, config=ServerConfig(), on_change=self._list_changed, home_item=home_item,
                                    check=self._refuses)
        self._rates = dict(cfg.rates_s)
        self._next_due = {msg_id: wall_s for msg_id in self._rates}
        self._sim_s = 0.0
        self._boot_wall_s = wall_s
        self._silent_until_s = wall_s
        self._last_cmd: dict[tuple[object, int], tuple[int, float]] = {}
        self._pending: list[Out] = []
        self.detections.clear()
        if self.tracker is not None:
            self.tracker.reset()

    def reboot(self, wall_s: float) -> None:
        """Restart the autopilot: mission, modes, parameters and unsent detections are lost; it comes back on
        the ground where it was after ``config.boot_s`` wall seconds of silence. The detection sequence
        counter survives (it is kept in non-volatile memory) so that a receiver's duplicate filter stays valid.
        """
        s = self.fc.state
        here = State(north_m=s.north_m, east_m=s.east_m, up_m=self.fc.ground_up_m, heading_deg=s.heading_deg)
        self._boot(wall_s, here)
        self._silent_until_s = wall_s + self.config.boot_s

    def announce(self) -> None:
        """Send every enabled stream at the next tick (a new ground station appeared)."""
        for msg_id in self._next_due:
            self._next_due[msg_id] = 0.0

    def booting(self, wall_s: float) -> bool:
        return wall_s < self._silent_until_s

    def set_gps(self, ok: bool) -> None:
        self.fc.gps_ok = ok

    def set_battery(self, remaining_pct: float) -> None:
        self.fc.battery_frac = max(0.0, min(1.0, remaining_pct / 100.0))

    # -- views --------------------------------------------------------------------------------------
    @property
    def sim_time_s(self) -> float:
        """Sim seconds since (re)boot."""
        return self._sim_s

    def time_boot_ms(self) -> int:
        return time_boot_ms(self._sim_s)

    def _home_item(self) -> MissionItem:
        lat, lon, alt = self.fc.home_position()
        return MissionItem(seq=0, command=MavCmd.NAV_WAYPOINT, frame=MavFrame.GLOBAL, lat_deg=lat, lon_deg=lon,
                           alt_m=alt)

    def _refuses(self, mission_type: int, items: list[MissionItem]) -> str | None:
        """A mission that leaves the geofence is refused, with a STATUSTEXT saying why (as PX4 does)."""
        if mission_type != MavMissionType.MISSION:
            return None
        points = [self._frame.to_local(it.lat_deg, it.lon_deg)[:2] for it in items
                  if it.command in _FENCED_COMMANDS and math.isfinite(it.lat_deg) and math.isfinite(it.lon_deg)
                  and (it.lat_deg, it.lon_deg) != (0.0, 0.0)]
        # the flight to the first waypoint starts where the vehicle is: at home on the ground, else in the air
        start = (self.fc.state.north_m, self.fc.state.east_m) if self.fc.in_air else self.fc.home[:2]
        reason = mission_problem(self.fc.fence, start, points)
        if reason is not None:
            self._pending.append(self._statustext(3, f"Mission rejected: {reason}"))
        return reason

    def _list_changed(self, mission_type: int) -> None:
        items = self.server.items(mission_type)
        if mission_type == MavMissionType.MISSION:
            self.fc.load_mission(items)
        elif mission_type == MavMissionType.FENCE:
            self.fc.fence = fence_from_items(self._frame, items)
        elif mission_type == MavMissionType.RALLY:
            self.fc.set_rally([self._frame.to_local(it.lat_deg, it.lon_deg)[:2] for it in items])

    # -- receive ------------------------------------------------------------------------------------
    def accepts(self, msg: Any) -> bool:
        """Addressed to this vehicle (or broadcast), and not its own echo."""
        if msg.get_srcSystem() == self.system_id and msg.get_srcComponent() == COMPONENT_ID:
            return False
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.system_id):
            return False
        comp = getattr(msg, "target_component", 0)
        return comp in (0, COMPONENT_ID) or msg.get_type().startswith("MISSION_") or msg.get_type() == "MARS_DETECTION_ACK"

    def handle(self, msg: Any, peer: Peer, wall_s: float) -> list[Out]:
        """Replies to one received message (already known to be for this vehicle)."""
        if self.booting(wall_s):
            return []
        name = msg.get_type()
        if name.startswith("MISSION_") and name != "MISSION_SET_CURRENT":
            out = self.server.handle(msg, peer, wall_s)
            if self._pending:  # a refusal's STATUSTEXT goes out with its MISSION_ACK
                out, self._pending = [*out, *self._pending], []
            return out
        if name in ("COMMAND_LONG", "COMMAND_INT"):
            return self._on_command(Command.of(msg), peer, wall_s)
        if name == "MARS_DETECTION_ACK":
            self.detections.ack(int(msg.seq))
            return []
        if name == "PARAM_REQUEST_LIST":
            return [self._param_value(i, peer) for i in range(len(self.params))]
        if name == "PARAM_REQUEST_READ":
            index = int(msg.param_index)
            if index < 0:
                found = self.params.index_of(_param_name(msg.param_id))
                if found is None:
                    return []
                index = found
            return [self._param_value(index, peer)] if 0 <= index < len(self.params) else []
        if name == "PARAM_SET":
            target = self.params.index_of(_param_name(msg.param_id))
            if target is None:
                return []
            value = self.params.decode(target, float(msg.param_value))
            if value is not None:
                self.params.set(target, value)
            return [self._param_value(target, peer)]
        if name == "SET_MODE":
            mode = decode(self.flavour, int(msg.custom_mode))
            if mode is not None:
                self.fc.set_mode(mode)
            return []
        if name == "MISSION_SET_CURRENT":
            self.fc.set_current(int(msg.seq))
            return [self._mission_current()]
        if name == "SET_POSITION_TARGET_GLOBAL_INT":
            self.fc.reposition(msg.lat_int / 1e7, msg.lon_int / 1e7, float(msg.alt), amsl=msg.coordinate_frame in AMSL_FRAMES)
            return []
        if name == "FILE_TRANSFER_PROTOCOL":
            return self._ftp_nak(msg, peer)
        if name == "PING" and msg.target_system == 0:  # a ping request: answer it to the sender
            return [Out(self.mav.ping_encode(msg.time_usec, msg.seq, peer.system_id, peer.component_id), peer)]
        if name == "TIMESYNC" and msg.tc1 == 0:  # a time-sync request: our clock is sim time since boot, in ns
            return [Out(self.mav.timesync_encode(int(self._sim_s * 1e9), msg.ts1), peer)]
        return []  # heartbeats, REQUEST_DATA_STREAM, ... need no answer here

    def _ftp_nak(self, msg: Any, peer: Peer) -> list[Out]:
        """This vehicle has no file system: every MAVLink FTP request gets a NAK (so a ground station such as
        MAVProxy falls back to the parameter protocol at once instead of waiting for FTP timeouts)."""
        payload = bytes(msg.payload)
        if len(payload) < 12 or payload[3] in (128, 129):  # too short, or itself an ACK/NAK
            return []
        seq = int.from_bytes(payload[0:2], "little")
        opcode = payload[3]
        error = 10 if opcode in (4, 6, 7) else 7  # FileNotFound for opens, else UnknownCommand
        reply = bytearray(251)
        reply[0:2] = ((seq + 1) % 65536).to_bytes(2, "little")
        reply[2] = payload[2]
        reply[3] = 129  # NAK
        reply[4] = 1
        reply[5] = opcode
        reply[12] = error
        out = self.mav.file_transfer_protocol_encode(0, peer.system_id, peer.component_id, list(reply))
        return [Out(out, peer)]

    # -- commands -----------------------------------------------------------------------------------
    def _ack(self, cmd: int, result: int, peer: Peer) -> Out:
        return Out(self.mav.command_ack_encode(cmd, int(result), 0, 0, peer.system_id, peer.component_id), peer)

    def _on_command(self, cmd: Command, peer: Peer, wall_s: float) -> list[Out]:
        key = ((peer.system_id, peer.component_id, peer.address), cmd.command)
        last = self._last_cmd.get(key)
        if cmd.confirmation > 0 and last is not None and wall_s - last[1] < 3.0:
            return [self._ack(cmd.command, last[0], peer)]  # a resend of a command already executed
        extra: list[Out] = []
        result, text = self._execute(cmd, peer, extra)
        self._last_cmd[key] = (int(result), wall_s)
        out = [self._ack(cmd.command, result, peer)]
        if text and result not in (MavResult.ACCEPTED, MavResult.UNSUPPORTED):
            out.append(self._statustext(4, f"command {cmd.command} rejected: {text}"))
        return out + extra

    def _execute(self, cmd: Command, peer: Peer, extra: list[Out]) -> tuple[int, str]:
        flown = fly(self.fc, self.flavour, cmd)
        p, command = cmd.params, cmd.command
        if flown is not None:
            if command == MavCmd.DO_SET_MISSION_CURRENT and param_int(p[0], -1) >= 0:
                extra.append(self._mission_current())
            elif command == MavCmd.DO_SET_HOME:
                extra.append(self._home_position())
            return flown
        if command == MavCmd.SET_MESSAGE_INTERVAL:
            msg_id, interval_us = param_int(p[0]), p[1] if math.isfinite(p[1]) else 0.0
            if msg_id not in DEFAULT_RATES_S and msg_id not in self._rates:
                return MavResult.UNSUPPORTED, "message not produced"
            if interval_us < 0:
                self._rates[msg_id] = 0.0
            elif interval_us == 0:
                self._rates[msg_id] = DEFAULT_RATES_S.get(msg_id, 0.0)
            else:
                self._rates[msg_id] = max(interval_us / 1e6, 0.01)
            self._next_due[msg_id] = 0.0
            return MavResult.ACCEPTED, ""
        if command == MavCmd.REQUEST_MESSAGE:
            built = self._build(param_int(p[0], -1))
            if built is None:
                return MavResult.UNSUPPORTED, "message not produced"
            extra.append(Out(built.msg, peer) if param_int(p[0]) == AUTOPILOT_VERSION else built)
            return MavResult.ACCEPTED, ""
        if command == MavCmd.REQUEST_AUTOPILOT_CAPABILITIES:
            extra.append(Out(self.reports.autopilot_version(), peer))
            return MavResult.ACCEPTED, ""
        if command == MavCmd.GET_HOME_POSITION:
            extra.append(self._home_position())
            return MavResult.ACCEPTED, ""
        if command == MavCmd.PREFLIGHT_REBOOT_SHUTDOWN:
            if self.fc.armed:
                return MavResult.DENIED, "armed"
            if param_int(p[0]) == 1:
                self._reboot_requested = True
                return MavResult.ACCEPTED, ""
            return MavResult.UNSUPPORTED, ""
        return MavResult.UNSUPPORTED, ""

    # -- outgoing messages --------------------------------------------------------------------------
    def _param_value(self, index: int, peer: Peer | None) -> Out:
        d = self.params.defs[index]
        msg = self.mav.param_value_encode(d.name.encode(), self.params.encode(index), d.kind, len(self.params), index)
        return Out(msg, None)  # PARAM_VALUE is broadcast, as on the real autopilots

    def _statustext(self, severity: int, text: str) -> Out:
        return Out(self.mav.statustext_encode(severity, text.encode()[:50]))

    def _mission_current(self) -> Out:
        return Out(self.reports.mission_current(self.fc))

    def _home_position(self) -> Out:
        return Out(self.reports.home_position(self.fc, self._sim_s))

    def _build(self, msg_id: int) -> Out | None:
        msg = self.reports.build(msg_id, self.fc, self._sim_s)
        return None if msg is None else Out(msg)

    def _detection(self, r: SensorReading) -> Out:
        det = codec.Detection(seq=r.seq, time_s=r.t_s, lat_deg=r.lat_deg, lon_deg=r.lon_deg, alt_m=r.alt_m,
                              row=r.row, col=r.col, present=r.present, confidence=r.confidence)
        return Out(codec.detection_to_wire(self.mav, det))

    # -- time ---------------------------------------------------------------------------------------
    def tick(self, wall_s: float, sim_dt_s: float) -> list[Out]:
        """Advance ``sim_dt_s`` of sim time and return the messages due at wall time ``wall_s``."""
        if getattr(self, "_reboot_requested", False):
            self._reboot_requested = False
            self.reboot(wall_s)
        if self.booting(wall_s):
            return []
        out: list[Out] = []
        remaining = sim_dt_s
        while remaining > 1e-12:
            dt = min(MAX_PHYSICS_STEP_S, remaining)
            remaining -= dt
            self._sim_s += dt
            for ev in self.fc.step(dt):
                out.extend(self._on_event(ev))
            self._sense()
        for r in self.detections.due(self._sim_s):
            out.append(self._detection(r))
        out.extend(self.server.tick(wall_s))
        for msg_id, interval in self._rates.items():
            if interval <= 0 or wall_s < self._next_due.get(msg_id, 0.0):
                continue
            due = self._next_due.get(msg_id, 0.0) + interval
            self._next_due[msg_id] = due if due > wall_s else wall_s + interval
            built = self._build(msg_id)
            if built is not None:
                out.append(built)
        return out

    def _sense(self) -> None:
        if self.sensor is None or self.tracker is None:
            return
        fc = self.fc
        lat, lon, alt = fc.position()
        cell = self.tracker.update(lat, lon, fc.rel_alt_m, sensing=fc.armed and fc.in_air and fc.gps_ok)
        if cell is None:
            return
        present, confidence = self.sensor.read(*cell)
        self.readings_made += 1
        reading = SensorReading(seq=self.detections.new_seq(), t_s=self._sim_s, lat_deg=lat, lon_deg=lon,
                                alt_m=alt, row=cell[0], col=cell[1], present=present, confidence=confidence)
        self.detections.add(reading, self._sim_s)

    def _on_event(self, ev: FlightEvent) -> list[Out]:
        kind = ev.kind
        if kind is EventKind.ITEM_REACHED:
            return [Out(self.mav.mission_item_reached_encode(ev.seq)), self._mission_current()]
        if kind in (EventKind.CURRENT_CHANGED, EventKind.MISSION_FINISHED):
            return [self._mission_current()]
        if kind is EventKind.FAILSAFE:
            return [self._statustext(2, ev.text)]
        if kind is EventKind.HOME_CHANGED:
            return [self._home_position()]
        if kind in (EventKind.MODE_CHANGED, EventKind.DISARMED, EventKind.LANDED):
            self._next_due[HEARTBEAT] = 0.0  # tell the ground station at once
            if kind is EventKind.LANDED:
                return [self._statustext(6, "landed")]
        return []


def _param_name(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


__all__ = ["SimVehicle", "VehicleConfig"]
