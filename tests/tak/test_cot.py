"""Every CoT event MARS builds, encoded both ways and read back field by field (takproto's and our parser)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import takproto
from hypothesis import given
from hypothesis import strategies as st

from api.plan_view import AlertView, PlanView
from api.tak.cot import Cot, argb, iso_time, parse_time, rgb_of, to_mesh, to_stream, to_xml
from api.tak.parse import parse_frame
from api.tak.publish import (
    PublishOptions,
    bridge_sa,
    chat_cot,
    delete_cot,
    drone_cots,
    grid_cot,
    mission_cots,
    person_cot,
    pin_cot,
    route_cot,
)
from tests.tak.pictures import picture

NOW = 1_797_000_000.25
OPTS = PublishOptions(stale_s=90.0)


def _all_built() -> list[Cot]:
    pic = picture()
    out = mission_cots(pic, NOW, OPTS)
    out.append(chat_cot("m1", AlertView("likely_target", (2, 3), 0.91, "read present twice"), (47.0, 8.0), NOW, OPTS,
                        message_id="m1-7-0"))
    out.append(delete_cot("mars.m1.heat.1.1", "u-d-f", NOW, OPTS))
    out.append(bridge_sa(NOW, OPTS, (47.0, 8.0), "0.1.0"))
    return out


def test_every_kind_of_event_is_built() -> None:
    types = {c.type for c in _all_built()}
    assert {"a-f-A-M-H-Q", "a-f-G-U-C", "u-d-f", "b-m-r", "b-m-p-s-m", "b-t-f", "t-x-d-d", "a-f-G-E-S"} <= types


@pytest.mark.parametrize("index", range(len(_all_built())))
def test_xml_reads_back_with_takproto_and_ours(index: int) -> None:
    cot = _all_built()[index]
    xml = to_xml(cot)
    root = ET.fromstring(xml)
    assert (root.get("uid"), root.get("type"), root.get("how")) == (cot.uid, cot.type, cot.how)
    assert parse_time(root.get("stale", "")) == pytest.approx(cot.stale_s, abs=1e-3)
    assert parse_time(root.get("time", "")) == pytest.approx(cot.time_s, abs=1e-3)
    point = root.find("point")
    assert point is not None and float(point.get("lat", "")) == cot.lat_deg and float(point.get("lon", "")) == cot.lon_deg
    # takproto's own XML -> protobuf conversion agrees with ours, field by field
    theirs = takproto.functions.xml2message(xml).cotEvent
    ours = parse_frame(to_stream(cot))
    assert (theirs.uid, theirs.type, theirs.how) == (ours.uid, ours.type, ours.how)
    assert theirs.staleTime == round(cot.stale_s * 1000) == round(ours.stale_s * 1000)
    assert (theirs.lat, theirs.lon, theirs.hae) == (ours.lat_deg, ours.lon_deg, ours.hae_m)
    if cot.callsign:
        assert theirs.detail.contact.callsign == ours.callsign == cot.callsign
    if cot.course_deg is not None:
        assert theirs.detail.track.course == pytest.approx(cot.course_deg)
        assert theirs.detail.track.speed == pytest.approx(cot.speed_m_s or 0.0)
    if cot.battery is not None:
        assert theirs.detail.status.battery == cot.battery
    # our XML parser gives back the event we built
    assert parse_frame(xml) == cot
    assert parse_frame(to_mesh(cot)) == cot


def _links(cot: Cot) -> list[tuple[float, float]]:
    root = ET.fromstring(f"<d>{cot.xml_detail}</d>")
    return [tuple(float(x) for x in el.get("point", "").split(",")[:2]) for el in root.iter("link")]  # type: ignore[misc]


def test_drone_fields() -> None:
    pic = picture(battery=76.4)
    (drone,) = drone_cots(pic, NOW, OPTS)
    assert drone.uid == "mars.m1.drone.1" and drone.type == "a-f-A-M-H-Q"
    cfg = pic.state.config
    assert drone.hae_m == cfg.grid.origin_alt_m + cfg.survey_alt_m
    assert (drone.lat_deg, drone.lon_deg) == pic.at(pic.state.drones[1])
    assert drone.battery == 76 and "battery 76%" in drone.xml_detail
    # the drone at (4, 8) flies its leg west along row 4: course about 270 degrees
    assert drone.course_deg == pytest.approx(270.0, abs=0.5) and drone.speed_m_s == cfg.cruise_speed_m_s
    assert drone.stale_s == NOW + OPTS.stale_s


def test_route_links_follow_the_path_and_say_why() -> None:
    pic = picture()
    route = route_cot(pic, NOW, OPTS)
    assert route is not None and route.type == "b-m-r" and route.uid == "mars.m1.route"
    assert pic.plan is not None and pic.state.person is not None
    assert _links(route) == [pic.at(c) for c in [pic.state.person, *pic.plan.path]]
    assert "closer to the likely cell" in route.xml_detail  # the explanation is in the remarks


def test_pin_has_the_cells_probability() -> None:
    pic = picture()
    pin = pin_cot(pic, NOW, OPTS, np.asarray(pic.state.pmf()))
    assert pin is not None and pic.plan is not None and pic.plan.act_cell is not None
    assert (pin.lat_deg, pin.lon_deg) == pic.at(pic.plan.act_cell)
    p = float(np.asarray(pic.state.pmf())[pic.plan.act_cell])
    assert f"P(target) = {p:.3f}" in pin.xml_detail


def test_grid_outline_is_a_closed_shape_on_the_corners() -> None:
    pic = picture()
    shape = grid_cot(pic, NOW, OPTS)
    ring = _links(shape)
    assert ring[0] == ring[-1] and ring[:-1] == pic.grid.outline()


def test_person_is_not_drawn_when_a_tak_user_is_the_person() -> None:
    assert person_cot(picture(), NOW, OPTS) is not None
    assert person_cot(picture(tak_person_uid="ANDROID-1"), NOW, OPTS) is None


def test_no_route_or_pin_without_a_plan() -> None:
    pic = picture(plan=PlanView(robot_legs={}))
    assert route_cot(pic, NOW, OPTS) is None and pin_cot(pic, NOW, OPTS, np.asarray(pic.state.pmf())) is None


def test_chat_is_geochat_to_the_room() -> None:
    alert = AlertView("confidence_dropped", (1, 2), 0.2, "read absent")
    chat = chat_cot("m1", alert, (47.0, 8.0), NOW, OPTS, message_id="x-1")
    assert chat.uid == f"GeoChat.{OPTS.sender_uid}.All Chat Rooms.x-1" and chat.type == "b-t-f"
    root = ET.fromstring(f"<d>{chat.xml_detail}</d>")
    chat_el, remarks = root.find("__chat"), root.find("remarks")
    assert chat_el is not None and chat_el.get("chatroom") == "All Chat Rooms" and chat_el.get("senderCallsign") == "MARS"
    assert remarks is not None and "confidence dropped at cell (1, 2)" in (remarks.text or "")
    assert takproto.functions.xml2message(to_xml(chat)).takControl.contactUid == OPTS.sender_uid


def test_restamp_moves_times_only() -> None:
    cot = _all_built()[0]
    again = cot.restamped(NOW + 10, 30)
    assert again.content_key() == cot.content_key() and again.stale_s == NOW + 40


@given(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
def test_argb_round_trip(a: int, r: int, g: int, b: int) -> None:
    value = argb((r, g, b), a)
    assert -(1 << 31) <= value < 1 << 31 and rgb_of(value) == (a, r, g, b)


@given(st.floats(0, 4e9))
def test_time_round_trip(t: float) -> None:
    assert parse_time(iso_time(t)) == pytest.approx(t, abs=6e-4)
