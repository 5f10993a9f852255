"""QGroundControl ``.plan`` files (JSON), written so that MAVSDK's ``import_qgroundcontrol_mission`` and QGC
accept them, and read back into a :class:`~mavlink_io.waypoints.MissionPlan`.

Layout written::

    {"fileType": "Plan", "version": 1, "groundStation": "MARS",
     "mission": {"version": 2, "firmwareType": 12 | 3, "vehicleType": 2, "cruiseSpeed": m/s, "hoverSpeed": m/s,
                 "plannedHomePosition": [lat, lon, alt_amsl],
                 "items": [{"type": "SimpleItem", "command", "frame", "autoContinue", "doJumpId",
                            "params": [p1, p2, p3, p4, lat, lon, alt]}, ...]},
     "geoFence": {"version": 2, "circles": [...], "polygons": [{"inclusion", "version": 1, "polygon": [[lat, lon]]}]},
     "rallyPoints": {"version": 2, "points": [[lat, lon, rel_alt], ...]}}

A NaN parameter is ``null``. ArduPilot's home item (seq 0) is not an item in a .plan: QGC and MAVSDK rebuild it
from ``plannedHomePosition``, and so does the reader here. ``geoFence`` and ``rallyPoints`` are always written,
empty or not: MAVSDK fails to parse a plan without both.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mavlink_io.files._common import check_writable, mission_current_seq, renumber
from mavlink_io.files.errors import MalformedFileError
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType
from mavlink_io.waypoints import Flavour, Home, MissionPlan

#: ``MAV_AUTOPILOT`` codes in ``firmwareType``.
FIRMWARE_PX4 = 12
FIRMWARE_ARDUPILOT = 3
VEHICLE_QUADROTOR = 2


def _num(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _simple_item(it: MissionItem, jump_id: int) -> dict[str, Any]:
    return {
        "type": "SimpleItem",
        "autoContinue": bool(it.autocontinue),
        "command": int(it.command),
        "doJumpId": jump_id,
        "frame": int(it.frame),
        "params": [_num(p) for p in (it.param1, it.param2, it.param3, it.param4, it.lat_deg, it.lon_deg, it.alt_m)],
    }


def _fence_json(fence: tuple[MissionItem, ...]) -> dict[str, Any]:
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = max(int(it.param1), 1)
            vertices = fence[i:i + n]
            polygons.append({"inclusion": it.command == Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, "version": 1,
                             "polygon": [[v.lat_deg, v.lon_deg] for v in vertices]})
            i += n
        else:  # circles: 5003 inclusion, 5004 exclusion; param1 is the radius
            circles.append({"circle": {"center": [it.lat_deg, it.lon_deg], "radius": it.param1},
                            "inclusion": it.command == Cmd.NAV_FENCE_CIRCLE_INCLUSION, "version": 1})
            i += 1
    return {"version": 2, "circles": circles, "polygons": polygons}


def plan_to_json(plan: MissionPlan, path: str | Path = "<plan>") -> dict[str, Any]:
    """The .plan document as a JSON-ready dict (validated: finite positions, a non-empty mission)."""
    check_writable(path, plan)
    items = plan.mission
    if plan.flavour is Flavour.ARDUPILOT and items and items[0].frame == Frame.GLOBAL and \
            items[0].command == Cmd.NAV_WAYPOINT:
        items = items[1:]  # the home item travels as plannedHomePosition
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "MARS",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_ARDUPILOT if plan.flavour is Flavour.ARDUPILOT else FIRMWARE_PX4,
            "vehicleType": VEHICLE_QUADROTOR,
            "cruiseSpeed": plan.cruise_speed_m_s,
            "hoverSpeed": plan.cruise_speed_m_s,
            "plannedHomePosition": [plan.home.lat_deg, plan.home.lon_deg, plan.home.alt_m],
            "items": [_simple_item(it, i + 1) for i, it in enumerate(items)],
        },
        "geoFence": _fence_json(plan.fence),
        "rallyPoints": {"version": 2, "points": [[r.lat_deg, r.lon_deg, r.alt_m] for r in plan.rally]},
    }


def write_plan(path: str | Path, plan: MissionPlan) -> None:
    doc = plan_to_json(plan, path)
    Path(path).write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")


# -- reading -------------------------------------------------------------------------------------------------
class _Reader:
    def __init__(self, path: str | Path) -> None:
        self.path = path

    def fail(self, field: str, message: str) -> MalformedFileError:
        return MalformedFileError(self.path, message, field=field)

    def get(self, obj: Any, key: str, where: str, kind: type | tuple[type, ...]) -> Any:
        if not isinstance(obj, dict):
            raise self.fail(where, "must be a JSON object")
        if key not in obj:
            raise self.fail(f"{where}.{key}" if where else key, "is missing")
        value = obj[key]
        if not isinstance(value, kind) or (isinstance(value, bool) and bool not in _as_tuple(kind)):
            raise self.fail(f"{where}.{key}" if where else key, f"must be {_kind_name(kind)}, got {value!r}")
        return value

    def number(self, value: Any, where: str, *, allow_null: bool = False) -> float:
        if value is None and allow_null:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, f"must be a number, got {value!r}")
        out = float(value)
        if not math.isfinite(out):
            raise self.fail(where, f"must be finite, got {value!r}")
        return out

    def latlon(self, pair: Any, where: str) -> tuple[float, float]:
        if not isinstance(pair, list) or len(pair) < 2:
            raise self.fail(where, f"must be [lat, lon], got {pair!r}")
        lat, lon = self.number(pair[0], f"{where}[0]"), self.number(pair[1], f"{where}[1]")
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise self.fail(where, f"coordinates out of range: {pair!r}")
        return lat, lon


def _as_tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    names = {dict: "an object", list: "a list", int: "an integer", float: "a number", bool: "true/false",
             str: "a string"}
    return " or ".join(names.get(k, k.__name__) for k in _as_tuple(kind))


def _item(r: _Reader, raw: Any, where: str) -> MissionItem:
    kind = r.get(raw, "type", where, str)
    if kind != "SimpleItem":
        raise r.fail(f"{where}.type", f"only SimpleItem is supported, got {kind!r}")
    command = r.get(raw, "command", where, int)
    frame = r.get(raw, "frame", where, int)
    auto = r.get(raw, "autoContinue", where, bool)
    params = r.get(raw, "params", where, list)
    if len(params) != 7:
        raise r.fail(f"{where}.params", f"must have 7 entries, got {len(params)}")
    p = [r.number(v, f"{where}.params[{k}]", allow_null=True) for k, v in enumerate(params)]
    # null position = unused (MISSION_ITEM_INT cannot carry NaN positions)
    lat, lon, alt = (0.0 if math.isnan(v) else v for v in p[4:])
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise r.fail(f"{where}.params", f"coordinates out of range: ({lat}, {lon})")
    return MissionItem(seq=0, command=command, frame=frame, autocontinue=auto, param1=p[0], param2=p[1],
                       param3=p[2], param4=p[3], lat_deg=lat, lon_deg=lon, alt_m=alt)


def plan_from_json(doc: Any, path: str | Path = "<plan>") -> MissionPlan:
    r = _Reader(path)
    if r.get(doc, "fileType", "", str) != "Plan":
        raise r.fail("fileType", f"must be 'Plan', got {doc['fileType']!r}")
    if r.get(doc, "version", "", int) != 1:
        raise r.fail("version", f"only version 1 is supported, got {doc['version']!r}")
    mission = r.get(doc, "mission", "", dict)
    if r.get(mission, "version", "mission", int) != 2:
        raise r.fail("mission.version", f"only version 2 is supported, got {mission['version']!r}")
    firmware = mission.get("firmwareType", FIRMWARE_PX4)
    flavour = Flavour.ARDUPILOT if firmware == FIRMWARE_ARDUPILOT else Flavour.PX4
    home_raw = r.get(mission, "plannedHomePosition", "mission", list)
    if len(home_raw) != 3:
        raise r.fail("mission.plannedHomePosition", f"must be [lat, lon, alt], got {home_raw!r}")
    lat, lon = r.latlon(home_raw, "mission.plannedHomePosition")
    home = Home(lat, lon, r.number(home_raw[2], "mission.plannedHomePosition[2]"))
    raw_items = r.get(mission, "items", "mission", list)
    items = [_item(r, raw, f"mission.items[{i}]") for i, raw in enumerate(raw_items)]
    if not items:
        raise r.fail("mission.items", "is empty")
    if flavour is Flavour.ARDUPILOT:
        items.insert(0, MissionItem(seq=0, command=Cmd.NAV_WAYPOINT, frame=Frame.GLOBAL, lat_deg=home.lat_deg,
                                    lon_deg=home.lon_deg, alt_m=home.alt_m))
    cruise = mission.get("cruiseSpeed", None)
    cruise_m_s = r.number(cruise, "mission.cruiseSpeed") if cruise is not None else 5.0
    if cruise_m_s <= 0:
        raise r.fail("mission.cruiseSpeed", f"must be positive, got {cruise!r}")
    return MissionPlan(mission=renumber(items, mission_current_seq(flavour)), fence=_read_fence(r, doc),
                       rally=_read_rally(r, doc), home=home, cruise_speed_m_s=cruise_m_s, flavour=flavour)


def _read_fence(r: _Reader, doc: dict[str, Any]) -> tuple[MissionItem, ...]:
    fence = r.get(doc, "geoFence", "", dict)
    items: list[MissionItem] = []
    for i, poly in enumerate(fence.get("polygons", [])):
        where = f"geoFence.polygons[{i}]"
        vertices = r.get(poly, "polygon", where, list)
        if len(vertices) < 3:
            raise r.fail(f"{where}.polygon", f"needs at least 3 vertices, got {len(vertices)}")
        inclusion = poly.get("inclusion", True)
        cmd: int = Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        for k, vertex in enumerate(vertices):
            lat, lon = r.latlon(vertex, f"{where}.polygon[{k}]")
            items.append(MissionItem(seq=0, command=cmd, frame=Frame.GLOBAL, autocontinue=False,
                                     param1=float(len(vertices)), lat_deg=lat, lon_deg=lon,
                                     mission_type=MissionType.FENCE))
    for i, circle in enumerate(fence.get("circles", [])):
        where = f"geoFence.circles[{i}]"
        body = r.get(circle, "circle", where, dict)
        lat, lon = r.latlon(r.get(body, "center", f"{where}.circle", list), f"{where}.circle.center")
        radius = r.number(r.get(body, "radius", f"{where}.circle", (int, float)), f"{where}.circle.radius")
        inclusion = circle.get("inclusion", True)
        cmd = Cmd.NAV_FENCE_CIRCLE_INCLUSION if inclusion else Cmd.NAV_FENCE_CIRCLE_EXCLUSION
        items.append(MissionItem(seq=0, command=cmd, frame=Frame.GLOBAL, autocontinue=False, param1=radius,
                                 lat_deg=lat, lon_deg=lon, mission_type=MissionType.FENCE))
    return renumber(items, 0) if items else ()


def _read_rally(r: _Reader, doc: dict[str, Any]) -> tuple[MissionItem, ...]:
    rally = r.get(doc, "rallyPoints", "", dict)
    items: list[MissionItem] = []
    for i, point in enumerate(rally.get("points", [])):
        where = f"rallyPoints.points[{i}]"
        if not isinstance(point, list) or len(point) != 3:
            raise r.fail(where, f"must be [lat, lon, alt], got {point!r}")
        lat, lon = r.latlon(point, where)
        items.append(MissionItem(seq=0, command=Cmd.NAV_RALLY_POINT, frame=Frame.GLOBAL_RELATIVE_ALT,
                                 autocontinue=False, lat_deg=lat, lon_deg=lon,
                                 alt_m=r.number(point[2], f"{where}[2]"), mission_type=MissionType.RALLY))
    return renumber(items, 0) if items else ()


def read_plan(path: str | Path) -> MissionPlan:
    text = Path(path).read_text(encoding="utf-8")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MalformedFileError(path, f"not valid JSON: {exc.msg} (column {exc.colno})", line=exc.lineno) from None
    return plan_from_json(doc, path)
