"""The MAVLink command protocol (``COMMAND_LONG``/``COMMAND_INT`` -> ``COMMAND_ACK``), ground-station side.

:class:`CommandTransaction` is a socket-free machine with the same shape as the mission transfers (``start``,
``on_message``, ``on_timeout``, ``deadline``, ``done``, ``result``) and runs on :func:`mavlink_io.driver.run`:

* a resend after ``timeout_s`` increments ``confirmation`` (``COMMAND_LONG``; ``COMMAND_INT`` has none), up to
  ``retries`` resends, then :class:`CommandTimeoutError`;
* ``MAV_RESULT_IN_PROGRESS`` stops the resends and waits up to ``in_progress_timeout_s`` for the final ack
  (``progress`` is kept in :attr:`CommandTransaction.progress`);
* any final result other than ``ACCEPTED`` raises :class:`CommandRejectedError` carrying the ``MAV_RESULT``.

The builders below (:func:`arm`, :func:`takeoff`, :func:`set_mode_px4`, ...) return a :class:`CommandSpec`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from mavlink_io import codec
from mavlink_io.codec import Message
from mavlink_io.dialect import mars as mavlink
from mavlink_io.enums import MavCmd, MavFrame
from mavlink_io.errors import CommandRejectedError, CommandResult, CommandTimeoutError

NAN = math.nan


class Px4Mode(IntEnum):
    """PX4 ``custom_mode``: ``main << 16 | sub << 24``; the members are (main, sub) packed as ``main | sub << 8``."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    AUTO_READY = 4 | 1 << 8
    AUTO_TAKEOFF = 4 | 2 << 8
    AUTO_LOITER = 4 | 3 << 8
    AUTO_MISSION = 4 | 4 << 8
    AUTO_RTL = 4 | 5 << 8
    AUTO_LAND = 4 | 6 << 8

    @property
    def main(self) -> int:
        return self.value & 0xFF

    @property
    def sub(self) -> int:
        return self.value >> 8

    @property
    def custom_mode(self) -> int:
        """The value PX4 puts in ``HEARTBEAT.custom_mode``."""
        return self.main << 16 | self.sub << 24


