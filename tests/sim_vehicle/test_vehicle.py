"""One simulated vehicle without sockets: commands, parameters, streams, flight, sensor and faults."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.items import MissionItem
from mission.grid import Grid, geodesic_distance_m
from mission.environment import Environment
from mission.scenario import STUDY_GRID, Scenario
from mission.sensor import SensorModel
from sim_vehicle.flight_state import FlightSettings
from sim_vehicle.modes import Flavour
from sim_vehicle.sensor import NoisySensor, PassTracker
from sim_vehicle.vehicle import SimVehicle, VehicleConfig
from tests.sim_vehicle.harness import GCS_COMP, GCS_SYS, Harness, of_type

GRID = Grid(STUDY_GRID)
HOME = tuple(float(v) for v in GRID.cell_center(2, 0))
SURVEY_ALT = 10.0


def _vehicle(system_id: int = 1, *, flavour: Flavour = Flavour.PX4, targets: frozenset = frozenset(),
             fp: float = 0.0, fn: float = 0.0, seed: int = 0) -> SimVehicle:
    cfg = VehicleConfig(system_id=system_id, home_lat_deg=HOME[0], home_lon_deg=HOME[1],
                        home_alt_m=STUDY_GRID.origin_alt_m, flavour=flavour,
                        settings=FlightSettings(takeoff_alt_m=SURVEY_ALT), survey_alt_m=SURVEY_ALT)
    truth = Environment(Scenario(grid=STUDY_GRID, targets=tuple(targets), sensor=SensorModel(fp, fn)), seed=0)
    sensor = NoisySensor(truth, rng=seed)
    tracker = PassTracker(GRID, survey_alt_m=SURVEY_ALT, alt_tol_m=2.0)
    return SimVehicle(cfg, sensor=sensor, tracker=tracker)


def _upload(h: Harness, items: list[MissionItem], mission_type: int = 0) -> int:
    out = h.send(h.mav.mission_count_encode(h.v.system_id, 1, len(items), mission_type))
    while True:
        msg = out[0].msg
        if msg.get_type() == "MISSION_ACK":
            return int(msg.type)
        out = h.send(codec.item_to_int(h.mav, items[msg.seq], target_system=h.v.system_id, target_component=1))


def _row_mission(row: int, cols: range, alt: float = SURVEY_ALT) -> list[MissionItem]:
    items = [MissionItem(seq=0, command=22, frame=6, lat_deg=HOME[0], lon_deg=HOME[1], alt_m=alt)]
    for c in cols:
        lat, lon = (float(v) for v in GRID.cell_center(row, c))
        items.append(MissionItem(seq=len(items), command=16, frame=6, lat_deg=lat, lon_deg=lon, alt_m=alt))
    return items


def _fly(h: Harness, items: list[MissionItem], max_wall_s: float = 30.0) -> None:
    assert _upload(h, items) == mavlink.MAV_MISSION_ACCEPTED
    assert h.ack_result(h.command(400, 1), 400) == mavlink.MAV_RESULT_ACCEPTED
    assert h.ack_result(h.command(300, 0, 0), 300) == mavlink.MAV_RESULT_ACCEPTED
    h.run_until(lambda: h.v.fc.mission_state == 5, max_wall_s=max_wall_s)


# -- commands and identity ------------------------------------------------------------------------------

def test_every_command_is_acked_to_the_real_sender_and_unknown_is_unsupported() -> None:
    h = Harness(_vehicle())
    outs = h.command(31337)
    [ack] = of_type(outs, "COMMAND_ACK")
    assert (ack.result, ack.target_system, ack.target_component) == (mavlink.MAV_RESULT_UNSUPPORTED, GCS_SYS, GCS_COMP)
    assert all(o.to == h.peer for o in outs)


def test_messages_for_another_system_are_ignored() -> None:
    h = Harness(_vehicle(system_id=2))
    msg = h.wire(h.mav.command_long_encode(3, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert not h.v.accepts(msg)
    assert h.v.accepts(h.wire(h.mav.command_long_encode(0, 0, 400, 0, 1, 0, 0, 0, 0, 0, 0)))
    assert h.v.accepts(h.wire(h.mav.command_long_encode(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)))


def test_autopilot_version_has_mission_int_and_heartbeat_says_px4_quadrotor() -> None:
    h = Harness(_vehicle())
    outs = h.command(512, 148)
    assert h.ack_result(outs, 512) == mavlink.MAV_RESULT_ACCEPTED
    [ver] = of_type(outs, "AUTOPILOT_VERSION")
    assert ver.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    [hb] = of_type(h.run(0.05), "HEARTBEAT")
    assert (hb.type, hb.autopilot) == (mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4)
    assert hb.custom_mode == (4 << 16 | 3 << 24)  # AUTO.LOITER (hold)


def test_param_set_is_echoed_and_drives_the_flight_setting() -> None:
    h = Harness(_vehicle())
    outs = h.send(h.mav.param_set_encode(1, 1, b"MIS_TAKEOFF_ALT", 17.5, 9))
    [pv] = of_type(outs, "PARAM_VALUE")
    assert pv.param_id == "MIS_TAKEOFF_ALT" and pv.param_value == pytest.approx(17.5)
    assert h.v.fc.settings.takeoff_alt_m == pytest.approx(17.5)
    listing = of_type(h.send(h.mav.param_request_list_encode(1, 1)), "PARAM_VALUE")
    assert len(listing) == listing[0].param_count and sorted(p.param_index for p in listing) == list(range(len(listing)))
    assert h.send(h.mav.param_set_encode(1, 1, b"NO_SUCH_PARAM", 1.0, 9)) == []


def test_set_message_interval_changes_the_stream_rate() -> None:
    h = Harness(_vehicle())
    h.run(1.0)
    before = len(of_type(h.run(2.0), "GLOBAL_POSITION_INT"))
    assert h.ack_result(h.command(511, 33, 500_000), 511) == mavlink.MAV_RESULT_ACCEPTED
    h.run(0.5)
    after = len(of_type(h.run(2.0), "GLOBAL_POSITION_INT"))
    assert before == pytest.approx(20, abs=2) and after == pytest.approx(4, abs=1)
    h.command(511, 33, -1)
    h.run(0.2)
    assert of_type(h.run(1.0), "GLOBAL_POSITION_INT") == []


def test_resent_command_is_acked_again_without_running_twice() -> None:
    h = Harness(_vehicle())
    h.command(400, 1)
    h.ack_result(h.command(22), 22)
    h.run(0.5)
    alt_goal = h.v.fc.hold_point
    assert h.ack_result(h.command(22, confirmation=1), 22) == mavlink.MAV_RESULT_ACCEPTED
    assert h.v.fc.hold_point == alt_goal


# -- flight ---------------------------------------------------------------------------------------------

def test_arming_is_refused_without_gps_and_disarm_refused_in_air() -> None:
    h = Harness(_vehicle())
    h.v.set_gps(False)
    assert h.ack_result(h.command(400, 1), 400) == mavlink.MAV_RESULT_DENIED
    status = of_type(h.run(1.1), "SYS_STATUS")[-1]
    assert not status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    h.v.set_gps(True)
    assert h.ack_result(h.command(400, 1), 400) == mavlink.MAV_RESULT_ACCEPTED
    h.command(22)
    h.run(1.0)
    assert h.ack_result(h.command(400, 0), 400) == mavlink.MAV_RESULT_DENIED


def test_takeoff_climbs_to_the_takeoff_altitude_within_the_climb_limit() -> None:
    h = Harness(_vehicle())
    h.command(400, 1)
    h.command(22)
    h.run(1.0)
    assert 0.0 < h.v.fc.rel_alt_m <= h.v.config.limits.climb_m_s * 1.0 + 0.1
    h.run(6.0)
    assert h.v.fc.rel_alt_m == pytest.approx(SURVEY_ALT, abs=0.3)
    [ess] = of_type(h.run(1.0), "EXTENDED_SYS_STATE")[-1:]
    assert ess.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR


def test_mission_reaches_every_item_in_order_and_reports_mission_current() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    items = _row_mission(2, range(1, 9))
    _fly(h, items)
    reached = [m.seq for m in of_type(h.out, "MISSION_ITEM_REACHED")]
    assert reached == list(range(len(items)))
    current = of_type(h.out, "MISSION_CURRENT")[-1]
    assert (current.total, current.mission_state) == (len(items), mavlink.MISSION_STATE_COMPLETE)
    lat, lon, _ = h.v.fc.position()
    assert GRID.cell_of(lat, lon) == (2, 8)


def test_waypoint_hold_time_and_speed_change_are_honoured() -> None:
    h = Harness(_vehicle(), speedup=1.0)
    lat, lon = (float(v) for v in GRID.cell_center(2, 8))
    items = [MissionItem(seq=0, command=22, frame=6, alt_m=SURVEY_ALT),
             MissionItem(seq=1, command=178, frame=2, param1=1, param2=4.0, param3=-1),
             MissionItem(seq=2, command=16, frame=6, param1=3.0, lat_deg=lat, lon_deg=lon, alt_m=SURVEY_ALT)]
    assert _upload(h, items) == 0
    h.command(400, 1)
    h.command(300)
    h.run_until(lambda: h.v.fc.rel_alt_m > SURVEY_ALT - 0.6, max_wall_s=15)
    h.run(4.0)
    assert h.v.fc.state.ground_speed_m_s == pytest.approx(4.0, abs=0.05)
    t0 = None

    def reached() -> bool:
        return any(m.seq == 2 for m in of_type(h.out, "MISSION_ITEM_REACHED"))
    h.run_until(reached, max_wall_s=20)
    t0 = h.wall_s
    h.run_until(lambda: h.v.fc.mission_state == 5, max_wall_s=10)
    assert h.wall_s - t0 == pytest.approx(3.0, abs=0.1)


def test_land_rtl_and_reposition() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    h.command(400, 1)
    h.command(22)
    h.run(1.0)
    lat, lon = (float(v) for v in GRID.cell_center(0, 8))
    outs = h.send(h.mav.command_int_encode(1, 1, 6, 192, 0, 0, -1, 0, 0, math.nan, codec.deg_to_e7(lat),
                                           codec.deg_to_e7(lon), 15.0))
    assert h.ack_result(outs, 192) == mavlink.MAV_RESULT_ACCEPTED
    h.run(2.0)
    here = h.v.fc.position()
    assert GRID.cell_of(here[0], here[1]) == (0, 8) and h.v.fc.rel_alt_m == pytest.approx(15.0, abs=0.3)
    assert h.ack_result(h.command(20), 20) == mavlink.MAV_RESULT_ACCEPTED
    h.run_until(lambda: not h.v.fc.armed, max_wall_s=20)
    lat_h, lon_h, _ = h.v.fc.position()
    assert (lat_h, lon_h) == pytest.approx(HOME, abs=2e-6)
    assert of_type(h.out, "STATUSTEXT")


def test_set_current_jumps_and_pause_resumes() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    items = _row_mission(2, range(1, 9))
    _upload(h, items)
    outs = h.command(224, 5)
    assert h.ack_result(outs, 224) == 0 and of_type(outs, "MISSION_CURRENT")[0].seq == 5
    h.command(400, 1)
    h.command(300)
    h.run_until(lambda: h.v.fc.mission_state == 5, max_wall_s=30)
    assert [m.seq for m in of_type(h.out, "MISSION_ITEM_REACHED")] == [5, 6, 7, 8]
    assert h.ack_result(h.command(224, 99), 224) == mavlink.MAV_RESULT_DENIED


# -- sensor ---------------------------------------------------------------------------------------------

def test_every_cell_flown_over_at_survey_altitude_is_read_once_and_resent_until_acked() -> None:
    targets = frozenset({(2, 4), (2, 6)})
    v = _vehicle(targets=targets)
    h = Harness(v, speedup=10.0)
    _fly(h, _row_mission(2, range(1, 9)))
    dets = of_type(h.out, "MARS_DETECTION")
    first = {}
    for d in dets:
        first.setdefault(d.seq, d)
    cells = [(d.row, d.col) for d in first.values()]
    assert cells == [(2, c) for c in range(9)]  # climbs in (2, 0), then one reading per cell along the row
    for d in first.values():
        assert GRID.cell_of(codec.e7_to_deg(d.lat), codec.e7_to_deg(d.lon)) == (d.row, d.col)
        assert (d.result == 1) == ((d.row, d.col) in targets)  # a perfect sensor here
    assert len(dets) > len(first)  # nothing was acknowledged: resent
    for seq in first:
        h.send(h.mav.mars_detection_ack_encode(1, 1, seq))
    assert of_type(h.run(2.0), "MARS_DETECTION") == [] and len(v.detections) == 0


class _CountingGrid:
    """The grid, counting the projections asked of it."""

    def __init__(self) -> None:
        self.lookups = 0

    def cell_of(self, lat_deg: float, lon_deg: float) -> tuple[int, int] | None:
        self.lookups += 1
        return GRID.cell_of(lat_deg, lon_deg)


def test_a_hovering_vehicle_is_not_projected_again_at_every_physics_step() -> None:
    """The soak's fleet spent half its event loop projecting the same hover position 40 times a tick."""
    grid = _CountingGrid()
    tracker = PassTracker(grid, survey_alt_m=SURVEY_ALT, alt_tol_m=2.0)  # type: ignore[arg-type]
    lat, lon = (float(v) for v in GRID.cell_center(2, 3))
    assert tracker.update(lat, lon, SURVEY_ALT, sensing=True) == (2, 3)
    assert [tracker.update(lat, lon, SURVEY_ALT, sensing=True) for _ in range(200)] == [None] * 200
    assert grid.lookups == 1
    # climbing out of the survey band and back over the same spot reads the cell again, without a projection
    assert tracker.update(lat, lon, SURVEY_ALT + 5.0, sensing=True) is None
    assert tracker.update(lat, lon, SURVEY_ALT, sensing=True) == (2, 3) and grid.lookups == 1
    # moving on: each new position is projected, and the next cell is read once
    east = [float(v) for v in GRID.cell_center(2, 4)]
    assert tracker.update(*east, SURVEY_ALT, sensing=True) == (2, 4)
    assert tracker.update(lat, lon, SURVEY_ALT, sensing=True) == (2, 3)
    assert grid.lookups == 3


