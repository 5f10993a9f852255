"""What a simulated autopilot reports: each telemetry message it streams or sends on request, built from its
flight controller's state (no sockets, no clock: the caller passes the sim time since boot).
"""

from __future__ import annotations

import math

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.enums import MavMissionState
from sim_vehicle.flight import FlightController
from sim_vehicle.modes import Flavour, Mode, base_mode_flags, encode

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


def time_boot_ms(sim_s: float) -> int:
    return int(sim_s * 1000.0) & 0xFFFFFFFF


class Reports:
    """The messages of one vehicle (``mav`` encodes as it; ``uid`` is its ``AUTOPILOT_VERSION`` uid)."""

    def __init__(self, mav: mavlink.MAVLink, flavour: Flavour, uid: int) -> None:
        self.mav = mav
        self.flavour = flavour
        self.uid = uid

    def heartbeat(self, fc: FlightController) -> mavlink.MAVLink_message:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | base_mode_flags(fc.mode)
        if fc.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if fc.failsafe and fc.in_air:
            status = mavlink.MAV_STATE_CRITICAL
        else:
            status = mavlink.MAV_STATE_ACTIVE if fc.in_air else mavlink.MAV_STATE_STANDBY
        return self.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, self.flavour.mav_autopilot, base,
                                         encode(self.flavour, fc.mode), status, 3)

    def sys_status(self, fc: FlightController) -> mavlink.MAVLink_message:
        present = _SENSORS | (mavlink.MAV_SYS_STATUS_GEOFENCE if not fc.fence.empty else 0)
        health = present | mavlink.MAV_SYS_STATUS_GEOFENCE
        if fc.fence_breached:
            health &= ~mavlink.MAV_SYS_STATUS_GEOFENCE
        if not fc.gps_ok:
            health &= ~_GPS_DEPENDENT
        if not fc.armable()[0]:
            health &= ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
        volts, amps = _battery_electrics(fc)
        return self.mav.sys_status_encode(present, present, health, 200, int(volts * 1000), int(amps * 100),
                                          round(fc.battery_frac * 100), 0, 0, 0, 0, 0, 0)

    def battery_status(self, fc: FlightController) -> mavlink.MAVLink_message:
        volts, amps = _battery_electrics(fc)
        cell_mv = int(volts / 4 * 1000)
        cells = [cell_mv] * 4 + [65535] * 6
        consumed = int((1.0 - fc.battery_frac) * 5000)
        return self.mav.battery_status_encode(0, 1, 1, 32767, cells, int(amps * 100), consumed, -1,
                                              round(fc.battery_frac * 100))

    def global_position(self, fc: FlightController, sim_s: float) -> mavlink.MAVLink_message:
        lat, lon, alt = fc.position()
        s = fc.state
        pos = codec.Position(time_s=sim_s, lat_deg=lat, lon_deg=lon, alt_m=alt, relative_alt_m=fc.rel_alt_m,
                             vn_m_s=s.vn_m_s, ve_m_s=s.ve_m_s, vd_m_s=-s.vu_m_s, heading_deg=s.heading_deg)
        return codec.position_to_wire(self.mav, pos)

    def gps_raw(self, fc: FlightController, sim_s: float) -> mavlink.MAVLink_message:
        lat, lon, alt = fc.position()
        s = fc.state
        if not fc.gps_ok:
            return self.mav.gps_raw_int_encode(int(sim_s * 1e6), 1, 0, 0, 0, 65535, 65535, 65535, 65535, 0)
        cog = int(s.heading_deg * 100) % 36000
        return self.mav.gps_raw_int_encode(int(sim_s * 1e6), 3, codec.deg_to_e7(lat), codec.deg_to_e7(lon),
                                           codec.m_to_mm(alt), 80, 120, int(s.ground_speed_m_s * 100), cog, 14)

    def attitude(self, fc: FlightController, sim_s: float) -> mavlink.MAVLink_message:
        s = fc.state
        yaw = math.radians(((s.heading_deg + 180.0) % 360.0) - 180.0)
        pitch = -min(0.3, s.ground_speed_m_s / 50.0)
        return self.mav.attitude_encode(time_boot_ms(sim_s), 0.0, pitch, yaw, 0.0, 0.0, 0.0)

    def vfr_hud(self, fc: FlightController) -> mavlink.MAVLink_message:
        s = fc.state
        _, _, alt = fc.position()
        throttle = 50 if fc.in_air else 0
        return self.mav.vfr_hud_encode(s.ground_speed_m_s, s.ground_speed_m_s, int(s.heading_deg) % 360, throttle,
                                       alt, s.vu_m_s)

    def mission_current(self, fc: FlightController) -> mavlink.MAVLink_message:
        total = len(fc.mission)
        state = fc.mission_state if total else MavMissionState.NO_MISSION
        mode = 1 if fc.mode is Mode.MISSION else (2 if total else 0)
        return self.mav.mission_current_encode(fc.current_seq, total, int(state), mode)

    def home_position(self, fc: FlightController, sim_s: float) -> mavlink.MAVLink_message:
        lat, lon, alt = fc.home_position()
        hn, he, hu = fc.home
        return self.mav.home_position_encode(codec.deg_to_e7(lat), codec.deg_to_e7(lon), codec.m_to_mm(alt),
                                             hn, he, -hu, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(sim_s * 1e6))

    def autopilot_version(self) -> mavlink.MAVLink_message:
        version = (1 << 24) | (15 << 16) | (0 << 8) | 255  # 1.15.0 release
        return self.mav.autopilot_version_encode(CAPABILITIES, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                 0x4D41, 0x5253, self.uid)

    def build(self, msg_id: int, fc: FlightController, sim_s: float) -> mavlink.MAVLink_message | None:
        """One message of the given id (``None``: this vehicle does not produce it now)."""
        if msg_id == HEARTBEAT:
            return self.heartbeat(fc)
        if msg_id == SYS_STATUS:
            return self.sys_status(fc)
        if msg_id == SYSTEM_TIME:
            return self.mav.system_time_encode(0, time_boot_ms(sim_s))
        if msg_id == GPS_RAW_INT:
            return self.gps_raw(fc, sim_s)
        if msg_id == ATTITUDE:
            return self.attitude(fc, sim_s)
        if msg_id == GLOBAL_POSITION_INT:
            return self.global_position(fc, sim_s) if fc.gps_ok else None
        if msg_id == MISSION_CURRENT:
            return self.mission_current(fc)
        if msg_id == VFR_HUD:
            return self.vfr_hud(fc)
        if msg_id == BATTERY_STATUS:
            return self.battery_status(fc)
        if msg_id == EXTENDED_SYS_STATE:
            return self.mav.extended_sys_state_encode(0, int(fc.landed))
        if msg_id == HOME_POSITION:
            return self.home_position(fc, sim_s)
        if msg_id == AUTOPILOT_VERSION:
            return self.autopilot_version()
        return None


def _battery_electrics(fc: FlightController) -> tuple[float, float]:
    volts = 4 * (3.5 + 0.7 * fc.battery_frac)
    amps = 15.0 if fc.in_air else (1.0 if fc.armed else 0.3)
    return volts, amps
