"""The commands a simulated autopilot flies (``COMMAND_LONG``/``COMMAND_INT``): each one's parameters, as each
autopilot flavour reads them, applied to the flight controller. The link's own commands (message intervals,
requested messages, reboot) and the acknowledgement are :class:`sim_vehicle.vehicle.SimVehicle`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mavlink_io.enums import AMSL_FRAMES, MavCmd, MavFrame, MavResult, MavMissionState
from sim_vehicle.flight import FlightController
from sim_vehicle.modes import Flavour, Mode, decode

#: ``COMPONENT_ARM_DISARM`` param2 that forces arming or disarming
ARM_FORCE_MAGIC = 21196


@dataclass(frozen=True, slots=True)
class Command:
    """One received command; ``params`` are param1..7, 5 and 6 in degrees for a ``COMMAND_INT``."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int
    confirmation: int
    is_int: bool

    @classmethod
    def of(cls, msg: Any) -> Command:
        """The command a ``COMMAND_LONG`` or ``COMMAND_INT`` carries."""
        if msg.get_type() == "COMMAND_INT":
            x = msg.x / 1e7 if msg.frame != MavFrame.MISSION else float(msg.x)
            y = msg.y / 1e7 if msg.frame != MavFrame.MISSION else float(msg.y)
            params = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z)
            return cls(int(msg.command), tuple(float(v) for v in params), int(msg.frame), 0, True)  # type: ignore[arg-type]
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        return cls(int(msg.command), tuple(float(v) for v in params), 0, int(msg.confirmation), False)  # type: ignore[arg-type]


def param_int(value: float, default: int | None = 0) -> int:
    """A command parameter as an int (NaN, the "unset" value, gives ``default``)."""
    if not math.isfinite(value):
        return default  # type: ignore[return-value]
    return int(value)


def fly(fc: FlightController, flavour: Flavour, cmd: Command) -> tuple[int, str] | None:
    """Apply a flight command: its ``MAV_RESULT`` and why it was refused, or ``None`` when ``cmd`` is not one."""
    p = cmd.params
    command = cmd.command
    if command == MavCmd.COMPONENT_ARM_DISARM:
        force = param_int(p[1]) == ARM_FORCE_MAGIC
        return fc.arm(force=force) if p[0] >= 0.5 else fc.disarm(force=force)
    if command == MavCmd.NAV_TAKEOFF:  # param7 is AMSL on PX4, relative on ArduPilot; NaN means the default
        alt = p[6]
        rel = None if not math.isfinite(alt) else (alt - fc.home_position()[2] if flavour is Flavour.PX4 else alt)
        if rel is not None and rel < 1.0:
            rel = None  # PX4 takes an AMSL altitude below home as "use MIS_TAKEOFF_ALT"
        if flavour is Flavour.ARDUPILOT and fc.mode is not Mode.GUIDED:
            return MavResult.FAILED, "takeoff needs GUIDED"
        return fc.takeoff(rel)
    if command == MavCmd.NAV_LAND:
        return fc.land()
    if command == MavCmd.NAV_RETURN_TO_LAUNCH:
        return fc.rtl()
    if command == MavCmd.NAV_LOITER_UNLIM:
        return fc.hold()
    if command == MavCmd.DO_SET_MODE:
        mode = decode(flavour, param_int(p[1]), param_int(p[2]) if flavour is Flavour.PX4 else None)
        if mode is None:
            return MavResult.UNSUPPORTED, "unknown mode"
        return fc.set_mode(mode)
    if command == MavCmd.MISSION_START:
        if not fc.armed and flavour is Flavour.ARDUPILOT:
            return MavResult.DENIED, "not armed"
        return fc.start_mission(param_int(p[0], None), param_int(p[1], None))
    if command == MavCmd.DO_SET_MISSION_CURRENT:
        seq = param_int(p[0], -1)
        return (MavResult.ACCEPTED, "") if seq < 0 else fc.set_current(seq)
    if command == MavCmd.DO_REPOSITION:
        amsl = cmd.frame in AMSL_FRAMES if cmd.is_int else True
        return fc.reposition(p[4], p[5], p[6], amsl=amsl, speed_m_s=p[0] if p[0] > 0 else None)
    if command == MavCmd.DO_CHANGE_SPEED:
        return fc.change_speed(p[1])
    if command == MavCmd.DO_PAUSE_CONTINUE:
        if p[0] < 0.5:
            return fc.hold()
        return fc.start_mission() if fc.mission_state == MavMissionState.PAUSED else (MavResult.DENIED, "not paused")
    if command == MavCmd.DO_SET_HOME:
        if p[0] >= 0.5:
            fc.set_home_here()
        else:
            fc.set_home(p[4], p[5], p[6])
        return MavResult.ACCEPTED, ""
    return None