def test_no_reading_away_from_survey_altitude() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    _fly(h, _row_mission(2, range(1, 9), alt=25.0))
    readings = {(d.row, d.col) for d in of_type(h.out, "MARS_DETECTION")}
    assert readings <= {(2, 0)}  # only on the way up through the survey band, over home


def test_sensor_error_rates_match_the_scenario() -> None:
    n = 20_000
    truth = Environment(Scenario(grid=STUDY_GRID, targets=((0, 0),), sensor=SensorModel(0.2, 0.05)), seed=0)
    s = NoisySensor(truth, rng=np.random.default_rng(7))
    fp = sum(s.read(1, 1)[0] for _ in range(n)) / n
    fn = sum(not s.read(0, 0)[0] for _ in range(n)) / n
    assert fp == pytest.approx(0.2, abs=4 * math.sqrt(0.2 * 0.8 / n))
    assert fn == pytest.approx(0.05, abs=4 * math.sqrt(0.05 * 0.95 / n))
    assert s.read(0, 0)[1] in (pytest.approx(0.8), pytest.approx(0.95))


# -- faults ---------------------------------------------------------------------------------------------

def test_reboot_loses_mission_and_state_and_is_silent_for_a_while() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    _upload(h, _row_mission(2, range(1, 4)))
    h.command(400, 1)
    h.v.reboot(h.wall_s)
    assert h.v.server.items() == [] and not h.v.fc.armed
    assert h.run(0.5) == [] and h.command(400, 1) == []
    h.run(0.6)
    assert of_type(h.run(1.1), "HEARTBEAT")
    count = of_type(h.send(h.mav.mission_request_list_encode(1, 1, 0)), "MISSION_COUNT")[0]
    assert count.count == 0


