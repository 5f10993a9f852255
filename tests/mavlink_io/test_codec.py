"""Wire <-> SI conversions round-trip at wire precision, through real packed bytes."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from mavlink_io import codec
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType

lat = st.floats(-90, 90, allow_nan=False)
lon = st.floats(-180, 180, allow_nan=False)
alt = st.floats(-500, 10000, allow_nan=False)
param = st.one_of(st.just(math.nan), st.floats(-1e6, 1e6, allow_nan=False, width=32))


def _wire(msg: codec.Message) -> codec.Message:
    sender = codec.Codec(1, 1)
    (out,) = codec.Codec.parse(sender.pack(msg))
    return out


@given(lat, lon, alt, param, param, st.integers(0, 65535), st.sampled_from(list(MissionType)[:3]))
def test_mission_item_int_round_trip(lat_deg: float, lon_deg: float, alt_m: float, p1: float, p4: float,
                                     seq: int, mtype: MissionType) -> None:
    item = MissionItem(seq=seq, command=Cmd.NAV_WAYPOINT, frame=Frame.GLOBAL_RELATIVE_ALT_INT, param1=p1,
                       param4=p4, lat_deg=lat_deg, lon_deg=lon_deg, alt_m=alt_m, mission_type=mtype)
    sender = codec.Codec(250, 190)
    back = codec.item_from_wire(_wire(codec.item_to_int(sender.mav, item, target_system=1, target_component=1)))
    assert back.close_to(item)
    assert abs(back.lat_deg - lat_deg) <= 0.5e-7 + 1e-12


def test_legacy_mission_item_is_read_as_degrees() -> None:
    item = MissionItem(seq=3, command=Cmd.NAV_LAND, frame=Frame.GLOBAL_RELATIVE_ALT, lat_deg=47.3977419,
                       lon_deg=8.5455938, alt_m=0.0)
    sender = codec.Codec(250, 190)
    back = codec.item_from_wire(_wire(codec.item_to_legacy(sender.mav, item, target_system=1, target_component=1)))
    assert back.command == Cmd.NAV_LAND and back.frame == Frame.GLOBAL_RELATIVE_ALT
    assert abs(back.lat_deg - item.lat_deg) < 1e-5 and abs(back.lon_deg - item.lon_deg) < 1e-5


def test_unit_helpers() -> None:
    assert codec.deg_to_e7(47.3977419) == 473977419
    assert codec.deg_to_e7(math.nan) == 0
    assert codec.deg_to_e7(1e9) == codec.INT32_MAX
    assert codec.m_to_mm(12.3456) == 12346 and codec.mm_to_m(12346) == 12.346
    assert codec.e7_to_deg(-1) == -1e-7


@given(lat, lon, st.integers(0, 2**31), st.booleans(), st.integers(0, 100), st.integers(-1, 500))
def test_detection_round_trip(lat_deg: float, lon_deg: float, seq: int, present: bool, conf: int, row: int) -> None:
    det = codec.Detection(seq=seq, time_s=12.5, lat_deg=lat_deg, lon_deg=lon_deg, alt_m=512.25, row=row,
                          col=row + 1, present=present, confidence=conf / 100)
    back = codec.detection_from_wire(_wire(codec.detection_to_wire(codec.Codec(1, 1).mav, det, target_system=250)))
    assert back.seq == seq and back.present is present and back.row == row and back.col == row + 1
    assert back.confidence == conf / 100 and back.time_s == 12.5 and back.alt_m == 512.25
    assert abs(back.lat_deg - lat_deg) <= 1e-7 and abs(back.lon_deg - lon_deg) <= 1e-7


def test_position_round_trip_and_unknown_heading() -> None:
    pos = codec.Position(time_s=3.25, lat_deg=-33.5, lon_deg=151.25, alt_m=40.5, relative_alt_m=12.0,
                         vn_m_s=1.5, ve_m_s=-2.0, vd_m_s=0.25, heading_deg=359.99)
    back = codec.position_from_wire(_wire(codec.position_to_wire(codec.Codec(1, 1).mav, pos)))
    assert back == pos
    unknown = codec.position_from_wire(_wire(codec.position_to_wire(
        codec.Codec(1, 1).mav, codec.Position(0.0, 0.0, 0.0, 0.0, 0.0))))
    assert math.isnan(unknown.heading_deg)


def test_battery_from_sys_status() -> None:
    mav = codec.Codec(1, 1).mav
    msg = mav.sys_status_encode(0, 0, 0, 500, 12600, -1, 76, 0, 0, 0, 0, 0, 0)
    bat = codec.battery_from_wire(_wire(msg))
    assert bat.remaining_pct == 76 and bat.voltage_v == 12.6


def test_parse_skips_garbage_and_keeps_the_rest() -> None:
    c = codec.Codec(7, 1)
    hb = c.mav.heartbeat_encode(2, 12, 0, 0, 4)
    data = b"garbage" + c.pack(hb) + c.pack(hb)[:-3]
    msgs = codec.Codec.parse(data)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"]
    assert msgs[0].get_srcSystem() == 7


def test_frames_of_one_datagram_decode_independently() -> None:
    c = codec.Codec(7, 1)
    hb = c.pack(c.mav.heartbeat_encode(2, 12, 0, 0, 4))
    v1 = c.mav.heartbeat_encode(2, 12, 0, 0, 4).pack(c.mav, force_mavlink1=True)
    corrupt = bytearray(c.pack(c.mav.mission_item_reached_encode(3)))
    corrupt[-1] ^= 0xFF  # bad CRC
    msgs, bad = c.decode_checked(hb + v1 + bytes(corrupt) + hb)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"] * 3 and bad
    msgs, bad = c.decode_checked(hb + v1)
    assert len(msgs) == 2 and not bad
    assert c.decode(hb[:-1]) == []  # truncated: nothing, and the next datagram is unaffected
    assert [m.get_type() for m in c.decode(hb)] == ["HEARTBEAT"]
