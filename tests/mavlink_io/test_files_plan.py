"""QGC .plan files: round trips, MAVSDK's own importer accepts what we write, and bad files fail clearly."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mavlink_io.files import MalformedFileError, read_mission, write_mission
from mavlink_io.files.plan import plan_from_json, plan_to_json
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType, missions_match
from mavlink_io.waypoints import Flavour, Home, MissionPlan, build_plan
from mission.grid import Grid, GridSpec
from tests.mavlink_io.waypoint_helpers import alts, items_equal, lats, lons, params, snake

GRID = Grid(GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456,
                     origin_alt_m=488.0, heading_deg=20.0))


@pytest.mark.parametrize("flavour", list(Flavour))
def test_plan_round_trip_keeps_every_item_and_flag(tmp_path: Path, flavour: Flavour) -> None:
    plan = build_plan(GRID, snake(5, 9), alt_m=12, speed_m_s=5, flavour=flavour)
    path = tmp_path / "m.plan"
    write_mission(path, plan)
    back = read_mission(path)
    assert items_equal(back.mission, plan.mission)
    assert items_equal(back.fence, plan.fence)
    assert items_equal(back.rally, plan.rally)
    assert (back.home, back.flavour, back.cruise_speed_m_s) == (plan.home, flavour, 5.0)


def test_plan_document_shape(tmp_path: Path) -> None:
    plan = build_plan(GRID, [(0, 0), (0, 1)], alt_m=12, speed_m_s=5, flavour="ardupilot")
    doc = plan_to_json(plan)
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["mission"]["version"] == 2 and doc["mission"]["firmwareType"] == 3
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2
    items = doc["mission"]["items"]
    assert items[0]["command"] == Cmd.NAV_TAKEOFF  # home travels as plannedHomePosition, not as an item
    assert doc["mission"]["plannedHomePosition"] == [plan.home.lat_deg, plan.home.lon_deg, 488.0]
    assert items[0]["params"][3] is None  # NaN yaw is null
    assert all(len(it["params"]) == 7 and it["type"] == "SimpleItem" for it in items)
    assert len(doc["geoFence"]["polygons"][0]["polygon"]) == 4


# -- MAVSDK ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mavsdk_importer() -> Iterator[Any]:
    """MAVSDK's MissionRaw plugin for a PX4 and an ArduPilot autopilot.

    The plugin needs a System, so a system must have been discovered; import_qgroundcontrol_mission itself sends
    nothing. A ``raw://`` connection and one HEARTBEAT passed in as bytes make a system appear without a socket.
    """
    import mavsdk
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
    from pymavlink.dialects.v20 import common as mav

    instances = []
    plugins = {}
    for flavour, autopilot in ((Flavour.PX4, mav.MAV_AUTOPILOT_PX4),
                               (Flavour.ARDUPILOT, mav.MAV_AUTOPILOT_ARDUPILOTMEGA)):
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        instances.append(sdk)
        assert sdk.add_any_connection("raw://") == mavsdk.ConnectionResult.SUCCESS
        link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        heartbeat = link.heartbeat_encode(mav.MAV_TYPE_QUADROTOR, autopilot, 0, 0, mav.MAV_STATE_STANDBY)
        sdk.pass_received_raw_bytes(bytes(heartbeat.pack(link)))
        system = sdk.first_autopilot(5.0)
        assert system is not None
        plugins[flavour] = MissionRaw(system)
    yield plugins
    for sdk in instances:
        sdk.destroy()


def _from_mavsdk(items: list[Any]) -> list[MissionItem]:
    # MAVSDK writes ArduPilot's home as frame 5 (GLOBAL_INT), the deprecated twin of our frame 0
    return [MissionItem(seq=m.seq, command=m.command, frame=Frame.GLOBAL if m.frame == 5 else m.frame,
                        current=bool(m.current), autocontinue=bool(m.autocontinue), param1=m.param1,
                        param2=m.param2, param3=m.param3, param4=m.param4, lat_deg=m.x / 1e7, lon_deg=m.y / 1e7,
                        alt_m=m.z, mission_type=m.mission_type) for m in items]


@pytest.mark.parametrize("flavour", list(Flavour))
def test_mavsdk_imports_our_plan_item_for_item(tmp_path: Path, mavsdk_importer: Any, flavour: Flavour) -> None:
    plan = build_plan(GRID, snake(5, 9), alt_m=12, speed_m_s=5, flavour=flavour, end="land")
    path = tmp_path / "m.plan"
    write_mission(path, plan)
    imported = mavsdk_importer[flavour].import_qgroundcontrol_mission(str(path))
    mission = _from_mavsdk(imported.mission_items)
    assert missions_match(mission, list(plan.mission))
    assert [it.current for it in mission] == [it.current for it in plan.mission]  # one current, same place
    assert missions_match(_from_mavsdk(imported.geofence_items), list(plan.fence))
    assert missions_match(_from_mavsdk(imported.rally_items), list(plan.rally))


def test_mavsdk_accepts_a_plan_without_fence_or_rally(tmp_path: Path, mavsdk_importer: Any) -> None:
    full = build_plan(GRID, [(1, 1)], alt_m=12, speed_m_s=5)
    plan = MissionPlan(mission=full.mission, fence=(), rally=(), home=full.home, cruise_speed_m_s=5.0)
    path = tmp_path / "bare.plan"
    write_mission(path, plan)
    doc = json.loads(path.read_text())
    assert doc["geoFence"]["polygons"] == [] and doc["rallyPoints"]["points"] == []
    imported = mavsdk_importer[Flavour.PX4].import_qgroundcontrol_mission(str(path))
    assert len(imported.mission_items) == len(plan.mission)
    assert imported.geofence_items == [] and imported.rally_items == []
    assert read_mission(path).fence == ()


# -- properties --------------------------------------------------------------------------------------------
@st.composite
def mission_items(draw: st.DrawFn) -> MissionItem:
    return MissionItem(seq=0, command=draw(st.sampled_from([16, 17, 20, 21, 22, 178, 183, 201, 206])),
                       frame=draw(st.sampled_from([2, 3, 10])), autocontinue=draw(st.booleans()),
                       param1=draw(params), param2=draw(params), param3=draw(params), param4=draw(params),
                       lat_deg=draw(lats), lon_deg=draw(lons), alt_m=draw(alts))


@st.composite
def plans(draw: st.DrawFn) -> MissionPlan:
    from mavlink_io.files._common import mission_current_seq, renumber

    flavour = draw(st.sampled_from(list(Flavour)))
    home = Home(draw(lats), draw(lons), draw(alts))
    items = draw(st.lists(mission_items(), min_size=1, max_size=12))
    if flavour is Flavour.ARDUPILOT:
        items.insert(0, MissionItem(seq=0, command=16, frame=0, lat_deg=home.lat_deg, lon_deg=home.lon_deg,
                                    alt_m=home.alt_m))
    n = draw(st.integers(3, 6))
    fence = [MissionItem(seq=0, command=Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, frame=0, autocontinue=False,
                         param1=float(n), lat_deg=draw(lats), lon_deg=draw(lons), mission_type=MissionType.FENCE)
             for _ in range(n)]
    rally = [MissionItem(seq=0, command=Cmd.NAV_RALLY_POINT, frame=3, autocontinue=False, lat_deg=draw(lats),
                         lon_deg=draw(lons), alt_m=draw(alts), mission_type=MissionType.RALLY)
             for _ in range(draw(st.integers(0, 3)))]
    return MissionPlan(mission=renumber(items, mission_current_seq(flavour)), fence=renumber(fence, 0),
                       rally=renumber(rally, 0) if rally else (), home=home,
                       cruise_speed_m_s=draw(st.floats(0.1, 30)), flavour=flavour)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=plans())
def test_any_plan_survives_json_exactly(plan: MissionPlan) -> None:
    back = plan_from_json(json.loads(json.dumps(plan_to_json(plan), allow_nan=False)))
    assert items_equal(back.mission, plan.mission)
    assert items_equal(back.fence, plan.fence) and items_equal(back.rally, plan.rally)
    assert back.home == plan.home and back.flavour is plan.flavour
    assert back.cruise_speed_m_s == plan.cruise_speed_m_s


# -- errors ------------------------------------------------------------------------------------------------
def _doc() -> dict[str, Any]:
    return plan_to_json(build_plan(GRID, [(0, 0), (0, 1)], alt_m=12, speed_m_s=5))


def _write(tmp_path: Path, doc: Any) -> Path:
    path = tmp_path / "bad.plan"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def test_invalid_json_names_the_line(tmp_path: Path) -> None:
    with pytest.raises(MalformedFileError) as err:
        read_mission(_write(tmp_path, '{\n  "fileType": "Plan",\n  "version": 1,,\n}'))
    assert err.value.line == 3 and "line 3" in str(err.value) and "bad.plan" in str(err.value)


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.pop("geoFence"), "geoFence"),
        (lambda d: d.pop("rallyPoints"), "rallyPoints"),
        (lambda d: d.update(version=2), "version"),
        (lambda d: d["mission"].update(version=1), "mission.version"),
        (lambda d: d["mission"]["items"][1].pop("command"), "mission.items[1].command"),
        (lambda d: d["mission"]["items"][1]["params"].pop(), "mission.items[1].params"),
        (lambda d: d["mission"]["items"][1]["params"].__setitem__(0, "x"), "mission.items[1].params[0]"),
        (lambda d: d["mission"]["items"][1].update(type="ComplexItem"), "mission.items[1].type"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(4, 95.0), "mission.items[2].params"),
        (lambda d: d["mission"].update(plannedHomePosition=[47.0, 8.0]), "mission.plannedHomePosition"),
        (lambda d: d["mission"].update(items=[]), "mission.items"),
        (lambda d: d["geoFence"]["polygons"][0]["polygon"].pop(0) and
         d["geoFence"]["polygons"][0]["polygon"].pop(0), "geoFence.polygons[0].polygon"),
        (lambda d: d["rallyPoints"]["points"][0].pop(), "rallyPoints.points[0]"),
    ],
)
def test_malformed_plan_names_the_field(tmp_path: Path, mutate: Any, field: str) -> None:
    doc = _doc()
    mutate(doc)
    with pytest.raises(MalformedFileError) as err:
        read_mission(_write(tmp_path, doc))
    assert err.value.field == field
    assert field in str(err.value)


def test_writer_refuses_nan_positions(tmp_path: Path) -> None:
    plan = build_plan(GRID, [(0, 0)], alt_m=12, speed_m_s=5)
    bad = MissionPlan(mission=plan.mission[:1] + (MissionItem(seq=1, command=16, lat_deg=math.nan),),
                      fence=plan.fence, rally=plan.rally, home=plan.home, cruise_speed_m_s=5.0)
    from mavlink_io.files import MissionFileError

    with pytest.raises(MissionFileError, match="lat_deg is not finite"):
        write_mission(tmp_path / "x.plan", bad)
    assert not (tmp_path / "x.plan").exists()


def test_exclusion_polygons_and_circles_survive(tmp_path: Path) -> None:
    from mavlink_io.files._common import renumber

    base = build_plan(GRID, [(0, 0)], alt_m=12, speed_m_s=5)
    hole = [MissionItem(seq=0, command=Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, frame=0, autocontinue=False,
                        param1=3.0, lat_deg=47.3976 + k * 1e-5, lon_deg=8.5457, mission_type=MissionType.FENCE)
            for k in range(3)]
    circle = MissionItem(seq=0, command=Cmd.NAV_FENCE_CIRCLE_INCLUSION, frame=0, autocontinue=False, param1=80.0,
                         lat_deg=47.3976, lon_deg=8.5457, mission_type=MissionType.FENCE)
    fence = renumber([*base.fence, *hole, circle], 0)
    plan = MissionPlan(mission=base.mission, fence=fence, rally=base.rally, home=base.home, cruise_speed_m_s=5.0)
    write_mission(tmp_path / "f.plan", plan)
    doc = json.loads((tmp_path / "f.plan").read_text())
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True, False]
    assert doc["geoFence"]["circles"][0]["circle"]["radius"] == 80.0
    assert items_equal(read_mission(tmp_path / "f.plan").fence, fence)