def test_low_battery_returns_home_and_emergency_lands_in_place() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    _fly(h, _row_mission(2, range(1, 5)))
    h.v.set_battery(9.0)
    h.run(0.2)
    assert h.v.fc.mode.value == "rtl"
    h.run_until(lambda: not h.v.fc.armed, max_wall_s=20)
    assert h.v.fc.position()[:2] == pytest.approx(HOME, abs=2e-6)
    h2 = Harness(_vehicle(), speedup=10.0)
    _fly(h2, _row_mission(2, range(1, 5)))
    here = h2.v.fc.position()
    h2.v.set_battery(4.0)
    h2.run_until(lambda: not h2.v.fc.armed, max_wall_s=20)
    end = h2.v.fc.position()
    assert geodesic_distance_m(end[0], end[1], here[0], here[1]) < 3.0  # braked and landed where it was
    assert h2.ack_result(h2.command(400, 1), 400) == mavlink.MAV_RESULT_DENIED


def test_gps_loss_in_flight_lands_and_stops_position_and_readings() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    _upload(h, _row_mission(2, range(1, 9)))
    h.command(400, 1)
    h.command(300)
    h.run_until(lambda: len(h.v.detections) >= 3, max_wall_s=10)
    h.v.set_gps(False)
    made = h.v.readings_made
    outs = h.run_until(lambda: not h.v.fc.armed, max_wall_s=20)
    assert of_type(outs, "GLOBAL_POSITION_INT") == [] and h.v.readings_made == made
    assert of_type(outs, "GPS_RAW_INT")[-1].fix_type < 2


