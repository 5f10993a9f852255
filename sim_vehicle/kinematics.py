"""A point-mass multicopter: speed, acceleration and climb limits, in a local north/east/up frame.

Positions are metres from a reference point (the vehicle's first home): ``north_m``, ``east_m`` and
``up_m`` (metres above the reference altitude). :class:`LocalFrame` converts them to WGS84 with a local
tangent plane built from the ellipsoid's radii of curvature at the reference. Its distance error grows with
the square of the distance from the reference (about 1 cm at 300 m, 0.2 m at 2 km at 45 deg latitude), and
the conversion is the exact inverse of itself, so a waypoint given in degrees is reached exactly; only the
path between waypoints differs slightly from a geodesic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

_A = 6378137.0  # WGS84 semi-major axis, m
_F = 1.0 / 298.257223563
_E2 = _F * (2.0 - _F)


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """A tangent plane at ``(lat0_deg, lon0_deg, alt0_m)``."""

    lat0_deg: float
    lon0_deg: float
    alt0_m: float = 0.0

    @property
    def _radii(self) -> tuple[float, float]:
        phi = math.radians(self.lat0_deg)
        w = math.sqrt(1.0 - _E2 * math.sin(phi) ** 2)
        meridional = _A * (1.0 - _E2) / w**3
        normal = _A / w
        return meridional, max(normal * math.cos(phi), 1e-6)

    def to_local(self, lat_deg: float, lon_deg: float, alt_m: float | None = None) -> tuple[float, float, float]:
        """``(north_m, east_m, up_m)`` of a WGS84 position (``up_m`` is 0 when ``alt_m`` is None)."""
        m, n = self._radii
        dlon = (lon_deg - self.lon0_deg + 180.0) % 360.0 - 180.0
        north = math.radians(lat_deg - self.lat0_deg) * m
        east = math.radians(dlon) * n
        up = 0.0 if alt_m is None else alt_m - self.alt0_m
        return north, east, up

    def to_global(self, north_m: float, east_m: float, up_m: float = 0.0) -> tuple[float, float, float]:
        """``(lat_deg, lon_deg, alt_m)`` of a local position."""
        m, n = self._radii
        lat = self.lat0_deg + math.degrees(north_m / m)
        lon = (self.lon0_deg + math.degrees(east_m / n) + 180.0) % 360.0 - 180.0
        return lat, lon, self.alt0_m + up_m


@dataclass(frozen=True, slots=True)
class Limits:
    """Flight envelope. Speeds in m/s, acceleration in m/s^2."""

    max_speed_m_s: float = 15.0
    accel_m_s2: float = 4.0
    climb_m_s: float = 3.0
    descent_m_s: float = 2.0
    land_m_s: float = 1.0
    vert_accel_m_s2: float = 4.0


@dataclass(frozen=True, slots=True)
class State:
    """Kinematic state: position and velocity in the local frame (velocities north/east/up)."""

    north_m: float = 0.0
    east_m: float = 0.0
    up_m: float = 0.0
    vn_m_s: float = 0.0
    ve_m_s: float = 0.0
    vu_m_s: float = 0.0
    heading_deg: float = 0.0

    @property
    def ground_speed_m_s(self) -> float:
        return math.hypot(self.vn_m_s, self.ve_m_s)


@dataclass(frozen=True, slots=True)
class Target:
    """Where to go: a local position (``None`` horizontal components hold the current position)."""

    north_m: float | None
    east_m: float | None
    up_m: float
    speed_m_s: float
    descent_m_s: float | None = None  # overrides the descent limit (landing)


def _approach(v: float, v_des: float, dv_max: float) -> float:
    if v_des > v + dv_max:
        return v + dv_max
    if v_des < v - dv_max:
        return v - dv_max
    return v_des


def step(state: State, target: Target | None, dt_s: float, limits: Limits) -> State:
    """Advance ``dt_s`` seconds towards ``target`` (``None``: brake and hover).

    The commanded speed slows down as ``sqrt(2 a d)`` near the target, so the vehicle stops on it without
    overshooting; each velocity component changes by at most the acceleration limit times ``dt_s``.
    """
    if dt_s <= 0:
        return state
    dv_h = limits.accel_m_s2 * dt_s
    if target is None or target.north_m is None or target.east_m is None:
        vn_des = ve_des = 0.0
    else:
        dn, de = target.north_m - state.north_m, target.east_m - state.east_m
        dist = math.hypot(dn, de)
        speed = min(max(target.speed_m_s, 0.0), limits.max_speed_m_s, math.sqrt(2.0 * limits.accel_m_s2 * dist))
        # Do not step past the target within one step.
        speed = min(speed, dist / dt_s)
        vn_des, ve_des = (dn / dist * speed, de / dist * speed) if dist > 1e-9 else (0.0, 0.0)
    vn = _approach(state.vn_m_s, vn_des, dv_h)
    ve = _approach(state.ve_m_s, ve_des, dv_h)
    if target is None:
        vu_des = 0.0
    else:
        dz = target.up_m - state.up_m
        descent = limits.descent_m_s if target.descent_m_s is None else target.descent_m_s
        vmax = limits.climb_m_s if dz > 0 else descent
        vu_des = math.copysign(min(vmax, math.sqrt(2.0 * limits.vert_accel_m_s2 * abs(dz)), abs(dz) / dt_s), dz)
    vu = _approach(state.vu_m_s, vu_des, limits.vert_accel_m_s2 * dt_s)
    north = state.north_m + 0.5 * (state.vn_m_s + vn) * dt_s
    east = state.east_m + 0.5 * (state.ve_m_s + ve) * dt_s
    up = state.up_m + 0.5 * (state.vu_m_s + vu) * dt_s
    heading = state.heading_deg
    if math.hypot(vn, ve) > 0.3:
        heading = math.degrees(math.atan2(ve, vn)) % 360.0
    return replace(state, north_m=north, east_m=east, up_m=up, vn_m_s=vn, ve_m_s=ve, vu_m_s=vu, heading_deg=heading)


def horizontal_distance_m(state: State, north_m: float, east_m: float) -> float:
    return math.hypot(north_m - state.north_m, east_m - state.east_m)
