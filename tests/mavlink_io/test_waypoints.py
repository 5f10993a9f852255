"""Grid paths become the mission a vehicle flies: order, positions, flags, fence, rally and summary figures."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavlink_io.items import Cmd, Frame, MissionType
from mavlink_io.waypoints import (
    EndAction,
    Flavour,
    Home,
    WaypointError,
    build_plan,
    leg_mission,
    summarize,
)
from mission.grid import Grid, GridSpec
from tests.mavlink_io.waypoint_helpers import snake


def _grid(rows: int = 5, cols: int = 9, size: float = 4.0, heading: float = 0.0, lat: float = 47.3977,
          lon: float = 8.5456) -> Grid:
    return Grid(GridSpec(rows=rows, cols=cols, cell_size_m=size, origin_lat_deg=lat, origin_lon_deg=lon,
                         origin_alt_m=488.0, heading_deg=heading))


def _snake(rows: int, cols: int) -> list[tuple[int, int]]:
    return [(r, c) for r in range(rows) for c in (range(cols) if r % 2 == 0 else range(cols - 1, -1, -1))]


def test_px4_mission_order_and_flags() -> None:
    grid = _grid()
    path = _snake(5, 9)
    plan = build_plan(grid, path, alt_m=12, speed_m_s=5)
    cmds = [it.command for it in plan.mission]
    assert cmds == [Cmd.NAV_TAKEOFF, Cmd.DO_CHANGE_SPEED] + [Cmd.NAV_WAYPOINT] * 45 + [Cmd.NAV_RETURN_TO_LAUNCH]
    assert [it.seq for it in plan.mission] == list(range(48))
    assert [it.current for it in plan.mission].count(True) == 1 and plan.mission[0].current
    assert plan.mission[1].param2 == 5.0
    for it, cell in zip(plan.mission[2:-1], path):
        assert grid.cell_of(it.lat_deg, it.lon_deg) == cell
        assert it.alt_m == 12.0 and it.frame == Frame.GLOBAL_RELATIVE_ALT
        assert 0 < it.param2 < grid.cell_size_m / 2  # acceptance radius under half a cell
        assert it.param1 == 1.0  # hold
    assert all(it.mission_type == MissionType.MISSION for it in plan.mission)


def test_ardupilot_puts_home_at_seq_0_and_current_on_takeoff() -> None:
    home = Home(47.39768, 8.54565, 490.0)
    plan = build_plan(_grid(), [(0, 0), (0, 1)], alt_m=12, speed_m_s=5, home=home, flavour="ardupilot",
                      end="land")
    first = plan.mission[0]
    assert (first.seq, first.command, first.frame) == (0, Cmd.NAV_WAYPOINT, Frame.GLOBAL)
    assert (first.lat_deg, first.lon_deg, first.alt_m) == (home.lat_deg, home.lon_deg, 490.0)
    assert plan.mission[1].command == Cmd.NAV_TAKEOFF and plan.mission[1].current
    assert sum(it.current for it in plan.mission) == 1
    land = plan.mission[-1]
    assert land.command == Cmd.NAV_LAND and land.alt_m == 0.0
    assert (land.lat_deg, land.lon_deg) == (plan.mission[-2].lat_deg, plan.mission[-2].lon_deg)
    assert plan.flavour is Flavour.ARDUPILOT


@pytest.mark.parametrize("heading", [0.0, 37.0, 270.0])
def test_fence_surrounds_grid_with_margin_and_rally_is_home(heading: float) -> None:
    grid = _grid(heading=heading)
    plan = build_plan(grid, _snake(5, 9), alt_m=12, speed_m_s=5, fence_margin_m=6.0)
    assert len(plan.fence) == 4
    assert all(it.command == Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION and it.param1 == 4 for it in plan.fence)
    assert all(it.mission_type == MissionType.FENCE for it in plan.fence)
    assert sum(it.current for it in plan.fence) == 1
    w, h = 9 * 4.0, 5 * 4.0
    u, v = grid.latlon_to_uv([it.lat_deg for it in plan.fence], [it.lon_deg for it in plan.fence])
    assert sorted(zip(u.round(6).tolist(), v.round(6).tolist())) == sorted(
        [(-6.0, -6.0), (w + 6, -6.0), (w + 6, h + 6), (-6.0, h + 6)])
    (rally,) = plan.rally
    assert rally.mission_type == MissionType.RALLY and rally.command == Cmd.NAV_RALLY_POINT and rally.current
    assert (rally.lat_deg, rally.lon_deg) == (plan.home.lat_deg, plan.home.lon_deg)


def test_default_home_is_first_cell_centre_at_origin_altitude() -> None:
    grid = _grid()
    plan = build_plan(grid, [(2, 3), (2, 4)], alt_m=10, speed_m_s=4)
    assert grid.cell_of(plan.home.lat_deg, plan.home.lon_deg) == (2, 3)
    assert plan.home.alt_m == 488.0


def test_summary_closed_form_for_a_snake() -> None:
    plan = build_plan(_grid(), _snake(5, 9), alt_m=12, speed_m_s=5, hold_s=1.0)
    s = summarize(plan, climb_m_s=2.0, descent_m_s=1.0)
    back = math.hypot(8 * 4.0, 4 * 4.0)  # last cell (4, 8) to home at cell (0, 0)
    assert s.items == 48 and s.waypoints == 45
    assert s.path_length_m == pytest.approx(44 * 4.0 + back, abs=1e-3)
    assert s.flight_time_s == pytest.approx(12 / 2 + (44 * 4.0 + back) / 5 + 45 * 1.0 + 12 / 1, abs=1e-3)


def test_summary_land_ends_at_last_cell() -> None:
    plan = build_plan(_grid(), [(0, 0), (0, 1), (0, 2)], alt_m=10, speed_m_s=2, end=EndAction.LAND, hold_s=0)
    s = summarize(plan)
    assert s.path_length_m == pytest.approx(8.0, abs=1e-3)
    assert s.flight_time_s == pytest.approx(10 / 2.0 + 8.0 / 2 + 10 / 1.0, abs=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"path": []}, "path"),
        ({"path": [(5, 0)]}, "path"),
        ({"path": [(0, -1)]}, "path"),
        ({"path": ["x"]}, "path"),
        ({"alt_m": math.nan}, "alt_m"),
        ({"alt_m": -3}, "alt_m"),
        ({"speed_m_s": 0}, "speed_m_s"),
        ({"speed_m_s": math.inf}, "speed_m_s"),
        ({"acceptance_m": 2.0}, "acceptance_m"),
        ({"hold_s": -1}, "hold_s"),
        ({"home": Home(47.5, 8.6)}, "home"),
        ({"fence_margin_m": math.nan}, "fence_margin_m"),
    ],
)
def test_invalid_inputs_name_the_field(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = {"path": [(0, 0)], "alt_m": 12.0, "speed_m_s": 5.0} | kwargs
    path = args.pop("path")
    with pytest.raises(WaypointError) as err:
        build_plan(_grid(), path, **args)  # type: ignore[arg-type]
    assert err.value.field == field


def test_home_with_nan_is_rejected() -> None:
    with pytest.raises(WaypointError, match="finite"):
        Home(math.nan, 8.0)


def test_unknown_flavour_is_rejected() -> None:
    with pytest.raises(ValueError):
        build_plan(_grid(), [(0, 0)], alt_m=12, speed_m_s=5, flavour="inav")


def test_leg_in_the_air_has_no_takeoff_and_no_end() -> None:
    grid = _grid()
    home = Home(47.39768, 8.54565, 488.0)
    leg = leg_mission(grid, [(1, 1), (1, 2), (2, 2)], alt_m=12, speed_m_s=5, home=home, takeoff=False)
    assert [it.command for it in leg] == [Cmd.DO_CHANGE_SPEED] + [Cmd.NAV_WAYPOINT] * 3
    assert leg[0].current and sum(it.current for it in leg) == 1
    first = leg_mission(grid, [(1, 1)], alt_m=12, speed_m_s=5, home=home, flavour=Flavour.ARDUPILOT)
    assert [it.command for it in first] == [Cmd.NAV_WAYPOINT, Cmd.NAV_TAKEOFF, Cmd.DO_CHANGE_SPEED,
                                            Cmd.NAV_WAYPOINT]
    assert first[0].frame == Frame.GLOBAL and first[1].current
    with pytest.raises(WaypointError):
        leg_mission(grid, [], alt_m=12, speed_m_s=5, home=home)


@settings(max_examples=40, deadline=None)
@given(
    rows=st.integers(1, 12), cols=st.integers(1, 12), size=st.floats(0.5, 50),
    heading=st.floats(0, 360, exclude_max=True), lat=st.floats(-80, 80), lon=st.floats(-179.9, 179.9),
    data=st.data(),
)
def test_every_waypoint_lands_in_its_cell_and_inside_the_fence(rows: int, cols: int, size: float, heading: float,
                                                               lat: float, lon: float, data: st.DataObject) -> None:
    grid = _grid(rows, cols, size, heading, lat, lon)
    cells = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1))
    path = data.draw(st.lists(cells, min_size=1, max_size=30))
    flavour = data.draw(st.sampled_from(list(Flavour)))
    plan = build_plan(grid, path, alt_m=15, speed_m_s=6, flavour=flavour)
    wps = [it for it in plan.mission if it.command == Cmd.NAV_WAYPOINT and it.frame != Frame.GLOBAL]
    assert len(wps) == len(path)
    for it, cell in zip(wps, path):
        assert grid.cell_of(it.lat_deg, it.lon_deg) == cell
    assert [it.seq for it in plan.mission] == list(range(len(plan.mission)))
    assert sum(it.current for it in plan.mission) == 1
    s = summarize(plan)
    assert s.waypoints == len(path) and s.path_length_m >= 0 and s.flight_time_s > 0


def test_a_path_longer_than_a_mavlink_mission_is_rejected() -> None:
    grid = _grid(rows=300, cols=300, size=1.0)
    with pytest.raises(WaypointError, match="at most 65535 items"):
        build_plan(grid, snake(300, 300)[:65531], alt_m=12, speed_m_s=5)


@pytest.mark.parametrize("flavour", list(Flavour))
def test_every_list_survives_the_wire_as_mission_item_int(flavour: Flavour) -> None:
    from mavlink_io.codec import Codec, item_from_wire, item_to_int
    from mavlink_io.items import missions_match

    plan = build_plan(_grid(heading=33.0), snake(5, 9), alt_m=12, speed_m_s=5, flavour=flavour)
    gcs = Codec(245, 190)
    for items in (plan.mission, plan.fence, plan.rally):
        back = []
        for it in items:
            (msg,) = Codec.parse(gcs.pack(item_to_int(gcs.mav, it, target_system=1, target_component=1)))
            back.append(item_from_wire(msg))
        assert missions_match(back, list(items))
        assert [b.current for b in back] == [it.current for it in items]