def test_geofence_breach_triggers_return() -> None:
    h = Harness(_vehicle(), speedup=10.0)
    corners = GRID.outline(margin_m=1.0)
    fence = [MissionItem(seq=i, command=5001, frame=6, param1=4, lat_deg=a, lon_deg=b, mission_type=1)
             for i, (a, b) in enumerate(corners)]
    lat, lon = (float(v) for v in GRID.cell_center(2, 14))  # well outside the grid
    items = [MissionItem(seq=0, command=22, frame=6, alt_m=SURVEY_ALT),
             MissionItem(seq=1, command=16, frame=6, lat_deg=lat, lon_deg=lon, alt_m=SURVEY_ALT)]
    assert _upload(h, fence, 1) == 0
    assert _upload(h, items) == mavlink.MAV_MISSION_DENIED  # it leaves the fence: refused, as autopilots do
    assert _upload(h, [], 1) == 0  # so: the mission first, then a fence it breaks
    assert _upload(h, items) == 0
    assert _upload(h, fence, 1) == 0
    h.command(400, 1)
    h.command(300)
    h.run_until(lambda: h.v.fc.mode.value == "rtl", max_wall_s=20)
    assert any(b"geofence" in m.text.encode() for m in of_type(h.out, "STATUSTEXT"))
    h.run_until(lambda: not h.v.fc.armed, max_wall_s=30)
    lat_e, lon_e, _ = h.v.fc.position()
    assert GRID.cell_of(lat_e, lon_e) == (2, 0)


