"""Mission items in SI units: the one representation shared by the protocol clients, waypoints and files.

Wire integers (degE7 latitude and longitude) exist only in :mod:`mavlink_io.codec`; here positions are
degrees and metres. ``frame`` and ``command`` are MAVLink's ``MAV_FRAME`` and ``MAV_CMD`` codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from mavlink_io.enums import MavCmd, MavFrame, MavMissionType

#: the short names :mod:`mavlink_io` and its users know; each is the one table of :mod:`mavlink_io.enums`
MissionType = MavMissionType
Frame = MavFrame
Cmd = MavCmd


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item. ``param1..4`` are the command's parameters (NaN where unused); ``lat_deg``/``lon_deg``
    are 0 for non-positional commands and ``alt_m`` is in the item's ``frame`` (relative to home for frame 3/6).
    """

    seq: int
    command: int
    frame: int = Frame.GLOBAL_RELATIVE_ALT_INT
    current: bool = False
    autocontinue: bool = True
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    mission_type: int = MissionType.MISSION

    def with_seq(self, seq: int) -> MissionItem:
        return replace(self, seq=seq)

    def close_to(self, other: MissionItem, *, pos_tol_deg: float = 2e-7, alt_tol_m: float = 0.01,
                 param_tol: float = 1e-4) -> bool:
        """Equal up to wire precision (degE7 positions, float32 parameters); NaN equals NaN."""

        def same(a: float, b: float, tol: float) -> bool:
            if math.isnan(a) or math.isnan(b):
                return math.isnan(a) and math.isnan(b)
            return abs(a - b) <= tol * max(1.0, abs(a), abs(b)) if tol == param_tol else abs(a - b) <= tol

        return (
            self.seq == other.seq
            and self.command == other.command
            and self.frame == other.frame
            and self.mission_type == other.mission_type
            and bool(self.autocontinue) == bool(other.autocontinue)
            and all(same(getattr(self, p), getattr(other, p), param_tol) for p in ("param1", "param2", "param3", "param4"))
            and same(self.lat_deg, other.lat_deg, pos_tol_deg)
            and same(self.lon_deg, other.lon_deg, pos_tol_deg)
            and same(self.alt_m, other.alt_m, alt_tol_m)
        )


def missions_match(a: list[MissionItem], b: list[MissionItem]) -> bool:
    """Two missions are the same, item by item, up to wire precision (the ``current`` flag is ignored)."""
    return len(a) == len(b) and all(x.close_to(y) for x, y in zip(a, b))
