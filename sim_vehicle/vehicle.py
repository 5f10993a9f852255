"""One simulated vehicle on the wire: MAVLink in, MAVLink out, no sockets.

:meth:`SimVehicle.handle` takes one parsed message and its sender and returns the replies;
:meth:`SimVehicle.tick` advances the physics by a slice of sim time and returns the telemetry due. Link-level
timing (heartbeat and stream rates, mission-protocol timeouts) runs on the wall clock the caller passes in, so
a time-accelerated vehicle still looks like a 1 Hz heartbeat to a ground station; flight, battery and the
detection resend interval run on sim time.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.enums import (
    AMSL_FRAMES, LandedState, MavCmd, MavFrame, MavMissionType, MavResult, MissionState,
)
from mavlink_io.items import MissionItem
from sim_vehicle.fence_check import mission_problem
from sim_vehicle.flight import (
    EventKind,
    FlightController,
    FlightEvent,
    Settings,
    fence_from_items,
)
from sim_vehicle.kinematics import Limits, LocalFrame, State
from sim_vehicle.mission_server import MissionServer, ServerConfig
from sim_vehicle.modes import Flavour, Mode, base_mode_flags, decode, encode
from sim_vehicle.outbox import Out, Peer
from sim_vehicle.params import ParamTable
from sim_vehicle.sensor import DetectionOutbox, NoisySensor, PassTracker, Reading

log = logging.getLogger(__name__)

COMPONENT_ID = 1
MAX_PHYSICS_STEP_S = 0.05

# Message ids the vehicle can stream or send on request (the dialect's numbers).
HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
SYS_STATUS = mavlink.MAVLINK_MSG_ID_SYS_STATUS
SYSTEM_TIME = mavlink.MAVLINK_MSG_ID_SYSTEM_TIME
GPS_RAW_INT = mavlink.MAVLINK_MSG_ID_GPS_RAW_INT
ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
GLOBAL_POSITION_INT = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
MISSION_CURRENT = mavlink.MAVLINK_MSG_ID_MISSION_CURRENT
VFR_HUD = mavlink.MAVLINK_MSG_ID_VFR_HUD
AUTOPILOT_VERSION = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
BATTERY_STATUS = mavlink.MAVLINK_MSG_ID_BATTERY_STATUS
HOME_POSITION = mavlink.MAVLINK_MSG_ID_HOME_POSITION
EXTENDED_SYS_STATE = mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE

#: Default stream intervals in seconds (0: only on request).
DEFAULT_RATES_S: dict[int, float] = {
    HEARTBEAT: 1.0, SYS_STATUS: 1.0, SYSTEM_TIME: 1.0, GPS_RAW_INT: 1.0, ATTITUDE: 0.25, GLOBAL_POSITION_INT: 0.1,
    MISSION_CURRENT: 1.0, VFR_HUD: 1.0, BATTERY_STATUS: 1.0, EXTENDED_SYS_STATE: 1.0, HOME_POSITION: 5.0,
}

_SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
            | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mavlink.MAV_SYS_STATUS_AHRS
            | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY | mavlink.MAV_SYS_STATUS_PREARM_CHECK)
_GPS_DEPENDENT = mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL

CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)

ARM_FORCE_MAGIC = 21196


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """Everything that defines one simulated vehicle. Positions in degrees, altitudes in metres AMSL."""

    system_id: int
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float = 0.0
    flavour: Flavour = Flavour.PX4
    limits: Limits = field(default_factory=Limits)
    settings: Settings = field(default_factory=Settings)
    rates_s: tuple[tuple[int, float], ...] = tuple(DEFAULT_RATES_S.items())
    survey_alt_m: float = 20.0
    alt_tol_m: float = 2.0
    boot_s: float = 1.0  # wall seconds of silence after a reboot
    detection_resend_s: float = 0.5  # sim seconds between resends of an unacknowledged detection
    detection_max_sends: int | None = None  # None: resend (with back-off) until acknowledged


@dataclass(frozen=True, slots=True)
class _Command:
    command: int
    params: tuple[float, float, float, float, float, float, float]  # param1..7; 5/6 in degrees
    frame: int
    confirmation: int
    is_int: bool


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
        self.detections = DetectionOutbox(resend_s=config.detection_resend_s, max_sends=config.detection_max_sends)
        self.readings_made = 0
        self.uid = 0x4D415253_0000_0000 | config.system_id
        self._frame = LocalFrame(config.home_lat_deg, config.home_lon_deg, config.home_alt_m)
        self._start_state = State()
        self._boot(0.0)

    # -- lifecycle ----------------------------------------------------------------------------------
    def _boot(self, wall_s: float, state: State | None = None) -> None:
        cfg = self.config
        settings = Settings(**{k: getattr(cfg.settings, k) for k in cfg.settings.__dataclass_fields__})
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
        return int(self._sim_s * 1000.0) & 0xFFFFFFFF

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
            return self._on_command(_as_command(msg), peer, wall_s)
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

    def _on_command(self, cmd: _Command, peer: Peer, wall_s: float) -> list[Out]:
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

    def _execute(self, cmd: _Command, peer: Peer, extra: list[Out]) -> tuple[int, str]:
        p = cmd.params
        c = cmd.command
        fc = self.fc
        if c == MavCmd.COMPONENT_ARM_DISARM:
            force = _int(p[1]) == ARM_FORCE_MAGIC
            return fc.arm(force=force) if p[0] >= 0.5 else fc.disarm(force=force)
        if c == MavCmd.NAV_TAKEOFF:  # param7 is AMSL on PX4, relative on ArduPilot; NaN means the default
            alt = p[6]
            rel = None if not math.isfinite(alt) else (alt - fc.home_position()[2] if self.flavour is Flavour.PX4 else alt)
            if rel is not None and rel < 1.0:
                rel = None  # PX4 takes an AMSL altitude below home as "use MIS_TAKEOFF_ALT"
            if self.flavour is Flavour.ARDUPILOT and fc.mode is not Mode.GUIDED:
                return MavResult.FAILED, "takeoff needs GUIDED"
            return fc.takeoff(rel)
        if c == MavCmd.NAV_LAND:
            return fc.land()
        if c == MavCmd.NAV_RETURN_TO_LAUNCH:
            return fc.rtl()
        if c == MavCmd.DO_SET_MODE:
            if self.flavour is Flavour.PX4:
                mode = decode(self.flavour, _int(p[1]), _int(p[2]))
            else:
                mode = decode(self.flavour, _int(p[1]))
            if mode is None:
                return MavResult.UNSUPPORTED, "unknown mode"
            return fc.set_mode(mode)
        if c == MavCmd.MISSION_START:
            first = _int(p[0], None)
            last = _int(p[1], None)
            if not fc.armed and self.flavour is Flavour.ARDUPILOT:
                return MavResult.DENIED, "not armed"
            return fc.start_mission(first, last)
        if c == MavCmd.DO_SET_MISSION_CURRENT:
            seq = _int(p[0], -1)
            if seq < 0:
                return MavResult.ACCEPTED, ""
            res = fc.set_current(seq)
            extra.append(self._mission_current())
            return res
        if c == MavCmd.DO_REPOSITION:
            speed = p[0] if p[0] > 0 else None
            if cmd.is_int:
                amsl = cmd.frame in AMSL_FRAMES
            else:
                amsl = True
            return fc.reposition(p[4], p[5], p[6], amsl=amsl, speed_m_s=speed)
        if c == MavCmd.DO_CHANGE_SPEED:
            return fc.change_speed(p[1])
        if c == MavCmd.DO_PAUSE_CONTINUE:
            if p[0] < 0.5:
                return fc.hold()
            return fc.start_mission() if fc.mission_state == MissionState.PAUSED else (MavResult.DENIED, "not paused")
        if c == MavCmd.DO_SET_HOME:
            if p[0] >= 0.5:
                fc.set_home_here()
            else:
                fc.set_home(p[4], p[5], p[6])
            extra.append(self._home_position())
            return MavResult.ACCEPTED, ""
        if c == MavCmd.SET_MESSAGE_INTERVAL:
            msg_id, interval_us = _int(p[0]), p[1] if math.isfinite(p[1]) else 0.0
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
        if c == MavCmd.REQUEST_MESSAGE:
            built = self._build(_int(p[0], -1))
            if built is None:
                return MavResult.UNSUPPORTED, "message not produced"
            extra.append(Out(built.msg, peer) if _int(p[0]) == AUTOPILOT_VERSION else built)
            return MavResult.ACCEPTED, ""
        if c == MavCmd.REQUEST_AUTOPILOT_CAPABILITIES:
            extra.append(Out(self._autopilot_version(), peer))
            return MavResult.ACCEPTED, ""
        if c == MavCmd.GET_HOME_POSITION:
            extra.append(self._home_position())
            return MavResult.ACCEPTED, ""
        if c == MavCmd.PREFLIGHT_REBOOT_SHUTDOWN:
            if fc.armed:
                return MavResult.DENIED, "armed"
            if _int(p[0]) == 1:
                self._reboot_requested = True
                return MavResult.ACCEPTED, ""
            return MavResult.UNSUPPORTED, ""
        if c == MavCmd.NAV_LOITER_UNLIM:
            return fc.hold()
        return MavResult.UNSUPPORTED, ""

    # -- outgoing messages --------------------------------------------------------------------------
    def _param_value(self, index: int, peer: Peer | None) -> Out:
        d = self.params.defs[index]
        msg = self.mav.param_value_encode(d.name.encode(), self.params.encode(index), d.kind, len(self.params), index)
        return Out(msg, None)  # PARAM_VALUE is broadcast, as on the real autopilots

    def _statustext(self, severity: int, text: str) -> Out:
        return Out(self.mav.statustext_encode(severity, text.encode()[:50]))

    def _heartbeat(self) -> mavlink.MAVLink_message:
        fc = self.fc
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | base_mode_flags(fc.mode)
        if fc.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if fc.failsafe and fc.in_air:
            status = mavlink.MAV_STATE_CRITICAL
        else:
            status = mavlink.MAV_STATE_ACTIVE if fc.in_air else mavlink.MAV_STATE_STANDBY
        return self.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, self.flavour.mav_autopilot, base,
                                         encode(self.flavour, fc.mode), status, 3)

    def _sys_status(self) -> mavlink.MAVLink_message:
        fc = self.fc
        present = _SENSORS | (mavlink.MAV_SYS_STATUS_GEOFENCE if not fc.fence.empty else 0)
        health = present | mavlink.MAV_SYS_STATUS_GEOFENCE
        if fc.fence_breached:
            health &= ~mavlink.MAV_SYS_STATUS_GEOFENCE
        if not fc.gps_ok:
            health &= ~_GPS_DEPENDENT
        if not fc.armable()[0]:
            health &= ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
        volts, amps = self._battery_electrics()
        return self.mav.sys_status_encode(present, present, health, 200, int(volts * 1000), int(amps * 100),
                                          round(fc.battery_frac * 100), 0, 0, 0, 0, 0, 0)

    def _battery_electrics(self) -> tuple[float, float]:
        frac = self.fc.battery_frac
        volts = 4 * (3.5 + 0.7 * frac)
        amps = 15.0 if self.fc.in_air else (1.0 if self.fc.armed else 0.3)
        return volts, amps

    def _battery_status(self) -> mavlink.MAVLink_message:
        volts, amps = self._battery_electrics()
        cell_mv = int(volts / 4 * 1000)
        cells = [cell_mv] * 4 + [65535] * 6
        consumed = int((1.0 - self.fc.battery_frac) * 5000)
        return self.mav.battery_status_encode(0, 1, 1, 32767, cells, int(amps * 100), consumed, -1,
                                              round(self.fc.battery_frac * 100))

    def _global_position(self) -> mavlink.MAVLink_message:
        fc = self.fc
        lat, lon, alt = fc.position()
        s = fc.state
        pos = codec.Position(time_s=self._sim_s, lat_deg=lat, lon_deg=lon, alt_m=alt, relative_alt_m=fc.rel_alt_m,
                             vn_m_s=s.vn_m_s, ve_m_s=s.ve_m_s, vd_m_s=-s.vu_m_s, heading_deg=s.heading_deg)
        return codec.position_to_wire(self.mav, pos)

    def _gps_raw(self) -> mavlink.MAVLink_message:
        fc = self.fc
        lat, lon, alt = fc.position()
        s = fc.state
        if not fc.gps_ok:
            return self.mav.gps_raw_int_encode(int(self._sim_s * 1e6), 1, 0, 0, 0, 65535, 65535, 65535, 65535, 0)
        cog = int(s.heading_deg * 100) % 36000
        return self.mav.gps_raw_int_encode(int(self._sim_s * 1e6), 3, codec.deg_to_e7(lat), codec.deg_to_e7(lon),
                                           codec.m_to_mm(alt), 80, 120, int(s.ground_speed_m_s * 100), cog, 14)

    def _attitude(self) -> mavlink.MAVLink_message:
        s = self.fc.state
        yaw = math.radians(((s.heading_deg + 180.0) % 360.0) - 180.0)
        pitch = -min(0.3, s.ground_speed_m_s / 50.0)
        return self.mav.attitude_encode(self.time_boot_ms(), 0.0, pitch, yaw, 0.0, 0.0, 0.0)

    def _vfr_hud(self) -> mavlink.MAVLink_message:
        s = self.fc.state
        _, _, alt = self.fc.position()
        throttle = 50 if self.fc.in_air else 0
        return self.mav.vfr_hud_encode(s.ground_speed_m_s, s.ground_speed_m_s, int(s.heading_deg) % 360, throttle,
                                       alt, s.vu_m_s)

    def _mission_current(self) -> Out:
        fc = self.fc
        total = len(fc.mission)
        state = fc.mission_state if total else MissionState.NO_MISSION
        mode = 1 if fc.mode is Mode.MISSION else (2 if total else 0)
        return Out(self.mav.mission_current_encode(fc.current_seq, total, int(state), mode))

    def _home_position(self) -> Out:
        lat, lon, alt = self.fc.home_position()
        hn, he, hu = self.fc.home
        msg = self.mav.home_position_encode(codec.deg_to_e7(lat), codec.deg_to_e7(lon), codec.m_to_mm(alt),
                                            hn, he, -hu, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                                            int(self._sim_s * 1e6))
        return Out(msg)

    def _autopilot_version(self) -> mavlink.MAVLink_message:
        version = (1 << 24) | (15 << 16) | (0 << 8) | 255  # 1.15.0 release
        return self.mav.autopilot_version_encode(CAPABILITIES, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                 0x4D41, 0x5253, self.uid)

    def _build(self, msg_id: int) -> Out | None:
        """One message of the given id (``None``: this vehicle does not produce it now)."""
        if msg_id == HEARTBEAT:
            return Out(self._heartbeat())
        if msg_id == SYS_STATUS:
            return Out(self._sys_status())
        if msg_id == SYSTEM_TIME:
            return Out(self.mav.system_time_encode(0, self.time_boot_ms()))
        if msg_id == GPS_RAW_INT:
            return Out(self._gps_raw())
        if msg_id == ATTITUDE:
            return Out(self._attitude())
        if msg_id == GLOBAL_POSITION_INT:
            return Out(self._global_position()) if self.fc.gps_ok else None
        if msg_id == MISSION_CURRENT:
            return self._mission_current()
        if msg_id == VFR_HUD:
            return Out(self._vfr_hud())
        if msg_id == BATTERY_STATUS:
            return Out(self._battery_status())
        if msg_id == EXTENDED_SYS_STATE:
            landed = int(self.fc.landed)
            return Out(self.mav.extended_sys_state_encode(0, landed))
        if msg_id == HOME_POSITION:
            return self._home_position()
        if msg_id == AUTOPILOT_VERSION:
            return Out(self._autopilot_version())
        return None

    def _detection(self, r: Reading) -> Out:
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
        reading = Reading(seq=self.detections.new_seq(), t_s=self._sim_s, lat_deg=lat, lon_deg=lon, alt_m=alt,
                          row=cell[0], col=cell[1], present=present, confidence=confidence)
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


def _int(value: float, default: int | None = 0) -> int:
    """A command parameter as an int (NaN, the "unset" value, gives ``default``)."""
    if not math.isfinite(value):
        return default  # type: ignore[return-value]
    return int(value)


def _param_name(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def _as_command(msg: Any) -> _Command:
    if msg.get_type() == "COMMAND_INT":
        x = msg.x / 1e7 if msg.frame != MavFrame.MISSION else float(msg.x)
        y = msg.y / 1e7 if msg.frame != MavFrame.MISSION else float(msg.y)
        params = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)
        return _Command(int(msg.command), tuple(float(v) for v in params), int(msg.frame), 0, True)  # type: ignore[arg-type]
    params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    return _Command(int(msg.command), tuple(float(v) for v in params), 0, int(msg.confirmation), False)  # type: ignore[arg-type]


__all__ = ["LandedState", "SimVehicle", "VehicleConfig"]