# -- ArduPilot flavour ----------------------------------------------------------------------------------

def test_ardupilot_reports_home_at_seq_0_and_needs_guided_for_takeoff() -> None:
    h = Harness(_vehicle(flavour=Flavour.ARDUPILOT), speedup=10.0)
    [hb] = of_type(h.run(0.05), "HEARTBEAT")
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    count = of_type(h.send(h.mav.mission_request_list_encode(1, 1, 0)), "MISSION_COUNT")[0]
    assert count.count == 1
    home = of_type(h.send(h.mav.mission_request_int_encode(1, 1, 0, 0)), "MISSION_ITEM_INT")[0]
    assert (codec.e7_to_deg(home.x), codec.e7_to_deg(home.y)) == pytest.approx(HOME, abs=1e-7)
    h.command(400, 1)
    assert h.ack_result(h.command(22, 0, 0, 0, 0, 0, 0, 10), 22) == mavlink.MAV_RESULT_FAILED
    assert h.ack_result(h.command(176, 1, 4), 176) == 0  # GUIDED
    assert h.ack_result(h.command(22, 0, 0, 0, 0, 0, 0, 10), 22) == 0
    h.run(1.5)
    assert h.v.fc.rel_alt_m == pytest.approx(10.0, abs=0.3)
    # A mission uploaded with a home placeholder at 0 flies from item 1.
    items = [MissionItem(seq=0, command=16, frame=0, lat_deg=HOME[0], lon_deg=HOME[1])] + _row_mission(2, range(1, 3))[1:]
    _upload(h, items)
    assert h.ack_result(h.command(176, 1, 3), 176) == 0  # AUTO
    h.run_until(lambda: h.v.fc.mission_state == 5, max_wall_s=20)
    assert [m.seq for m in of_type(h.out, "MISSION_ITEM_REACHED")] == [1, 2]


