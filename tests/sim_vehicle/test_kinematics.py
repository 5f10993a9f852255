"""The point-mass model and the local tangent plane, against closed forms and as properties."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from mission.grid import geodesic_distance_m
from sim_vehicle.kinematics import Limits, LocalFrame, State, Target, step

LIMITS = Limits()


@given(lat=st.floats(-80, 80), lon=st.floats(-180, 180), north=st.floats(-3000, 3000),
       east=st.floats(-3000, 3000), up=st.floats(-100, 500))
def test_local_frame_round_trip_is_exact(lat: float, lon: float, north: float, east: float, up: float) -> None:
    frame = LocalFrame(lat, lon, 100.0)
    la, lo, alt = frame.to_global(north, east, up)
    n2, e2, u2 = frame.to_local(la, lo, alt)
    assert math.isclose(u2, up, abs_tol=1e-6)
    assert math.isclose(n2, north, abs_tol=1e-6) and math.isclose(e2, east, abs_tol=1e-6)
    assert math.isclose(alt, 100.0 + up, abs_tol=1e-9)


@given(lat=st.floats(-70, 70), north=st.floats(-2000, 2000), east=st.floats(-2000, 2000))
def test_local_distances_match_the_geodesic_up_to_a_quadratic_error(lat: float, north: float, east: float) -> None:
    # The tangent plane's error grows with the square of the distance from its origin: ~1 cm at 300 m.
    frame = LocalFrame(lat, 10.0)
    la, lo, _ = frame.to_global(north, east)
    d = math.hypot(north, east)
    assert abs(geodesic_distance_m(lat, 10.0, la, lo) - d) <= 1e-7 * d * d + 1e-3


@settings(max_examples=25, deadline=None)
@given(north=st.floats(-150, 150), east=st.floats(-150, 150), up=st.floats(1, 60), speed=st.floats(2, 20))
def test_flight_respects_limits_and_stops_on_the_target(north: float, east: float, up: float, speed: float) -> None:
    s = State()
    target = Target(north, east, up, speed)
    dt = 0.05
    cap = min(speed, LIMITS.max_speed_m_s)
    for _ in range(4000):
        new = step(s, target, dt, LIMITS)
        assert new.ground_speed_m_s <= cap + 1e-6
        assert -LIMITS.descent_m_s - 1e-9 <= new.vu_m_s <= LIMITS.climb_m_s + 1e-9
        assert abs(new.vn_m_s - s.vn_m_s) <= LIMITS.accel_m_s2 * dt + 1e-9
        assert abs(new.ve_m_s - s.ve_m_s) <= LIMITS.accel_m_s2 * dt + 1e-9
        s = new
        if math.hypot(north - s.north_m, east - s.east_m) < 0.05 and abs(up - s.up_m) < 0.05 \
                and s.ground_speed_m_s < 0.05:
            break
    else:
        raise AssertionError(f"never settled: {s}")


def test_straight_leg_takes_the_closed_form_time() -> None:
    # 200 m at 10 m/s with 4 m/s^2: accelerate 2.5 s (12.5 m), cruise 17.5 s (175 m), brake 2.5 s (12.5 m).
    s, t = State(up_m=10.0), 0.0
    target = Target(200.0, 0.0, 10.0, 10.0)
    while math.hypot(200.0 - s.north_m, s.east_m) > 0.01 or s.ground_speed_m_s > 0.01:
        s = step(s, target, 0.01, LIMITS)
        t += 0.01
    assert math.isclose(t, 22.5, rel_tol=0.03)
