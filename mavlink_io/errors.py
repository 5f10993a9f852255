"""Errors of :mod:`mavlink_io`, and the MAVLink result codes they carry (the tables of :mod:`mavlink_io.enums`).

Every error derives from :class:`MavlinkIoError` and carries structured fields; ``str()`` is one line that names
them. The hierarchy is drawn in docs/mavlink.md ("Errors").
"""

from __future__ import annotations

from enum import IntEnum

from mavlink_io.enums import MavMissionResult, MavResult

#: ``MAV_MISSION_RESULT``: the one table in :mod:`mavlink_io.enums` (the name this module's users know).
MissionResult = MavMissionResult
#: ``MAV_RESULT``: likewise the one table.
CommandResult = MavResult


def _name(code: int) -> str:
    return code.name if isinstance(code, IntEnum) else str(code)


class MavlinkIoError(Exception):
    """Base of every error raised by :mod:`mavlink_io`."""


class UrlError(MavlinkIoError, ValueError):
    def __init__(self, url: str, reason: str) -> None:
        super().__init__(f"invalid connection URL {url!r}: {reason}")
        self.url = url
        self.reason = reason


class LinkError(MavlinkIoError):
    """The transport cannot be used (bind failed, closed, no peer address to send to)."""


class SigningKeyError(MavlinkIoError, ValueError):
    """A MAVLink 2 signing key that cannot be used; the message never contains the key."""


class TimeoutError_(MavlinkIoError, TimeoutError):
    """Nothing came back in time (a builtin :class:`TimeoutError` too)."""


class VehicleNotFoundError(TimeoutError_):
    def __init__(self, system_id: int | None, timeout_s: float) -> None:
        who = "any vehicle" if system_id is None else f"vehicle {system_id}"
        super().__init__(f"no heartbeat from {who} within {timeout_s:.1f} s")
        self.system_id = system_id
        self.timeout_s = timeout_s


class MissionTransferError(MavlinkIoError):
    """A mission upload, download or clear failed."""

    def __init__(self, message: str, *, mission_type: int = 0, seq: int | None = None) -> None:
        super().__init__(message)
        self.mission_type = mission_type
        self.seq = seq


class MissionRejectedError(MissionTransferError):
    def __init__(self, result: MissionResult | int, *, operation: str, mission_type: int = 0,
                 seq: int | None = None) -> None:
        where = "" if seq is None else f" at item {seq}"
        super().__init__(f"{operation} rejected by the vehicle{where}: MAV_MISSION_{_name(result)}",
                         mission_type=mission_type, seq=seq)
        self.result = result
        self.operation = operation


class MissionVerifyError(MissionTransferError):
    def __init__(self, message: str, *, mission_type: int = 0, seq: int | None = None) -> None:
        super().__init__(message, mission_type=mission_type, seq=seq)


class MissionTimeoutError(MissionTransferError, TimeoutError_):
    def __init__(self, *, operation: str, stage: str, attempts: int, mission_type: int = 0,
                 seq: int | None = None) -> None:
        where = "" if seq is None else f" (item {seq})"
        MissionTransferError.__init__(
            self, f"{operation} timed out waiting for {stage}{where} after {attempts} attempts",
            mission_type=mission_type, seq=seq)
        self.operation = operation
        self.stage = stage
        self.attempts = attempts


class CommandError(MavlinkIoError):
    def __init__(self, message: str, *, command: int) -> None:
        super().__init__(message)
        self.command = command


class CommandRejectedError(CommandError):
    def __init__(self, command: int, result: CommandResult | int) -> None:
        super().__init__(f"command {command} rejected: MAV_RESULT_{_name(result)}", command=command)
        self.result = result


class CommandTimeoutError(CommandError, TimeoutError_):
    def __init__(self, command: int, attempts: int) -> None:
        CommandError.__init__(self, f"no COMMAND_ACK for command {command} after {attempts} attempts",
                              command=command)
        self.attempts = attempts


class BackendError(MavlinkIoError):
    def __init__(self, operation: str, result: str, detail: str = "") -> None:
        text = f"{operation} failed: {result}" + (f" ({detail})" if detail else "")
        super().__init__(text)
        self.operation = operation
        self.result = result