# -- hostile but well-formed input ----------------------------------------------------------------------


_floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.sampled_from([0.0, 1.0, -1.0]))
_cmds = st.one_of(st.sampled_from([16, 17, 20, 21, 22, 176, 178, 179, 192, 193, 224, 246, 300, 400, 410, 511, 512,
                                   520]), st.integers(0, 65535))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cmd=_cmds, params=st.lists(_floats, min_size=7, max_size=7), as_int=st.booleans(),
       frame=st.integers(0, 255), x=st.integers(-2**31, 2**31 - 1), armed=st.booleans())
def test_no_command_crashes_the_vehicle_and_each_is_acked(cmd: int, params: list[float], as_int: bool, frame: int,
                                                          x: int, armed: bool) -> None:
    h = Harness(_vehicle())
    if armed:
        h.command(400, 1)
        h.command(22)
        h.run(0.5)
    if as_int:
        msg = h.mav.command_int_encode(1, 1, frame, cmd, 0, 0, *params[:4], x, -x if x > -2**31 else 0, params[6])
    else:
        msg = h.mav.command_long_encode(1, 1, cmd, 0, *params)
    outs = h.send(msg)
    assert len(of_type(outs, "COMMAND_ACK")) == 1
    h.run(0.3)  # and it keeps flying (or sitting) without raising
    lat, lon, alt = h.v.fc.position()
    assert all(math.isfinite(v) for v in (lat, lon, alt))


@settings(max_examples=200, deadline=None)
@given(seq=st.integers(0, 65535), count=st.integers(0, 65535), mtype=st.integers(0, 255),
       frame=st.integers(0, 255), command=st.integers(0, 65535), values=st.lists(_floats, min_size=5, max_size=5))
def test_no_mission_message_crashes_the_vehicle(seq: int, count: int, mtype: int, frame: int, command: int,
                                                values: list[float]) -> None:
    h = Harness(_vehicle())
    h.send(h.mav.mission_count_encode(1, 1, count, mtype))
    h.send(h.mav.mission_item_int_encode(1, 1, seq, frame, command, 0, 1, *values[:4], seq, -seq, values[4], mtype))
    h.send(h.mav.mission_item_encode(1, 1, 0, frame, command, 0, 1, *values, values[0], values[1], mtype))
    h.send(h.mav.mission_request_int_encode(1, 1, seq, mtype))
    h.send(h.mav.mission_request_list_encode(1, 1, mtype))
    h.send(h.mav.mission_clear_all_encode(1, 1, mtype))
    h.send(h.mav.mission_set_current_encode(1, 1, seq))
    h.send(h.mav.set_mode_encode(1, 1, count * 65536))
    h.run(0.6)


def test_ping_and_timesync_requests_are_answered_to_the_sender() -> None:
    h = Harness(_vehicle())
    h.run(1.0)
    [pong] = of_type(h.send(h.mav.ping_encode(123456, 7, 0, 0)), "PING")
    assert (pong.seq, pong.time_usec, pong.target_system, pong.target_component) == (7, 123456, GCS_SYS, GCS_COMP)
    assert h.send(h.mav.ping_encode(1, 1, GCS_SYS, GCS_COMP)) == []  # a reply (to someone) is not answered
    [ts] = of_type(h.send(h.mav.timesync_encode(0, 42)), "TIMESYNC")
    assert ts.ts1 == 42 and ts.tc1 == pytest.approx(1.0e9, rel=0.05)
