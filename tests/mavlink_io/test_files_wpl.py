"""QGC WPL 110 files: round trips, pymavlink's mavwp reads exactly what we wrote, bad lines fail clearly."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mavlink_io.files import MalformedFileError, read_mission, write_mission
from mavlink_io.files.wpl import read_wpl, sidecar_paths, wpl_text
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType
from mavlink_io.waypoints import Flavour, build_plan
from mission.grid import Grid, GridSpec
from tests.mavlink_io.waypoint_helpers import alts, items_equal, lats, lons, params, same_float, snake

GRID = Grid(GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=-33.8568, origin_lon_deg=151.2153,
                     origin_alt_m=20.0, heading_deg=300.0))


@pytest.mark.parametrize("flavour", list(Flavour))
@pytest.mark.parametrize("ext", [".waypoints", ".txt"])
def test_wpl_round_trip_with_fence_and_rally_sidecars(tmp_path: Path, flavour: Flavour, ext: str) -> None:
    plan = build_plan(GRID, snake(5, 9), alt_m=12, speed_m_s=6, flavour=flavour, end="land")
    written = write_mission(tmp_path / f"m{ext}", plan)
    assert [p.name for p in written] == [f"m{ext}", f"m.fence{ext}", f"m.rally{ext}"]
    back = read_mission(tmp_path / f"m{ext}")
    assert items_equal(back.mission, plan.mission)
    assert items_equal(back.fence, plan.fence) and items_equal(back.rally, plan.rally)
    assert back.flavour is flavour and back.cruise_speed_m_s == 6.0
    if flavour is Flavour.ARDUPILOT:
        assert back.home == plan.home  # item 0 carries it
    else:  # a PX4 WPL file has no home altitude: the takeoff position at 0 m
        assert (back.home.lat_deg, back.home.lon_deg) == (plan.home.lat_deg, plan.home.lon_deg)


def test_wpl_lines_look_like_mission_planner_files(tmp_path: Path) -> None:
    plan = build_plan(GRID, [(0, 0)], alt_m=12, speed_m_s=5, flavour="ardupilot")
    lines = wpl_text(plan.mission).splitlines()
    assert lines[0] == "QGC WPL 110"
    home = lines[1].split("\t")
    assert len(home) == 12 and home[:4] == ["0", "0", "0", "16"]
    takeoff = lines[2].split("\t")
    assert takeoff[:4] == ["1", "1", "3", "22"] and takeoff[7] == "nan" and takeoff[11] == "1"


def _mavwp_items(path: Path) -> list[MissionItem]:
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    n = loader.load(str(path))
    out = [MissionItem(seq=w.seq, command=w.command, frame=w.frame, current=bool(w.current),
                       autocontinue=bool(w.autocontinue), param1=w.param1, param2=w.param2, param3=w.param3,
                       param4=w.param4, lat_deg=w.x, lon_deg=w.y, alt_m=w.z) for w in loader.wpoints]
    assert n == len(out)
    return out


@pytest.mark.parametrize("flavour", list(Flavour))
def test_mavwp_reads_our_file_identically(tmp_path: Path, flavour: Flavour) -> None:
    plan = build_plan(GRID, snake(5, 9), alt_m=12, speed_m_s=5, flavour=flavour)
    write_mission(tmp_path / "m.waypoints", plan)
    assert items_equal(_mavwp_items(tmp_path / "m.waypoints"), plan.mission)
    # the sidecars are plain WPL too (mavwp's fence/rally loaders share this parser)
    fence_path, rally_path = sidecar_paths(tmp_path / "m.waypoints")
    from dataclasses import replace

    as_mission = [replace(it, mission_type=MissionType.MISSION) for it in plan.fence]
    assert items_equal(_mavwp_items(fence_path), as_mission)
    assert len(_mavwp_items(rally_path)) == 1


def test_we_read_what_mavwp_saves(tmp_path: Path) -> None:
    from pymavlink import mavwp

    plan = build_plan(GRID, snake(2, 3), alt_m=12, speed_m_s=5, flavour="ardupilot")
    write_mission(tmp_path / "ours.waypoints", plan)
    loader = mavwp.MAVWPLoader()
    loader.load(str(tmp_path / "ours.waypoints"))
    loader.save(str(tmp_path / "theirs.waypoints"))  # %f: 6 decimals, about 0.1 m
    back = read_mission(tmp_path / "theirs.waypoints")
    assert len(back.mission) == len(plan.mission)
    for a, b in zip(back.mission, plan.mission):
        assert (a.command, a.frame, a.current) == (b.command, b.frame, b.current)
        assert abs(a.lat_deg - b.lat_deg) < 1e-6 and abs(a.lon_deg - b.lon_deg) < 1e-6
        assert same_float(a.param4, b.param4)


@st.composite
def wpl_items(draw: st.DrawFn) -> list[MissionItem]:
    n = draw(st.integers(1, 15))
    current = draw(st.integers(0, n - 1))
    return [MissionItem(seq=i, command=draw(st.sampled_from([16, 17, 20, 21, 22, 178, 5001, 5100, 31000])),
                        frame=draw(st.sampled_from([0, 2, 3, 6, 10])), current=(i == current),
                        autocontinue=draw(st.booleans()), param1=draw(params), param2=draw(params),
                        param3=draw(params), param4=draw(params), lat_deg=draw(lats), lon_deg=draw(lons),
                        alt_m=draw(alts),
                        mission_type=0) for i in range(n)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(items=wpl_items())
def test_any_item_list_survives_wpl_exactly(tmp_path: Path, items: list[MissionItem]) -> None:
    from dataclasses import replace

    path = tmp_path / "p.waypoints"
    path.write_text(wpl_text(items))
    expected = [replace(it, mission_type=MissionType.FENCE if it.command == 5001 else
                        MissionType.RALLY if it.command == 5100 else MissionType.MISSION) for it in items]
    assert items_equal(read_wpl(path), expected)
    assert items_equal(_mavwp_items(path), items)


def test_mission_planner_home_line_with_command_0_reads_as_waypoint(tmp_path: Path) -> None:
    path = tmp_path / "mp.waypoints"
    path.write_text("QGC WPL 110\n0\t1\t0\t0\t0\t0\t0\t0\t-33.85\t151.21\t20\t1\n"
                    "1\t0\t3\t22\t0\t0\t0\t0\t-33.85\t151.21\t12\t1\n")
    plan = read_mission(path)
    assert plan.mission[0].command == Cmd.NAV_WAYPOINT and plan.mission[0].frame == Frame.GLOBAL
    assert plan.flavour is Flavour.ARDUPILOT and plan.home.alt_m == 20.0
    assert plan.mission[0].current and plan.fence == () and plan.cruise_speed_m_s == 5.0


@pytest.mark.parametrize(
    ("text", "line", "field"),
    [
        ("QGC WPL 100\n", 1, None),
        ("", 1, None),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n", 2, None),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\tx\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", 3, "current"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tnan\t2\t3\t1\n", 2, "latitude"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t91\t2\t3\t1\n", 2, "latitude"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t200\t3\t1\n", 2, "longitude"),
        ("QGC WPL 110\n0\t1\t0\t16\tabc\t0\t0\t0\t1\t2\t3\t1\n", 2, "param1"),
        ("QGC WPL 110\n# note\n\n3\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", 4, "index"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t0\t5001\t4\t0\t0\t0\t1\t2\t0\t0\n", None,
         "command"),
        ("QGC WPL 110\n", None, None),
    ],
)
def test_malformed_wpl_names_line_and_field(tmp_path: Path, text: str, line: int | None, field: str | None) -> None:
    path = tmp_path / "bad.waypoints"
    path.write_text(text)
    with pytest.raises(MalformedFileError) as err:
        read_mission(path)
    assert (err.value.line, err.value.field) == (line, field)
    assert "bad.waypoints" in str(err.value)
    if line is not None:
        assert f"line {line}" in str(err.value)


def test_absolute_altitude_waypoints_count_in_the_summary(tmp_path: Path) -> None:
    """A Mission Planner style file: home at item 0, waypoints in frame 0 (above sea level)."""
    from pyproj import Geod

    from mavlink_io.waypoints import summarize

    geod = Geod(ellps="WGS84")
    home = (-33.85, 151.21)
    lon1, lat1, _ = geod.fwd(home[1], home[0], 0.0, 60.0)  # 60 m north
    lon2, lat2, _ = geod.fwd(lon1, lat1, 90.0, 80.0)  # then 80 m east
    path = tmp_path / "mp.waypoints"
    path.write_text("QGC WPL 110\n"
                    f"0\t0\t0\t16\t0\t0\t0\t0\t{home[0]}\t{home[1]}\t20\t1\n"
                    f"1\t1\t3\t22\t0\t0\t0\t0\t{home[0]}\t{home[1]}\t10\t1\n"
                    f"2\t0\t0\t16\t0\t0\t0\t0\t{lat1!r}\t{lon1!r}\t30\t1\n"
                    f"3\t0\t0\t16\t2\t0\t0\t0\t{lat2!r}\t{lon2!r}\t30\t1\n"
                    "4\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1\n")
    plan = read_mission(path)
    s = summarize(plan, climb_m_s=2.0, descent_m_s=1.0)
    back = float(geod.inv(lon2, lat2, home[1], home[0])[2])
    assert s.waypoints == 2
    assert s.path_length_m == pytest.approx(60 + 80 + back, abs=1e-3)
    # climb 10 m, 5 m/s default cruise (no DO_CHANGE_SPEED), a 2 s hold, then 10 m down (30 m AMSL - 20 m home)
    assert s.flight_time_s == pytest.approx(10 / 2 + (60 + 80 + back) / 5 + 2 + 10 / 1, abs=1e-3)
