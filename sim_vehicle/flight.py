"""The simulated autopilot's flight logic: modes, arming, mission execution, failsafes. No MAVLink here.

:class:`FlightController` advances in sim time with :meth:`step` and reports what happened as
:class:`FlightEvent` values (an item reached, the mission finished, a failsafe...), which the MAVLink layer
turns into messages. Positions are local metres (see :mod:`sim_vehicle.kinematics`); altitudes given in
mission items are interpreted by frame: 3/6 relative to home, 0/5 above mean sea level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

from mavlink_io.enums import (
    AMSL_FRAMES,
    NAV_COMMANDS,
    LandedState,
    MavCmd,
    MavFrame,
    MavResult,
    MissionState,
)
from mavlink_io.items import MissionItem
from sim_vehicle.fence import Fence
from sim_vehicle.kinematics import Limits, LocalFrame, State, Target, horizontal_distance_m, step
from sim_vehicle.modes import Flavour, Mode


class EventKind(Enum):
    ITEM_REACHED = "item_reached"
    CURRENT_CHANGED = "current_changed"
    MISSION_FINISHED = "mission_finished"
    LANDED = "landed"
    DISARMED = "disarmed"
    MODE_CHANGED = "mode_changed"
    FAILSAFE = "failsafe"
    HOME_CHANGED = "home_changed"


@dataclass(frozen=True, slots=True)
class FlightEvent:
    kind: EventKind
    seq: int = -1
    text: str = ""


@dataclass(slots=True)
class Settings:
    """Tunable values (the parameter table maps onto these). SI units."""

    cruise_speed_m_s: float = 10.0
    takeoff_alt_m: float = 10.0
    acceptance_radius_m: float = 2.0
    rtl_alt_m: float = 30.0
    fence_action: int = 3  # PX4 GF_ACTION: 0 none, 1 warn, 2 hold, 3 RTL, 5 land
    battery_crit_frac: float = 0.10
    battery_emergency_frac: float = 0.05
    battery_endurance_s: float = 1800.0  # flight time on a full battery


class FlightController:
    """The autopilot of one simulated multicopter."""

    def __init__(self, frame: LocalFrame, *, flavour: Flavour = Flavour.PX4, limits: Limits | None = None,
                 settings: Settings | None = None, start: State | None = None) -> None:
        self.frame = frame
        self.flavour = flavour
        self.limits = limits or Limits()
        self.settings = settings or Settings()
        self.state = start or State()
        self.home = (self.state.north_m, self.state.east_m, self.state.up_m)
        self.ground_up_m = self.state.up_m
        self.armed = False
        self.landed = LandedState.ON_GROUND
        self.mode = Mode.HOLD
        self.hold_point: tuple[float, float, float] | None = None
        self.speed_m_s: float | None = None  # None: cruise speed
        self.battery_frac = 1.0
        self.gps_ok = True
        self.failsafe = ""
        self.mission: list[MissionItem] = []
        self.rally: list[tuple[float, float]] = []
        self.fence = Fence()
        self.fence_breached = False
        self.current_seq = 0
        self.mission_state = MissionState.NO_MISSION
        self._item_phase = "nav"  # nav -> hold -> done
        self._hold_until_s = 0.0
        self._rtl_phase = "climb"
        self._mission_last = -1
        self.t_s = 0.0
        self._events: list[FlightEvent] = []

    # -- derived state ------------------------------------------------------------------------------
    @property
    def in_air(self) -> bool:
        return self.landed != LandedState.ON_GROUND

    @property
    def rel_alt_m(self) -> float:
        return self.state.up_m - self.home[2]

    def position(self) -> tuple[float, float, float]:
        """``(lat_deg, lon_deg, alt_m)`` (AMSL)."""
        return self.frame.to_global(self.state.north_m, self.state.east_m, self.state.up_m)

    def home_position(self) -> tuple[float, float, float]:
        return self.frame.to_global(*self.home)

    @property
    def first_item(self) -> int:
        """ArduPilot keeps its home at seq 0; execution starts at 1."""
        return 1 if self.flavour is Flavour.ARDUPILOT else 0

    def armable(self) -> tuple[bool, str]:
        if not self.gps_ok:
            return False, "no GPS fix"
        if self.battery_frac <= self.settings.battery_crit_frac:
            return False, "battery too low"
        return True, ""

    def _emit(self, kind: EventKind, seq: int = -1, text: str = "") -> None:
        self._events.append(FlightEvent(kind, seq, text))

    def _set_mode(self, mode: Mode) -> None:
        if mode is not self.mode:
            self.mode = mode
            self._emit(EventKind.MODE_CHANGED, text=mode.value)

    # -- commands -----------------------------------------------------------------------------------
    def arm(self, *, force: bool = False) -> tuple[MavResult, str]:
        if self.armed:
            return MavResult.ACCEPTED, ""
        ok, why = self.armable()
        if not ok and not force:
            return MavResult.DENIED, why
        self.armed = True
        if self.landed == LandedState.ON_GROUND:
            self.set_home_here()
        return MavResult.ACCEPTED, ""

    def disarm(self, *, force: bool = False) -> tuple[MavResult, str]:
        if not self.armed:
            return MavResult.ACCEPTED, ""
        if self.in_air and not force:
            return MavResult.DENIED, "in air"
        self._disarm()
        return MavResult.ACCEPTED, ""

    def _disarm(self) -> None:
        self.armed = False
        self.landed = LandedState.ON_GROUND
        self.state = replace(self.state, vn_m_s=0.0, ve_m_s=0.0, vu_m_s=0.0)
        self._emit(EventKind.DISARMED)

    def set_home_here(self) -> None:
        self.home = (self.state.north_m, self.state.east_m, self.ground_up_m)
        self._emit(EventKind.HOME_CHANGED)

    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        self.home = self.frame.to_local(lat_deg, lon_deg, alt_m)
        self._emit(EventKind.HOME_CHANGED)

    def takeoff(self, rel_alt_m: float | None = None) -> tuple[MavResult, str]:
        if not self.armed:
            return MavResult.DENIED, "not armed"
        if not self.gps_ok:
            return MavResult.DENIED, "no GPS fix"
        alt = self.settings.takeoff_alt_m if rel_alt_m is None or not math.isfinite(rel_alt_m) else rel_alt_m
        self.hold_point = (self.state.north_m, self.state.east_m, self.home[2] + max(alt, 1.0))
        if self.landed == LandedState.ON_GROUND:
            self.landed = LandedState.TAKEOFF
        self._set_mode(Mode.TAKEOFF)
        return MavResult.ACCEPTED, ""

    def land(self) -> tuple[MavResult, str]:
        if not self.in_air:
            return MavResult.ACCEPTED, ""
        self._set_mode(Mode.LAND)
        return MavResult.ACCEPTED, ""

    def rtl(self) -> tuple[MavResult, str]:
        if not self.in_air:
            return MavResult.DENIED, "on ground"
        if not self.gps_ok:
            return MavResult.DENIED, "no GPS fix"
        self._rtl_phase = "climb"
        self._set_mode(Mode.RTL)
        return MavResult.ACCEPTED, ""

    def hold(self) -> tuple[MavResult, str]:
        self.hold_point = (self.state.north_m, self.state.east_m, self.state.up_m) if self.in_air else None
        if self.mode is Mode.MISSION and self.mission_state == MissionState.ACTIVE:
            self.mission_state = MissionState.PAUSED
        self._set_mode(Mode.HOLD if self.flavour is Flavour.PX4 or self.mode is not Mode.GUIDED else Mode.GUIDED)
        return MavResult.ACCEPTED, ""

    def set_mode(self, mode: Mode) -> tuple[MavResult, str]:
        if mode is Mode.MISSION:
            return self.start_mission()
        if mode is Mode.TAKEOFF:
            return self.takeoff()
        if mode is Mode.LAND:
            return self.land()
        if mode is Mode.RTL:
            return self.rtl()
        if mode in (Mode.HOLD, Mode.GUIDED):
            if not self.gps_ok:
                return MavResult.DENIED, "no GPS fix"
            self.hold()
            self._set_mode(mode)
            return MavResult.ACCEPTED, ""
        self.hold_point = None
        self._set_mode(mode)
        return MavResult.ACCEPTED, ""

    def reposition(self, lat_deg: float, lon_deg: float, alt_m: float | None, *, amsl: bool,
                   speed_m_s: float | None = None) -> tuple[MavResult, str]:
        """Guided go-to (``DO_REPOSITION``); ``alt_m`` AMSL when ``amsl`` else relative to home."""
        if not self.in_air:
            return MavResult.DENIED, "on ground"
        if not self.gps_ok:
            return MavResult.DENIED, "no GPS fix"
        cur_lat, cur_lon, _ = self.position()
        lat = lat_deg if math.isfinite(lat_deg) else cur_lat
        lon = lon_deg if math.isfinite(lon_deg) else cur_lon
        n, e, _ = self.frame.to_local(lat, lon)
        if alt_m is None or not math.isfinite(alt_m):
            up = self.state.up_m
        else:
            up = alt_m - self.frame.alt0_m if amsl else self.home[2] + alt_m
        if speed_m_s is not None and math.isfinite(speed_m_s) and speed_m_s > 0:
            self.speed_m_s = speed_m_s
        if self.mode is Mode.MISSION and self.mission_state == MissionState.ACTIVE:
            self.mission_state = MissionState.PAUSED
        self._set_mode(Mode.HOLD if self.flavour is Flavour.PX4 else Mode.GUIDED)
        self.hold_point = (n, e, max(up, self.ground_up_m + 1.0))
        return MavResult.ACCEPTED, ""

    def change_speed(self, speed_m_s: float) -> tuple[MavResult, str]:
        if not math.isfinite(speed_m_s) or speed_m_s == 0:
            return MavResult.DENIED, "bad speed"
        self.speed_m_s = None if speed_m_s < 0 else min(speed_m_s, self.limits.max_speed_m_s)
        return MavResult.ACCEPTED, ""

    # -- mission ------------------------------------------------------------------------------------
    def load_mission(self, items: list[MissionItem]) -> None:
        """A new mission list was accepted. If a mission was being flown, the new one is flown from its start."""
        self.mission = list(items)
        flying_mission = self.mode is Mode.MISSION and self.mission_state == MissionState.ACTIVE
        self.current_seq = self.first_item if len(self.mission) > self.first_item else 0
        self._item_phase = "nav"
        self._mission_last = -1
        if not self._executable():
            self.mission_state = MissionState.NO_MISSION
            if self.mode is Mode.MISSION:
                self.hold()
            return
        self.mission_state = MissionState.ACTIVE if flying_mission else MissionState.NOT_STARTED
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
        if self.mission_state == MissionState.COMPLETE or self.current_seq >= len(self.mission):
            self.current_seq = self.first_item
            self._item_phase = "nav"
        self.current_seq = max(self.current_seq, self.first_item)
        self.mission_state = MissionState.ACTIVE
        self._set_mode(Mode.MISSION)
        self._emit(EventKind.CURRENT_CHANGED, self.current_seq)
        return MavResult.ACCEPTED, ""

    def set_current(self, seq: int) -> tuple[MavResult, str]:
        if not 0 <= seq < len(self.mission):
            return MavResult.DENIED, "no such item"
        self.current_seq = max(seq, self.first_item) if self.flavour is Flavour.ARDUPILOT else seq
        self._item_phase = "nav"
        if self.mission_state == MissionState.COMPLETE:
            self.mission_state = MissionState.NOT_STARTED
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
            self.mission_state = MissionState.COMPLETE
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
            if self.mission_state != MissionState.ACTIVE or self.current_seq >= len(self.mission):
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

    # -- per-mode targets ---------------------------------------------------------------------------
    def _hold_target(self) -> Target | None:
        if not self.in_air:
            return None
        if self.hold_point is None:
            self.hold_point = (self.state.north_m, self.state.east_m, self.state.up_m)
        n, e, up = self.hold_point
        return Target(n, e, up, self.speed_m_s or self.settings.cruise_speed_m_s)

    def _rtl_target(self) -> Target | None:
        home_n, home_e, home_up = self.home
        if self.rally:
            home_n, home_e = min(self.rally + [(home_n, home_e)],
                                 key=lambda p: math.hypot(p[0] - self.state.north_m, p[1] - self.state.east_m))
        cruise_up = max(self.state.up_m if self._rtl_phase == "climb" else 0.0, home_up + self.settings.rtl_alt_m)
        speed = self.speed_m_s or self.settings.cruise_speed_m_s
        if self._rtl_phase == "climb":
            self._rtl_cruise_up = max(self.state.up_m, home_up + self.settings.rtl_alt_m)
            if self.state.up_m < self._rtl_cruise_up - 0.5:
                return Target(self.state.north_m, self.state.east_m, self._rtl_cruise_up, speed)
            self._rtl_phase = "return"
        if self._rtl_phase == "return":
            if horizontal_distance_m(self.state, home_n, home_e) > 1.0:
                return Target(home_n, home_e, getattr(self, "_rtl_cruise_up", cruise_up), speed)
            self._rtl_phase = "land"
        self.landed = LandedState.LANDING
        return Target(home_n, home_e, self.ground_up_m - 1.0, speed, descent_m_s=self.limits.land_m_s)

    def _target(self) -> Target | None:
        if not self.armed:
            return None
        if not self.gps_ok and self.in_air and self.mode is not Mode.LAND:
            self.failsafe = "GPS lost: landing"
            self._emit(EventKind.FAILSAFE, text=self.failsafe)
            self._set_mode(Mode.LAND)
        if self.mode is Mode.MISSION:
            return self._mission_target()
        if self.mode is Mode.RTL:
            return self._rtl_target()
        if self.mode is Mode.LAND:
            if not self.in_air:
                return None
            self.landed = LandedState.LANDING
            return Target(None, None, self.ground_up_m - 1.0, 0.0, descent_m_s=self.limits.land_m_s)
        if self.mode is Mode.TAKEOFF:
            target = self._hold_target()
            if target is not None and self.state.up_m >= target.up_m - 0.3:
                self.landed = LandedState.IN_AIR
                self._set_mode(Mode.HOLD if self.flavour is Flavour.PX4 else Mode.GUIDED)
            return target
        return self._hold_target()

    def _failsafes(self) -> None:
        if not (self.armed and self.in_air):
            self.fence_breached = False
            return
        s = self.settings
        if self.battery_frac <= s.battery_emergency_frac and self.mode is not Mode.LAND:
            self.failsafe = "battery emergency: landing"
            self._emit(EventKind.FAILSAFE, text=self.failsafe)
            self._set_mode(Mode.LAND)
        elif self.battery_frac <= s.battery_crit_frac and self.mode not in (Mode.RTL, Mode.LAND):
            self.failsafe = "battery critical: returning"
            self._emit(EventKind.FAILSAFE, text=self.failsafe)
            self._rtl_phase = "climb"
            self._set_mode(Mode.RTL)
        self.fence_breached = self.fence.breached(self.state.north_m, self.state.east_m)
        if self.gps_ok and s.fence_action and self.mode not in (Mode.RTL, Mode.LAND) and self.fence_breached:
            self.failsafe = "geofence breached"
            self._emit(EventKind.FAILSAFE, text=self.failsafe)
            if s.fence_action == 2:
                self.hold()
            elif s.fence_action == 3:
                self._rtl_phase = "climb"
                self._set_mode(Mode.RTL)
            elif s.fence_action >= 4:
                self._set_mode(Mode.LAND)

    # -- time ---------------------------------------------------------------------------------------
    def step(self, dt_s: float) -> list[FlightEvent]:
        """Advance ``dt_s`` seconds of sim time; returns what happened."""
        self.t_s += dt_s
        self._failsafes()
        target = self._target()
        if self.armed:
            self.battery_frac = max(0.0, self.battery_frac - dt_s / self.settings.battery_endurance_s
                                    * (1.0 if self.in_air else 0.1))
        if self.armed and self.in_air:
            new = step(self.state, target, dt_s, self.limits)
            if self.landed == LandedState.TAKEOFF and new.up_m - self.ground_up_m > 0.5:
                self.landed = LandedState.IN_AIR
            if new.up_m <= self.ground_up_m and new.vu_m_s <= 0 and self.landed in (LandedState.LANDING, LandedState.IN_AIR):
                new = replace(new, up_m=self.ground_up_m, vn_m_s=0.0, ve_m_s=0.0, vu_m_s=0.0)
                self.state = new
                self.landed = LandedState.ON_GROUND
                self._emit(EventKind.LANDED)
                if self.mode is Mode.MISSION:
                    self._mission_target()  # completes a NAV_LAND item
                self._disarm()
                self.hold_point = None
                if self.mode in (Mode.LAND, Mode.RTL):
                    self._set_mode(Mode.HOLD)
            else:
                self.state = replace(new, up_m=max(new.up_m, self.ground_up_m))
        events, self._events = self._events, []
        return events
