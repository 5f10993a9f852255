"""Flight modes and how each autopilot flavour numbers them on the wire.

PX4 packs ``custom_mode`` as ``main_mode << 16 | sub_mode << 24``; ArduCopter uses a plain mode number.
MAVSDK decides the encoding from the heartbeat's ``autopilot`` field, so each flavour must be consistent.
"""

from __future__ import annotations

from enum import Enum

from mavlink_io.dialect import mars as mavlink


class Flavour(str, Enum):
    PX4 = "px4"
    ARDUPILOT = "ardupilot"

    @property
    def mav_autopilot(self) -> int:
        return mavlink.MAV_AUTOPILOT_PX4 if self is Flavour.PX4 else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA


class Mode(str, Enum):
    """What the simulated autopilot is doing."""

    MANUAL = "manual"      # position control: holds where it is (no stick input here)
    HOLD = "hold"          # hold (loiter) at a point; PX4 reposition also flies in this mode
    GUIDED = "guided"      # ArduPilot's guided: takeoff and go-to
    TAKEOFF = "takeoff"
    MISSION = "mission"
    RTL = "rtl"
    LAND = "land"


# PX4 main modes and AUTO sub-modes (px4_custom_mode.h).
_PX4_MAIN_MANUAL, _PX4_MAIN_POSCTL, _PX4_MAIN_AUTO = 1, 3, 4
_PX4_SUB = {Mode.TAKEOFF: 2, Mode.HOLD: 3, Mode.MISSION: 4, Mode.RTL: 5, Mode.LAND: 6}
_PX4_SUB_READY = 1

# ArduCopter mode numbers.
_APM = {Mode.MANUAL: 0, Mode.MISSION: 3, Mode.GUIDED: 4, Mode.HOLD: 5, Mode.RTL: 6, Mode.LAND: 9}


def encode(flavour: Flavour, mode: Mode) -> int:
    """``custom_mode`` for the heartbeat."""
    if flavour is Flavour.PX4:
        if mode is Mode.MANUAL:
            return _PX4_MAIN_POSCTL << 16
        if mode is Mode.GUIDED:
            mode = Mode.HOLD
        return _PX4_MAIN_AUTO << 16 | _PX4_SUB[mode] << 24
    if mode is Mode.TAKEOFF:
        mode = Mode.GUIDED
    return _APM[mode]


def decode_px4(main_mode: int, sub_mode: int) -> Mode | None:
    if main_mode in (_PX4_MAIN_MANUAL, 2, _PX4_MAIN_POSCTL, 7):  # manual, altctl, posctl, stabilized
        return Mode.MANUAL
    if main_mode == _PX4_MAIN_AUTO:
        if sub_mode == _PX4_SUB_READY:
            return Mode.HOLD
        for mode, sub in _PX4_SUB.items():
            if sub == sub_mode:
                return mode
    return None


def decode(flavour: Flavour, custom_mode: int, sub_mode: int | None = None) -> Mode | None:
    """The mode a ``DO_SET_MODE``/``SET_MODE`` asks for, or ``None`` when this flavour has no such mode.

    For PX4, ``DO_SET_MODE`` carries main and sub mode separately (``sub_mode`` given); ``SET_MODE`` carries
    the packed ``custom_mode`` (``sub_mode`` None).
    """
    if flavour is Flavour.PX4:
        if sub_mode is None:
            return decode_px4((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)
        return decode_px4(custom_mode, sub_mode)
    for mode, number in _APM.items():
        if number == custom_mode:
            return mode
    if custom_mode in (2, 5, 16, 17):  # alt_hold, loiter, poshold, brake
        return Mode.HOLD
    return None


def base_mode_flags(mode: Mode) -> int:
    """MAV_MODE_FLAG bits other than armed and custom-mode-enabled."""
    stabilize, guided, auto = (mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED, mavlink.MAV_MODE_FLAG_GUIDED_ENABLED,
                               mavlink.MAV_MODE_FLAG_AUTO_ENABLED)
    if mode is Mode.MANUAL:
        return stabilize | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode in (Mode.MISSION, Mode.RTL, Mode.LAND, Mode.TAKEOFF):
        return stabilize | guided | auto
    return stabilize | guided