class ArduCopterMode(IntEnum):
    """ArduCopter ``custom_mode`` numbers (``HEARTBEAT.custom_mode`` and ``DO_SET_MODE`` param2)."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    CIRCLE = 7
    LAND = 9
    BRAKE = 17
    SMART_RTL = 21


@dataclass(frozen=True, slots=True)
class CommandSpec:
    """One command: ``params`` are param1..7; for ``use_int`` (``COMMAND_INT``) param5/6 are latitude/longitude
    in degrees and param7 the altitude in metres in ``frame``."""

    command: int
    params: tuple[float, float, float, float, float, float, float] = (0.0,) * 7
    use_int: bool = False
    frame: int = MavFrame.GLOBAL_RELATIVE_ALT


class CommandTransaction:
    """Send one command and wait for its ``COMMAND_ACK``. Result: the final :class:`CommandResult`."""

    def __init__(self, mav: mavlink.MAVLink, spec: CommandSpec, *, target_system: int, target_component: int = 1,
                 timeout_s: float = 1.0, retries: int = 3, in_progress_timeout_s: float = 30.0) -> None:
        if timeout_s <= 0 or retries < 0 or in_progress_timeout_s <= 0:
            raise ValueError("timeouts must be positive and retries >= 0")
        self.mav = mav
        self.spec = spec
        self.target_system = target_system
        self.target_component = target_component
        self.timeout_s = timeout_s
        self.retries = retries
        self.in_progress_timeout_s = in_progress_timeout_s
        self.deadline: float | None = None
        self.result: CommandResult | int | None = None
        self.confirmation = 0
        self.attempts = 0
        self.progress: int | None = None
        self.in_progress = False
        self._done = False

    @property
    def done(self) -> bool:
        return self._done

    def _message(self) -> Message:
        s, p = self.spec, self.spec.params
        if s.use_int:
            return self.mav.command_int_encode(
                self.target_system, self.target_component, int(s.frame), int(s.command), 0, 0, p[0], p[1], p[2],
                p[3], codec.deg_to_e7(p[4]), codec.deg_to_e7(p[5]), p[6])
        return self.mav.command_long_encode(self.target_system, self.target_component, int(s.command),
                                            self.confirmation, *p)

    def start(self, now: float) -> list[Message]:
        if self.attempts:
            raise RuntimeError("command: expected a new transaction, got one already started")
        self.attempts = 1
        self.deadline = now + self.timeout_s
        return [self._message()]

    def on_message(self, msg: Message, now: float) -> list[Message]:
        if self._done or msg.get_type() != "COMMAND_ACK" or msg.get_srcSystem() != self.target_system:
            return []
        if int(msg.command) != int(self.spec.command):
            return []
        result = CommandResult.of(int(msg.result))
        if result == CommandResult.IN_PROGRESS:
            self.in_progress = True
            self.progress = int(msg.progress)
            self.deadline = now + self.in_progress_timeout_s
            return []
        self._done = True
        self.deadline = None
        self.result = result
        if result != CommandResult.ACCEPTED:
            raise CommandRejectedError(int(self.spec.command), result)
        return []

    def on_timeout(self, now: float) -> list[Message]:
        if self._done or self.deadline is None or now < self.deadline:
            return []
        if self.in_progress or self.attempts > self.retries:
            raise CommandTimeoutError(int(self.spec.command), self.attempts)
        self.attempts += 1
        self.confirmation = min(255, self.confirmation + 1)
        self.deadline = now + self.timeout_s
        return [self._message()]


# --- builders ------------------------------------------------------------------------------------------------

def _p(*values: float) -> tuple[float, float, float, float, float, float, float]:
    padded = list(values) + [0.0] * (7 - len(values))
    return (padded[0], padded[1], padded[2], padded[3], padded[4], padded[5], padded[6])


def arm(*, force: bool = False) -> CommandSpec:
    return CommandSpec(MavCmd.COMPONENT_ARM_DISARM, _p(1.0, 21196.0 if force else 0.0))


def disarm(*, force: bool = False) -> CommandSpec:
    return CommandSpec(MavCmd.COMPONENT_ARM_DISARM, _p(0.0, 21196.0 if force else 0.0))


def takeoff(alt_m: float, *, ardupilot: bool, home_amsl_m: float | None = None) -> CommandSpec:
    """``MAV_CMD_NAV_TAKEOFF``. ArduPilot reads param7 as metres above home; PX4 reads it as metres above
    mean sea level, so for PX4 it is ``home_amsl_m + alt_m`` (NaN, "use MIS_TAKEOFF_ALT", when home is unknown)."""
    if ardupilot:
        z = alt_m
    else:
        z = NAN if home_amsl_m is None else home_amsl_m + alt_m
    return CommandSpec(MavCmd.NAV_TAKEOFF, _p(0.0, 0.0, 0.0, NAN, NAN, NAN, z))


def set_mode_px4(mode: Px4Mode) -> CommandSpec:
    return CommandSpec(MavCmd.DO_SET_MODE, _p(float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode.main),
                                             float(mode.sub)))


def set_mode_ardupilot(mode: ArduCopterMode) -> CommandSpec:
    return CommandSpec(MavCmd.DO_SET_MODE, _p(float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode)))


def mission_start(first: int = 0, last: int = 0) -> CommandSpec:
    """``MAV_CMD_MISSION_START`` (first/last 0: the whole mission)."""
    return CommandSpec(MavCmd.MISSION_START, _p(float(first), float(last)))


def set_current(seq: int) -> CommandSpec:
    return CommandSpec(MavCmd.DO_SET_MISSION_CURRENT, _p(float(seq)))


def reposition(lat_deg: float, lon_deg: float, alt_m: float, *, speed_m_s: float = -1.0,
               yaw_deg: float = NAN) -> CommandSpec:
    """``MAV_CMD_DO_REPOSITION`` as ``COMMAND_INT`` (altitude above home), switching to a guided mode."""
    flags = float(mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE)
    return CommandSpec(MavCmd.DO_REPOSITION, _p(speed_m_s, flags, 0.0, yaw_deg, lat_deg, lon_deg, alt_m),
                       use_int=True, frame=MavFrame.GLOBAL_RELATIVE_ALT)


def request_message(message_id: int) -> CommandSpec:
    return CommandSpec(MavCmd.REQUEST_MESSAGE, _p(float(message_id)))
