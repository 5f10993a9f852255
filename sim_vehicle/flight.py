"""The simulated autopilot's flight logic: commands, modes, failsafes and the step of sim time. No MAVLink here.

Its state and shared moves are :mod:`sim_vehicle.flight_state`, the mission's flight
:mod:`sim_vehicle.mission_flight`. :class:`FlightController` advances in sim time with :meth:`step` and reports
what happened as :class:`~sim_vehicle.flight_state.FlightEvent` values (an item reached, the mission finished, a
failsafe...), which the MAVLink layer turns into messages. Positions are local metres (see :mod:`sim_vehicle.kinematics`).
"""

from __future__ import annotations

import math
from dataclasses import replace

from mavlink_io.enums import LandedState, MavResult, MavMissionState
from sim_vehicle.flight_state import EventKind, FlightEvent
from sim_vehicle.kinematics import Target, horizontal_distance_m, step
from sim_vehicle.mission_flight import MissionFlight
from sim_vehicle.modes import Flavour, Mode


class FlightController(MissionFlight):
    """The autopilot of one simulated multicopter."""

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
        if self.mode is Mode.MISSION and self.mission_state == MavMissionState.ACTIVE:
            self.mission_state = MavMissionState.PAUSED
        self._set_mode(Mode.HOLD if self.flavour is Flavour.PX4 else Mode.GUIDED)
        self.hold_point = (n, e, max(up, self.ground_up_m + 1.0))
        return MavResult.ACCEPTED, ""

    # -- per-mode targets ---------------------------------------------------------------------------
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
