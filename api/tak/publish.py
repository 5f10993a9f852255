"""What a mission looks like on a TAK map: pure functions from mission state and plan to :class:`Cot` events.

Uids are stable per mission and object (``mars.<mission>.<object>``), so a re-sent event moves or repaints the
same map item. The CoT types are tabled in docs/tak.md.
"""

from __future__ import annotations

import math
import socket
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from api.heatmap import colours
from api.plan_view import AlertView, PlanView
from api.tak.cot import Cot, argb, element, iso_time
from api.views import CellCentres
from mission import Grid, MissionState
from mission.scenario import Cell

DRONE_TYPE = "a-f-A-M-H-Q"  # friendly, air, military rotary wing, UAV
PERSON_TYPE = "a-f-G-U-C"  # friendly ground unit
SHAPE_TYPE = "u-d-f"  # drawn freehand shape (closed polygon)
ROUTE_TYPE = "b-m-r"
WAYPOINT_TYPE = "b-m-p-w"
PIN_TYPE = "b-m-p-s-m"  # spot map marker
CHAT_TYPE = "b-t-f"  # GeoChat
DELETE_TYPE = "t-x-d-d"
BRIDGE_TYPE = "a-f-G-E-S"  # the bridge's own SA: friendly ground equipment, sensor
ALL_CHAT = "All Chat Rooms"
_YELLOW, _RED, _WHITE, _CYAN = (255, 235, 59), (244, 67, 54), (255, 255, 255), (0, 188, 212)


@dataclass(frozen=True, slots=True)
class PublishOptions:
    """``stale_s``: how long an item stays on the map without a refresh. Heatmap: cells with ``p >=
    heat_threshold``, at most ``heat_max_cells`` of them (the most probable), filled with alpha ``heat_alpha``."""

    stale_s: float = 90.0
    heat_threshold: float = 0.05
    heat_max_cells: int = 64
    heat_alpha: int = 150
    chatroom: str = ALL_CHAT
    #: must differ from the callsign: OpenTAKServer names a queue after each, and one name for both stops it
    #: relaying anything to the bridge
    sender_uid: str = field(default_factory=lambda: f"MARS-{socket.gethostname()}")
    sender_callsign: str = "MARS"


def uid(mission_id: str, *parts: object) -> str:
    return ".".join(["mars", mission_id, *(str(p) for p in parts)])


def _links(points: Iterable[tuple[float, float]], hae_m: float | None = None) -> str:
    tail = "" if hae_m is None else f",{hae_m!r}"
    return "".join(element("link", {"point": f"{lat!r},{lon!r}{tail}"}) for lat, lon in points)


def _mars(mission_id: str, turn: int, event_seq: int) -> str:
    """MARS's own detail element: ATAK ignores it; the benchmark matches a plan to its arrival with it."""
    return element("mars", {"mission": mission_id, "turn": turn, "event_seq": event_seq})


