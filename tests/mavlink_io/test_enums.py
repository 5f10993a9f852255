"""Each MAVLink code table of mavlink_io/enums.py is the dialect's: every member has the dialect's number."""

from __future__ import annotations

from mavlink_io.dialect import mars as dialect
from mavlink_io.enums import DIALECT_PREFIX, FENCE_COMMANDS, GLOBAL_FRAMES, MavCmd, MavFrame


def test_every_member_is_the_dialects_constant_of_the_same_name() -> None:
    wrong = [(cls.__name__, member.name, member.value, getattr(dialect, prefix + member.name, None))
             for cls, prefix in DIALECT_PREFIX.items() for member in cls
             if getattr(dialect, prefix + member.name, None) != member.value]
    assert wrong == []


def test_the_groups_are_made_of_table_members() -> None:
    assert all(isinstance(f, MavFrame) for f in GLOBAL_FRAMES) and MavFrame.MISSION not in GLOBAL_FRAMES
    assert {int(c) for c in FENCE_COMMANDS} == {dialect.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                                dialect.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                                                dialect.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                                                dialect.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION}
    assert MavCmd(dialect.MAV_CMD_MISSION_START) is MavCmd.MISSION_START
