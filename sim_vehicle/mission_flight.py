"""Flying the mission list: loading it, starting, jumping to an item, and each item's flight (waypoints,
loiters, takeoff, landing, return; ``DO_CHANGE_SPEED`` and ``DO_SET_HOME`` done on the way, other ``DO_``
commands passed). Altitudes in mission items are interpreted by frame: 3/6 relative to home, 0/5 above mean sea
level. The base of :class:`sim_vehicle.flight.FlightController`.
"""

from __future__ import annotations

import math

from mavlink_io.enums import AMSL_FRAMES, NAV_COMMANDS, LandedState, MavCmd, MavFrame, MavResult, MavMissionState
from mavlink_io.items import MissionItem
from sim_vehicle.flight_state import EventKind, FlightState
from sim_vehicle.kinematics import Target, horizontal_distance_m
from sim_vehicle.modes import Flavour, Mode


class MissionFlight(FlightState):
    """An autopilot that flies its mission list (``mission``, ``current_seq``, ``mission_state``)."""

    def load_mission(self, items: list[MissionItem]) -> None:
        """A new mission list was accepted. If a mission was being flown, the new one is flown from its start."""
        self.mission = list(items)
        flying_mission = self.mode is Mode.MISSION and self.mission_state == MavMissionState.ACTIVE
        self.current_seq = self.first_item if len(self.mission) > self.first_item else 0
        self._item_phase = "nav"
        self._mission_last = -1
        if not self._executable():
            self.mission_state = MavMissionState.NO_MISSION
            if self.mode is Mode.MISSION:
                self.hold()
            return
        self.mission_state = MavMissionState.ACTIVE if flying_mission else MavMissionState.NOT_STARTED
        self._emit(EventKind.CURRENT_CHANGED, self.current_seq)

    def _executable(self) -> bool:
        return len(self.mission) > self.first_item

    def set_rally(self, points: list[tuple[float, float]]) -> None:
        self.rally = list(points)

    def start_mission(self, first: int | None = None, last: int | None = None) -> tuple[MavResult, str]:
        if not self._executable():
            return MavResult.DENIED, "no mission"
        if not self.gps_ok:
            return MavResult.DENIED, "no GPS fix"
        if first is not None and first > 0:
            if first >= len(self.mission):
                return MavResult.DENIED, "bad first item"
            self.current_seq = first
            self._item_phase = "nav"
        self._mission_last = last if last is not None and last > 0 else -1
        if self.mission_state == MavMissionState.COMPLETE or self.current_seq >= len(self.mission):
            self.current_seq = self.first_item
            self._item_phase = "nav"
        self.current_seq = max(self.current_seq, self.first_item)
        self.mission_state = MavMissionState.ACTIVE
        self._set_mode(Mode.MISSION)
        self._emit(EventKind.CURRENT_CHANGED, self.current_seq)
        return MavResult.ACCEPTED, ""

    def set_current(self, seq: int) -> tuple[MavResult, str]:
        if not 0 <= seq < len(self.mission):
            return MavResult.DENIED, "no such item"
        self.current_seq = max(seq, self.first_item) if self.flavour is Flavour.ARDUPILOT else seq
        self._item_phase = "nav"
        if self.mission_state == MavMissionState.COMPLETE:
            self.mission_state = MavMissionState.NOT_STARTED
        self._emit(EventKind.CURRENT_CHANGED, self.current_seq)
        return MavResult.ACCEPTED, ""

    def _item_target(self, item: MissionItem) -> tuple[float, float, float]:
        """Local target of a positional item (missing lat/lon: here; missing alt: current altitude)."""
        if item.frame == MavFrame.MISSION or (item.lat_deg == 0.0 and item.lon_deg == 0.0) or not (
                math.isfinite(item.lat_deg) and math.isfinite(item.lon_deg)):
            n, e = self.state.north_m, self.state.east_m
            if self.hold_point is not None:  # where the previous item left the vehicle
                n, e = self.hold_point[0], self.hold_point[1]
        else:
            n, e, _ = self.frame.to_local(item.lat_deg, item.lon_deg)
        if not math.isfinite(item.alt_m) or item.frame == MavFrame.MISSION:
            up = self.state.up_m
        elif item.frame in AMSL_FRAMES:
            up = item.alt_m - self.frame.alt0_m
        else:
            up = self.home[2] + item.alt_m
        return n, e, up

    def _advance(self) -> None:
        """Go to the next item, or finish."""
        last = self._mission_last if 0 <= self._mission_last < len(self.mission) else len(self.mission) - 1
        if self.current_seq >= last:
            self.mission_state = MavMissionState.COMPLETE
            self._emit(EventKind.MISSION_FINISHED, self.current_seq)
            if self.mode is Mode.MISSION and self.in_air:
                if self.hold_point is None:
                    self.hold_point = (self.state.north_m, self.state.east_m, self.state.up_m)
                self._set_mode(Mode.HOLD if self.flavour is Flavour.PX4 else Mode.GUIDED)
            return
        self.current_seq += 1
        self._item_phase = "nav"
        self._emit(EventKind.CURRENT_CHANGED, self.current_seq)

    def _mission_target(self) -> Target | None:
        """Run the current item; returns where to fly (None: brake)."""
        for _ in range(len(self.mission) + 1):  # non-NAV items complete at once
            if self.mission_state != MavMissionState.ACTIVE or self.current_seq >= len(self.mission):
                return self._hold_target()
            item = self.mission[self.current_seq]
            cmd = item.command
            if cmd == MavCmd.DO_CHANGE_SPEED:
                self.change_speed(item.param2)
                self._advance()
                continue
            if cmd == MavCmd.DO_SET_HOME:
                if item.param1 >= 1:
                    self.set_home_here()
                else:
                    self.set_home(item.lat_deg, item.lon_deg, item.alt_m)
                self._advance()
                continue
            if cmd not in NAV_COMMANDS:
                self._advance()  # other DO_ commands (camera, gimbal...) have nothing to simulate
                continue
            return self._nav_item(item)
        return self._hold_target()

    def _reached(self, seq: int) -> None:
        self._emit(EventKind.ITEM_REACHED, seq)

    def _nav_item(self, item: MissionItem) -> Target | None:
        speed = self.speed_m_s or self.settings.cruise_speed_m_s
        cmd = item.command
        if cmd == MavCmd.NAV_RETURN_TO_LAUNCH:
            self._reached(self.current_seq)
            self._advance()
            self._rtl_phase = "climb"
            self._set_mode(Mode.RTL)
            return None
        if cmd == MavCmd.NAV_LAND:
            n, e, _ = self._item_target(item)
            if self._item_phase == "nav":
                if horizontal_distance_m(self.state, n, e) > self.settings.acceptance_radius_m:
                    return Target(n, e, self.state.up_m, speed)
                self._item_phase = "descend"
            if self.landed == LandedState.ON_GROUND:
                self._reached(self.current_seq)
                self._advance()
                return None
            self.landed = LandedState.LANDING
            return Target(n, e, self.ground_up_m - 1.0, speed, descent_m_s=self.limits.land_m_s)
        n, e, up = self._item_target(item)
        if cmd == MavCmd.NAV_TAKEOFF:
            n, e = self.state.north_m, self.state.east_m
            if self.hold_point is not None and self._item_phase == "climb":
                n, e = self.hold_point[0], self.hold_point[1]
            if self._item_phase == "nav":
                self._item_phase = "climb"
                self.hold_point = (n, e, up)
                if self.landed == LandedState.ON_GROUND:
                    self.landed = LandedState.TAKEOFF
            if self.state.up_m >= up - 0.5:
                self._reached(self.current_seq)
                self._advance()
            return Target(n, e, up, speed)
        if self.landed == LandedState.ON_GROUND:
            self.landed = LandedState.TAKEOFF  # implicit takeoff: climb first, then go
        if self._item_phase == "nav":
            if self.rel_alt_m < min(self.settings.takeoff_alt_m, up - self.home[2]) - 0.5:
                climb_to = self.home[2] + min(self.settings.takeoff_alt_m, up - self.home[2])
                return Target(self.state.north_m, self.state.east_m, climb_to, speed)
            radius = item.param2 if cmd == MavCmd.NAV_WAYPOINT and item.param2 > 0 else self.settings.acceptance_radius_m
            close = horizontal_distance_m(self.state, n, e) <= radius and abs(self.state.up_m - up) <= max(1.0, radius)
            if not close:
                return Target(n, e, up, speed)
            self._reached(self.current_seq)
            self.hold_point = (n, e, up)
            if cmd == MavCmd.NAV_LOITER_UNLIM:
                self._item_phase = "forever"
            elif cmd == MavCmd.NAV_LOITER_TIME:
                self._item_phase = "hold"
                self._hold_until_s = self.t_s + max(0.0, item.param1)
            elif cmd == MavCmd.NAV_WAYPOINT and item.param1 > 0:
                self._item_phase = "hold"
                self._hold_until_s = self.t_s + item.param1
            else:
                self._advance()
                return Target(n, e, up, speed)
        if self._item_phase == "hold" and self.t_s >= self._hold_until_s:
            self._advance()
        return Target(n, e, up, speed)