def _bearing_deg(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Initial bearing from ``a`` to ``b`` (lat, lon in degrees), clockwise from north in [0, 360)."""
    lat1, lat2 = math.radians(a[0]), math.radians(b[0])
    dlon = math.radians(b[1] - a[1])
    y = math.sin(dlon) * math.cos(lat2)
    x = math.cos(lat1) * math.sin(lat2) - math.sin(lat1) * math.cos(lat2) * math.cos(dlon)
    return math.degrees(math.atan2(y, x)) % 360.0


@dataclass(frozen=True)
class MissionPicture:
    """One mission as the bridge sees it: its state, plan, recent alerts and where its cells are."""

    state: MissionState
    plan: PlanView | None
    alerts: Sequence[AlertView]
    grid: Grid
    centres: CellCentres
    last_event_seq: int

    @property
    def mission_id(self) -> str:
        return self.state.config.mission_id

    def at(self, cell: Cell) -> tuple[float, float]:
        r, c = cell
        return float(self.centres.lat_deg[r, c]), float(self.centres.lon_deg[r, c])

    @property
    def ground_hae_m(self) -> float:
        return self.grid.spec.origin_alt_m


def _base(pic: MissionPicture, now_s: float, opts: PublishOptions, **fields: object) -> Cot:
    return Cot(time_s=now_s, start_s=now_s, stale_s=now_s + opts.stale_s, **fields)  # type: ignore[arg-type]


def drone_cots(pic: MissionPicture, now_s: float, opts: PublishOptions) -> list[Cot]:
    out = []
    cfg = pic.state.config
    for sid in sorted(pic.state.drones):
        cell = pic.state.drones[sid]
        status = pic.state.vehicles.get(sid)
        leg = status.leg if status else ()
        nxt = next((leg[i + 1] for i, c in enumerate(leg[:-1]) if c == cell), None)
        prev = next((leg[i - 1] for i, c in enumerate(leg) if c == cell and i > 0), None)
        course = _bearing_deg(pic.at(cell), pic.at(nxt)) if nxt else (
            _bearing_deg(pic.at(prev), pic.at(cell)) if prev else 0.0)
        battery = status.battery_pct if status else None
        link = status.link if status else "unknown"
        remarks = (f"MARS drone {sid}, mission {cfg.mission_id}: battery "
                   f"{'unknown' if battery is None else f'{battery:.0f}%'}, link {link}, cell ({cell[0]}, {cell[1]})")
        lat, lon = pic.at(cell)
        out.append(_base(pic, now_s, opts, uid=uid(cfg.mission_id, "drone", sid), type=DRONE_TYPE, lat_deg=lat,
                         lon_deg=lon, hae_m=pic.ground_hae_m + cfg.survey_alt_m, ce_m=cfg.grid.cell_size_m / 2,
                         callsign=f"MARS drone {sid}", course_deg=course,
                         speed_m_s=cfg.cruise_speed_m_s if nxt else 0.0,
                         battery=None if battery is None else round(max(0.0, min(100.0, battery))),
                         xml_detail=element("remarks", None, remarks)))
    return out


def person_cot(pic: MissionPicture, now_s: float, opts: PublishOptions) -> Cot | None:
    cfg = pic.state.config
    if pic.state.person is None or cfg.tak_person_uid or cfg.tak_person_callsign:
        return None  # a TAK user is the person: their own device shows them
    lat, lon = pic.at(pic.state.person)
    r, c = pic.state.person
    return _base(pic, now_s, opts, uid=uid(cfg.mission_id, "person"), type=PERSON_TYPE, lat_deg=lat, lon_deg=lon,
                 hae_m=pic.ground_hae_m, ce_m=cfg.grid.cell_size_m / 2, callsign="MARS person",
                 xml_detail=element("remarks", None, f"the searcher on foot, cell ({r}, {c})"))


def _shape(pic: MissionPicture, now_s: float, opts: PublishOptions, *, key: str, ring: Sequence[tuple[float, float]],
           stroke: int, fill: int, weight: float, label: str, remarks: str) -> Cot:
    lat = sum(p[0] for p in ring) / len(ring)
    lon = sum(p[1] for p in ring) / len(ring)
    detail = (_links([*ring, ring[0]]) + element("strokeColor", {"value": stroke})
              + element("strokeWeight", {"value": weight}) + element("fillColor", {"value": fill})
              + element("labels_on", {"value": "false"}) + element("remarks", None, remarks))
    return _base(pic, now_s, opts, uid=key, type=SHAPE_TYPE, how="h-e", lat_deg=lat, lon_deg=lon,
                 hae_m=pic.ground_hae_m, callsign=label, xml_detail=detail)


def grid_cot(pic: MissionPicture, now_s: float, opts: PublishOptions) -> Cot:
    cfg = pic.state.config
    g = cfg.grid
    return _shape(pic, now_s, opts, key=uid(cfg.mission_id, "grid"), ring=pic.grid.outline(), stroke=argb(_CYAN),
                  fill=argb(_CYAN, 0), weight=3.0, label=f"MARS grid {cfg.name or cfg.mission_id}",
                  remarks=f"search grid {g.rows} x {g.cols} cells of {g.cell_size_m:g} m, mission {cfg.mission_id}")


def route_cot(pic: MissionPicture, now_s: float, opts: PublishOptions) -> Cot | None:
    """The recommended path from the person's cell as a route; its remarks say why it is what it is."""
    plan, state = pic.plan, pic.state
    if plan is None or state.ended or state.person is None or not plan.path:
        return None
    mid = state.config.mission_id
    cells = [state.person, *plan.path] if plan.path[0] != state.person else list(plan.path)
    links = []
    for i, cell in enumerate(cells):
        lat, lon = pic.at(cell)
        name = "start" if i == 0 else "act here" if cell == plan.act_cell and i == len(cells) - 1 else f"CP{i}"
        links.append(element("link", {"uid": uid(mid, "route", "wp", i), "type": WAYPOINT_TYPE,
                                      "point": f"{lat!r},{lon!r}", "callsign": name, "relation": "c"}))
    why = " ".join(plan.explanation) or "recommended path"
    turn = state.moves + state.acts
    detail = ("".join(links)
              + element("link_attr", {"color": argb(_YELLOW), "method": "Walking", "direction": "Infil",
                                      "routetype": "Primary", "order": "Ascending Check Points", "type": "On Foot",
                                      "prefix": "CP", "stroke": 3})
              + element("remarks", None, f"turn {turn}: {why}") + _mars(mid, turn, pic.last_event_seq))
    lat, lon = pic.at(cells[0])
    return _base(pic, now_s, opts, uid=uid(mid, "route"), type=ROUTE_TYPE, how="h-e", lat_deg=lat, lon_deg=lon,
                 hae_m=pic.ground_hae_m, callsign="MARS route", xml_detail=detail)


def pin_cot(pic: MissionPicture, now_s: float, opts: PublishOptions, pmf: npt.NDArray[np.float64]) -> Cot | None:
    plan, state = pic.plan, pic.state
    if plan is None or plan.act_cell is None or state.ended:
        return None
    r, c = plan.act_cell
    p = float(pmf[r, c])
    lat, lon = pic.at(plan.act_cell)
    mid = state.config.mission_id
    detail = (element("color", {"argb": argb(_YELLOW)})
              + element("remarks", None, f"act here: cell ({r}, {c}), P(target) = {p:.3f}")
              + element("mars", {"mission": mid, "row": r, "col": c, "p": f"{p:.6f}"}))
    return _base(pic, now_s, opts, uid=uid(mid, "pin"), type=PIN_TYPE, how="h-e", lat_deg=lat, lon_deg=lon,
                 hae_m=pic.ground_hae_m, callsign=f"ACT HERE p={p:.2f}", xml_detail=detail)


def alert_text(alert: AlertView) -> str:
    r, c = alert.cell
    return f"MARS {alert.kind.replace('_', ' ')} at cell ({r}, {c}), p={alert.probability:.2f}: {alert.cause}"


def alert_point_cots(pic: MissionPicture, now_s: float, opts: PublishOptions) -> list[Cot]:
    """A point per recent alert (newest first wins for a cell and kind)."""
    out: dict[str, Cot] = {}
    mid = pic.state.config.mission_id
    for alert in pic.alerts:
        key = uid(mid, "alert", alert.kind, *alert.cell)
        if key in out:
            continue
        lat, lon = pic.at(alert.cell)
        colour = _RED if "drop" in alert.kind else _YELLOW
        detail = element("color", {"argb": argb(colour)}) + element("remarks", None, alert_text(alert))
        out[key] = _base(pic, now_s, opts, uid=key, type=PIN_TYPE, how="h-e", lat_deg=lat, lon_deg=lon,
                         hae_m=pic.ground_hae_m, callsign=f"MARS {alert.kind.replace('_', ' ')}", xml_detail=detail)
    return list(out.values())


def chat_cot(mission_id: str, alert: AlertView, lat_lon: tuple[float, float], now_s: float, opts: PublishOptions,
             *, message_id: str) -> Cot:
    """An alert as a GeoChat message from MARS to ``opts.chatroom`` (the team's room; "All Chat Rooms" by default)."""
    room, sender = opts.chatroom, opts.sender_uid
    text = alert_text(alert)
    detail = (element("__chat", {"parent": "RootContactGroup", "groupOwner": "false", "messageId": message_id,
                                 "chatroom": room, "id": room, "senderCallsign": opts.sender_callsign},
                      inner=element("chatgrp", {"uid0": sender, "uid1": room, "id": room}))
              + element("link", {"uid": sender, "type": BRIDGE_TYPE, "relation": "p-p"})
              + element("remarks", {"source": f"BAO.F.ATAK.{sender}", "to": room, "time": iso_time(now_s)}, text)
              + element("mars", {"mission": mission_id, "kind": alert.kind, "row": alert.cell[0], "col": alert.cell[1]}))
    lat, lon = lat_lon
    return Cot(uid=f"GeoChat.{sender}.{room}.{message_id}", type=CHAT_TYPE, how="h-g-i-g-o", lat_deg=lat,
               lon_deg=lon, time_s=now_s, start_s=now_s, stale_s=now_s + 24 * 3600, xml_detail=detail)


def heat_cells(pmf: npt.NDArray[np.float64], opts: PublishOptions) -> list[Cell]:
    """The cells drawn as heatmap shapes: ``p >= heat_threshold``, the ``heat_max_cells`` most probable, row-major
    among equals."""
    rows, cols = np.nonzero(pmf >= opts.heat_threshold)
    cells = sorted(zip(rows.tolist(), cols.tolist()), key=lambda rc: (-float(pmf[rc]), rc))
    return [(int(r), int(c)) for r, c in cells[:opts.heat_max_cells]]


def heat_cots(pic: MissionPicture, now_s: float, opts: PublishOptions, pmf: npt.NDArray[np.float64]) -> list[Cot]:
    """Heatmap cells as filled squares in the PNG's colours (:func:`api.heatmap.colours`, the same log scale)."""
    mid = pic.state.config.mission_id
    cells = heat_cells(pmf, opts)
    if not cells:
        return []
    rgb = colours(np.array([pmf[c] for c in cells]))
    out = []
    for (r, c), colour in zip(cells, rgb):
        fill = argb((int(colour[0]), int(colour[1]), int(colour[2])), opts.heat_alpha)
        out.append(_shape(pic, now_s, opts, key=uid(mid, "heat", r, c), ring=pic.grid.cell_corners(r, c),
                          stroke=fill, fill=fill, weight=0.5, label=f"p={float(pmf[r, c]):.2f}",
                          remarks=f"cell ({r}, {c}): P(target) = {float(pmf[r, c]):.4f}"))
    return out


def delete_cot(target_uid: str, target_type: str, now_s: float, opts: PublishOptions) -> Cot:
    """Removes ``target_uid`` from every map now (a heatmap cell that fell below the threshold)."""
    detail = element("link", {"uid": target_uid, "relation": "none", "type": target_type}) + element("__forcedelete")
    return Cot(uid=f"{target_uid}.delete", type=DELETE_TYPE, how="h-g-i-g-o", lat_deg=0.0, lon_deg=0.0,
               time_s=now_s, start_s=now_s, stale_s=now_s + opts.stale_s, xml_detail=detail)


def bridge_sa(now_s: float, opts: PublishOptions, where: tuple[float, float] | None, version: str) -> Cot:
    """The bridge's own position report: a TAK server relays to a client only after it has sent one."""
    lat, lon = where if where is not None else (0.0, 0.0)
    return Cot(uid=opts.sender_uid, type=BRIDGE_TYPE, how="h-g-i-g-o", lat_deg=lat, lon_deg=lon, time_s=now_s,
               start_s=now_s, stale_s=now_s + opts.stale_s, callsign=opts.sender_callsign, endpoint="*:-1:stcp",
               group_name="Cyan", group_role="HQ", takv=("MARS", "MARS", "", version),
               xml_detail=element("uid", {"Droid": opts.sender_callsign}))


def mission_cots(pic: MissionPicture, now_s: float, opts: PublishOptions) -> list[Cot]:
    """Everything of one mission that is on the map now (chat messages aside: they are sent once)."""
    pmf = np.asarray(pic.state.pmf(), dtype=np.float64)
    out: list[Cot] = [grid_cot(pic, now_s, opts), *heat_cots(pic, now_s, opts, pmf)]
    out.extend(alert_point_cots(pic, now_s, opts))
    for maybe in (route_cot(pic, now_s, opts), pin_cot(pic, now_s, opts, pmf), person_cot(pic, now_s, opts)):
        if maybe is not None:
            out.append(maybe)
    out.extend(drone_cots(pic, now_s, opts))
    return out
