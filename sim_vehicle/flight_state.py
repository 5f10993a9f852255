"""What the simulated autopilot knows, and the moves every mode shares: its kinematic state, home, arming and
landed state, hold point, speed, battery and the events it reports (:class:`FlightEvent`). The base of
:class:`sim_vehicle.mission_flight.MissionFlight` and :class:`sim_vehicle.flight.FlightController`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from mavlink_io.enums import LandedState, MavResult, MavMissionState
from mavlink_io.items import MissionItem
from sim_vehicle.fence import Fence
from sim_vehicle.kinematics import Limits, LocalFrame, State, Target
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
class FlightSettings:
    """Tunable values (the parameter table maps onto these). SI units."""

    cruise_speed_m_s: float = 10.0
    takeoff_alt_m: float = 10.0
    acceptance_radius_m: float = 2.0
    rtl_alt_m: float = 30.0
    fence_action: int = 3  # PX4 GF_ACTION: 0 none, 1 warn, 2 hold, 3 RTL, 5 land
    battery_crit_frac: float = 0.10
    battery_emergency_frac: float = 0.05
    battery_endurance_s: float = 1800.0  # flight time on a full battery


class FlightState:
    """The state of one simulated multicopter's autopilot."""

    def __init__(self, frame: LocalFrame, *, flavour: Flavour = Flavour.PX4, limits: Limits | None = None,
                 settings: FlightSettings | None = None, start: State | None = None) -> None:
        self.frame = frame
        self.flavour = flavour
        self.limits = limits or Limits()
        self.settings = settings or FlightSettings()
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
        self.mission_state = MavMissionState.NO_MISSION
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

    def set_home_here(self) -> None:
        self.home = (self.state.north_m, self.state.east_m, self.ground_up_m)
        self._emit(EventKind.HOME_CHANGED)

    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        self.home = self.frame.to_local(lat_deg, lon_deg, alt_m)
        self._emit(EventKind.HOME_CHANGED)

    def hold(self) -> tuple[MavResult, str]:
        self.hold_point = (self.state.north_m, self.state.east_m, self.state.up_m) if self.in_air else None
        if self.mode is Mode.MISSION and self.mission_state == MavMissionState.ACTIVE:
            self.mission_state = MavMissionState.PAUSED
        self._set_mode(Mode.HOLD if self.flavour is Flavour.PX4 or self.mode is not Mode.GUIDED else Mode.GUIDED)
        return MavResult.ACCEPTED, ""

    def change_speed(self, speed_m_s: float) -> tuple[MavResult, str]:
        if not math.isfinite(speed_m_s) or speed_m_s == 0:
            return MavResult.DENIED, "bad speed"
        self.speed_m_s = None if speed_m_s < 0 else min(speed_m_s, self.limits.max_speed_m_s)
        return MavResult.ACCEPTED, ""

    def _hold_target(self) -> Target | None:
        if not self.in_air:
            return None
        if self.hold_point is None:
            self.hold_point = (self.state.north_m, self.state.east_m, self.state.up_m)
        n, e, up = self.hold_point
        return Target(n, e, up, self.speed_m_s or self.settings.cruise_speed_m_s)
