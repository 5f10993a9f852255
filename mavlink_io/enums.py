"""One table per MAVLink code MARS uses, each member named as in the dialect (``MAV_CMD_`` + name ...).

``mavlink_io`` and ``sim_vehicle`` both use these; ``tests/mavlink_io/test_enums.py`` checks every member
against the generated dialect's constants, so a number here is the dialect's number.
"""

from __future__ import annotations

from enum import IntEnum


class MavCmd(IntEnum):
    """``MAV_CMD``: the commands MARS writes, sends or simulates."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_LOITER_TO_ALT = 31
    NAV_SPLINE_WAYPOINT = 82
    DO_SET_MODE = 176
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179
    DO_REPOSITION = 192
    DO_PAUSE_CONTINUE = 193
    DO_SET_MISSION_CURRENT = 224
    PREFLIGHT_REBOOT_SHUTDOWN = 246
    MISSION_START = 300
    COMPONENT_ARM_DISARM = 400
    GET_HOME_POSITION = 410
    SET_MESSAGE_INTERVAL = 511
    REQUEST_MESSAGE = 512
    REQUEST_AUTOPILOT_CAPABILITIES = 520
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    NAV_RALLY_POINT = 5100


class MavFrame(IntEnum):
    """``MAV_FRAME``."""

    GLOBAL = 0
    LOCAL_NED = 1
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    LOCAL_ENU = 4
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


class MavMissionType(IntEnum):
    """``MAV_MISSION_TYPE``."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MavMissionResult(IntEnum):
    """``MAV_MISSION_RESULT`` (the dialect names its members ``MAV_MISSION_`` + name)."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15

    @classmethod
    def of(cls, value: int) -> MavMissionResult | int:
        """The member for ``value``, or ``value`` itself when this table does not know it."""
        try:
            return cls(value)
        except ValueError:
            return value


class MavResult(IntEnum):
    """``MAV_RESULT`` (this dialect has no ``CANCELLED`` (6) nor ``COMMAND_UNSUPPORTED_MAV_FRAME`` (9): an ack
    carrying one of those is kept as its plain number by :meth:`of`)."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    COMMAND_LONG_ONLY = 7
    COMMAND_INT_ONLY = 8

    @classmethod
    def of(cls, value: int) -> MavResult | int:
        """The member for ``value``, or ``value`` itself when this table does not know it."""
        try:
            return cls(value)
        except ValueError:
            return value


class MavMissionState(IntEnum):
    """``MISSION_STATE`` (in ``MISSION_CURRENT``)."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


class LandedState(IntEnum):
    """``MAV_LANDED_STATE`` (in ``EXTENDED_SYS_STATE``)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


#: the dialect's constant prefix of each table (``tests/mavlink_io/test_enums.py``)
DIALECT_PREFIX: dict[type[IntEnum], str] = {
    MavCmd: "MAV_CMD_", MavFrame: "MAV_FRAME_", MavMissionType: "MAV_MISSION_TYPE_",
    MavMissionResult: "MAV_MISSION_", MavResult: "MAV_RESULT_", MavMissionState: "MISSION_STATE_",
    LandedState: "MAV_LANDED_STATE_",
}

# -- groups of codes, each defined once ------------------------------------------------------------------------
#: frames whose x/y are latitude/longitude
GLOBAL_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_INT,
                           MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT,
                           MavFrame.GLOBAL_TERRAIN_ALT_INT})
#: frames whose altitude is above mean sea level
AMSL_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.GLOBAL_INT})
#: frames whose altitude is relative to home
RELATIVE_FRAMES = frozenset({MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT})
#: the navigation commands a simulated vehicle flies
NAV_COMMANDS = frozenset({MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM, MavCmd.NAV_LOITER_TURNS,
                          MavCmd.NAV_LOITER_TIME, MavCmd.NAV_RETURN_TO_LAUNCH, MavCmd.NAV_LAND, MavCmd.NAV_TAKEOFF})
FENCE_POLYGON_COMMANDS = frozenset({MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                    MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION})
FENCE_CIRCLE_COMMANDS = frozenset({MavCmd.NAV_FENCE_CIRCLE_INCLUSION, MavCmd.NAV_FENCE_CIRCLE_EXCLUSION})
FENCE_COMMANDS = FENCE_POLYGON_COMMANDS | FENCE_CIRCLE_COMMANDS
#: commands whose x/y are a position (waypoint, loiter, landing, fence vertex or centre, rally point)
POSITIONAL_COMMANDS = frozenset({MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM, MavCmd.NAV_LOITER_TURNS,
                                 MavCmd.NAV_LOITER_TIME, MavCmd.NAV_LAND, MavCmd.NAV_TAKEOFF,
                                 MavCmd.NAV_LOITER_TO_ALT, MavCmd.NAV_SPLINE_WAYPOINT, MavCmd.NAV_RALLY_POINT}
                                | FENCE_COMMANDS)
