"""Checks around a flight: before it (is the mission where the vehicle is?) and during it (did the vehicle stop
flying it?). Sans-IO: the CLI feeds messages and acts on the answers.

* :func:`first_waypoint_distance_m`: how far the mission's first waypoint is from the vehicle's home. A mission
  planned for another place (a survey of Munich sent to a vehicle at Zurich) is refused before arming, not
  found out after 26 minutes of waiting. The default limit, 900 m, is PX4's ``MIS_DIST_1WP``.
* :class:`FlightWatch`: from HEARTBEAT, EXTENDED_SYS_STATE, SYS_STATUS, FENCE_STATUS and MISSION_CURRENT, the
  reason a mission has ended early: the vehicle disarmed, landed (or is landing) before its last item, or
  breached its fence.
"""

from __future__ import annotations

from collections.abc import Sequence

from pyproj import Geod

from mavlink_io.codec import Message
from mavlink_io.dialect import mars as mavlink
from mavlink_io.enums import LandedState, MavMissionState
from mavlink_io.items import Cmd, MissionItem
from mavlink_io.waypoints import MissionPlan, has_home_item

DEFAULT_MAX_START_DISTANCE_M = 900.0
_ENDS_ON_GROUND = (Cmd.NAV_LAND, Cmd.NAV_RETURN_TO_LAUNCH)


def first_waypoint(plan: MissionPlan) -> MissionItem | None:
    """The first item the vehicle flies to a position (a waypoint or a land point), not ArduPilot's home item."""
    items = plan.mission[1:] if has_home_item(plan) else plan.mission
    for it in items:
        if it.command in (Cmd.NAV_WAYPOINT, Cmd.NAV_LAND, Cmd.NAV_LOITER_UNLIM) and \
                (it.lat_deg, it.lon_deg) != (0.0, 0.0):
            return it
    return None


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Geodesic distance on WGS84."""
    return float(Geod(ellps="WGS84").inv(lon1_deg, lat1_deg, lon2_deg, lat2_deg)[2])


def first_waypoint_distance_m(plan: MissionPlan, home_lat_deg: float, home_lon_deg: float) -> float | None:
    """Metres from the vehicle's home to the mission's first waypoint (``None`` if the mission has none)."""
    wp = first_waypoint(plan)
    return None if wp is None else distance_m(home_lat_deg, home_lon_deg, wp.lat_deg, wp.lon_deg)


class FlightWatch:
    """Watches one vehicle fly ``mission``; each observation returns why the mission ended early (``None`` while
    all is well). :meth:`feed` takes MAVLink messages; the ``on_*`` methods take what another backend (MAVSDK)
    reports. Landing or disarming once the last item is active is the mission's own end when that item is a
    land or return-to-launch."""

    def __init__(self, mission: Sequence[MissionItem]) -> None:
        self.last_seq = len(mission) - 1
        self.lands_at_end = bool(mission) and mission[-1].command in _ENDS_ON_GROUND
        self.was_armed = False
        self.was_in_air = False
        self.current_seq = 0
        self.complete = False

    def _ending(self) -> bool:
        return self.complete or (self.lands_at_end and self.current_seq >= self.last_seq)

    def on_current(self, seq: int, *, complete: bool = False) -> None:
        self.current_seq = seq
        self.complete = self.complete or complete

    def on_armed(self, armed: bool) -> str | None:
        if armed:
            self.was_armed = True
        elif self.was_armed and not self._ending():
            return f"the vehicle disarmed at item {self.current_seq} of {self.last_seq + 1}"
        return None

    def on_landed_state(self, state: int) -> str | None:
        """``state`` is a ``MAV_LANDED_STATE``."""
        if state == LandedState.IN_AIR:
            self.was_in_air = True
        elif self.was_in_air and not self._ending() and state in (LandedState.ON_GROUND,
                                                                  LandedState.LANDING):
            what = "landed" if state == LandedState.ON_GROUND else "is landing"
            return f"the vehicle {what} at item {self.current_seq} of {self.last_seq + 1}"
        return None

    def feed(self, msg: Message) -> str | None:
        name = msg.get_type()
        if name == "MISSION_CURRENT":
            self.on_current(int(msg.seq), complete=getattr(msg, "mission_state", 0) == MavMissionState.COMPLETE)
        elif name == "HEARTBEAT":
            return self.on_armed(bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
        elif name == "EXTENDED_SYS_STATE":
            return self.on_landed_state(int(msg.landed_state))
        elif name == "FENCE_STATUS":
            if int(msg.breach_status):
                return f"the vehicle breached its fence (breach type {int(msg.breach_type)})"
        elif name == "SYS_STATUS":
            fence = mavlink.MAV_SYS_STATUS_GEOFENCE
            if msg.onboard_control_sensors_enabled & fence and not msg.onboard_control_sensors_health & fence:
                return "the vehicle breached its fence (SYS_STATUS: geofence unhealthy)"
        return None


WATCHED = frozenset({"MISSION_CURRENT", "HEARTBEAT", "EXTENDED_SYS_STATE", "FENCE_STATUS", "SYS_STATUS"})
