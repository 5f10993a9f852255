"""The mission server as a pure state machine: every hard case of the protocol, without sockets."""

from __future__ import annotations

import math

import pytest

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.items import MissionItem
from sim_vehicle.mission_server import MissionServer, ServerConfig
from sim_vehicle.outbox import Peer

GCS = Peer(245, 190, ("127.0.0.1", 5000))
OTHER = Peer(255, 230, ("127.0.0.1", 6000))


def _server(**cfg: object) -> tuple[MissionServer, mavlink.MAVLink, list[int]]:
    changed: list[int] = []
    vehicle_mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    server = MissionServer(vehicle_mav, config=ServerConfig(**cfg), on_change=changed.append)  # type: ignore[arg-type]
    return server, mavlink.MAVLink(None, srcSystem=245, srcComponent=190), changed


def _items(n: int, mission_type: int = 0, command: int = 16, frame: int = 6) -> list[MissionItem]:
    return [MissionItem(seq=i, command=command, frame=frame, lat_deg=47.0 + i * 1e-4, lon_deg=8.0, alt_m=10.0 + i,
                        param1=float(i), mission_type=mission_type) for i in range(n)]


def _one(outs: list, name: str):  # type: ignore[no-untyped-def]
    assert [o.msg.get_type() for o in outs] == [name], outs
    return outs[0].msg


def _upload(server: MissionServer, gcs: mavlink.MAVLink, items: list[MissionItem], mission_type: int = 0,
            now: float = 0.0) -> int:
    req = _one(server.handle(gcs.mission_count_encode(1, 1, len(items), mission_type), GCS, now), "MISSION_REQUEST_INT")
    while True:
        assert req.get_type() == "MISSION_REQUEST_INT"
        msg = codec.item_to_int(gcs, items[req.seq], target_system=1, target_component=1)
        outs = server.handle(msg, GCS, now)
        req = outs[0].msg
        if req.get_type() == "MISSION_ACK":
            return int(req.type)


def test_upload_then_download_round_trip_for_each_type() -> None:
    server, gcs, changed = _server()
    for mtype, command in ((0, 16), (1, 5003), (2, 5100)):
        items = _items(4, mtype, command)
        assert _upload(server, gcs, items, mtype) == mavlink.MAV_MISSION_ACCEPTED
        count = _one(server.handle(gcs.mission_request_list_encode(1, 1, mtype), GCS, 1.0), "MISSION_COUNT")
        assert (count.count, count.mission_type) == (4, mtype)
        down = [codec.item_from_wire(_one(server.handle(gcs.mission_request_int_encode(1, 1, i, mtype), GCS, 1.0),
                                          "MISSION_ITEM_INT")) for i in range(4)]
        assert all(a.close_to(b) for a, b in zip(items, down))
    assert changed == [0, 1, 2]
    assert len(server.items(0)) == len(server.items(1)) == len(server.items(2)) == 4


def test_old_mission_stays_until_the_new_one_is_complete() -> None:
    server, gcs, _ = _server()
    old = _items(2)
    _upload(server, gcs, old)
    server.handle(gcs.mission_count_encode(1, 1, 3, 0), GCS, 0.0)
    server.handle(codec.item_to_int(gcs, _items(3)[0], target_system=1, target_component=1), GCS, 0.0)
    assert server.items() == old and server.uploading


def test_duplicate_count_and_items_re_request_the_expected_item() -> None:
    server, gcs, _ = _server()
    items = _items(3)
    _one(server.handle(gcs.mission_count_encode(1, 1, 3, 0), GCS, 0.0), "MISSION_REQUEST_INT")
    assert server.handle(gcs.mission_count_encode(1, 1, 3, 0), GCS, 0.01) == []  # a duplicate datagram
    again = _one(server.handle(gcs.mission_count_encode(1, 1, 3, 0), GCS, 0.15), "MISSION_REQUEST_INT")
    assert again.seq == 0
    server.handle(codec.item_to_int(gcs, items[0], target_system=1, target_component=1), GCS, 0.2)
    assert server.handle(codec.item_to_int(gcs, items[0], target_system=1, target_component=1), GCS, 0.21) == []
    dup = _one(server.handle(codec.item_to_int(gcs, items[0], target_system=1, target_component=1), GCS, 0.35),
               "MISSION_REQUEST_INT")
    assert dup.seq == 1 and server.items() == []


def test_lost_final_ack_is_repeated_and_a_resent_last_item_is_re_acked() -> None:
    server, gcs, _ = _server(ack_repeats=2)
    items = _items(2)
    assert _upload(server, gcs, items) == mavlink.MAV_MISSION_ACCEPTED
    repeats = server.tick(0.25) + server.tick(0.5) + server.tick(0.75)
    assert [o.msg.get_type() for o in repeats] == ["MISSION_ACK", "MISSION_ACK"]
    ack = _one(server.handle(codec.item_to_int(gcs, items[-1], target_system=1, target_component=1), GCS, 1.0),
               "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED


def test_ack_repeats_stop_when_the_gcs_moves_on() -> None:
    server, gcs, _ = _server(ack_repeats=3)
    _upload(server, gcs, _items(2))
    server.handle(gcs.mission_request_list_encode(1, 1, 0), GCS, 0.05)
    assert server.tick(0.3) == [] and server.tick(0.6) == []


def test_item_ahead_of_sequence_is_rejected_with_invalid_sequence() -> None:
    server, gcs, _ = _server()
    items = _items(3)
    server.handle(gcs.mission_count_encode(1, 1, 3, 0), GCS, 0.0)
    ack = _one(server.handle(codec.item_to_int(gcs, items[2], target_system=1, target_component=1), GCS, 0.0),
               "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_INVALID_SEQUENCE and not server.uploading


@pytest.mark.parametrize(("item", "result"), [
    (MissionItem(seq=0, command=16, frame=10, lat_deg=47.0, lon_deg=8.0, alt_m=5.0), mavlink.MAV_MISSION_UNSUPPORTED_FRAME),
    (MissionItem(seq=0, command=16, frame=6, lat_deg=95.0, lon_deg=8.0, alt_m=5.0), mavlink.MAV_MISSION_INVALID_PARAM5_X),
    (MissionItem(seq=0, command=16, frame=6, lat_deg=47.0, lon_deg=8.0, alt_m=math.nan), mavlink.MAV_MISSION_INVALID_PARAM7),
    (MissionItem(seq=0, command=5100, frame=6, lat_deg=47.0, lon_deg=8.0, alt_m=5.0), mavlink.MAV_MISSION_UNSUPPORTED),
])
def test_bad_items_are_rejected_with_the_matching_result(item: MissionItem, result: int) -> None:
    server, gcs, _ = _server()
    server.handle(gcs.mission_count_encode(1, 1, 1, 0), GCS, 0.0)
    ack = _one(server.handle(codec.item_to_int(gcs, item, target_system=1, target_component=1), GCS, 0.0), "MISSION_ACK")
    assert ack.type == result and server.items() == []


def test_too_many_items_is_no_space() -> None:
    server, gcs, _ = _server(capacity=((0, 5), (1, 5), (2, 5)))
    ack = _one(server.handle(gcs.mission_count_encode(1, 1, 6, 0), GCS, 0.0), "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_NO_SPACE


def test_timeouts_re_request_then_cancel() -> None:
    server, gcs, _ = _server(item_timeout_s=0.2, give_up_s=1.0)
    server.handle(gcs.mission_count_encode(1, 1, 2, 0), GCS, 0.0)
    assert server.tick(0.1) == []
    assert _one(server.tick(0.25), "MISSION_REQUEST_INT").seq == 0
    t, outs = 0.25, []
    while server.uploading and t < 3.0:
        t += 0.05
        outs = server.tick(t)
    assert not server.uploading and 1.0 <= t < 1.4
    assert outs[-1].msg.get_type() == "MISSION_ACK" and outs[-1].msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED


def test_a_second_gcs_is_denied_while_one_uploads() -> None:
    server, gcs, _ = _server()
    server.handle(gcs.mission_count_encode(1, 1, 2, 0), GCS, 0.0)
    ack = _one(server.handle(gcs.mission_count_encode(1, 1, 2, 0), OTHER, 0.0), "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_DENIED and ack.target_system == OTHER.system_id


def test_legacy_request_is_answered_with_item_int_and_past_the_end_is_invalid() -> None:
    server, gcs, _ = _server()
    _upload(server, gcs, _items(2))
    item = _one(server.handle(gcs.mission_request_encode(1, 1, 1, 0), GCS, 0.0), "MISSION_ITEM_INT")
    assert item.seq == 1 and item.target_system == GCS.system_id and item.target_component == GCS.component_id
    ack = _one(server.handle(gcs.mission_request_int_encode(1, 1, 2, 0), GCS, 0.0), "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_INVALID_SEQUENCE


def test_clear_one_type_or_all_and_count_zero_clears() -> None:
    server, gcs, _changed = _server()
    _upload(server, gcs, _items(2))
    _upload(server, gcs, _items(2, 1, 5003), 1)
    _one(server.handle(gcs.mission_clear_all_encode(1, 1, 1), GCS, 0.0), "MISSION_ACK")
    assert server.items(1) == [] and len(server.items(0)) == 2
    _one(server.handle(gcs.mission_count_encode(1, 1, 0, 0), GCS, 0.0), "MISSION_ACK")
    assert server.items(0) == []
    _upload(server, gcs, _items(1, 2, 5100), 2)
    _one(server.handle(gcs.mission_clear_all_encode(1, 1, 255), GCS, 0.0), "MISSION_ACK")
    assert server.items(2) == []


def test_legacy_mission_item_upload_is_accepted() -> None:
    server, gcs, _ = _server()
    items = _items(2)
    server.handle(gcs.mission_count_encode(1, 1, 2, 0), GCS, 0.0)
    server.handle(codec.item_to_legacy(gcs, items[0], target_system=1, target_component=1), GCS, 0.0)
    ack = _one(server.handle(codec.item_to_legacy(gcs, items[1], target_system=1, target_component=1), GCS, 0.0),
               "MISSION_ACK")
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert all(a.close_to(b, pos_tol_deg=1e-5) for a, b in zip(items, server.items()))


def test_a_repeated_download_request_is_answered_twice() -> None:
    server, gcs, _ = _server()
    _upload(server, gcs, _items(3))
    assert len(server.handle(gcs.mission_request_list_encode(1, 1, 0), GCS, 1.0)) == 1
    assert len(server.handle(gcs.mission_request_list_encode(1, 1, 0), GCS, 1.5)) == 2  # the COUNT was lost
    assert len(server.handle(gcs.mission_request_int_encode(1, 1, 0, 0), GCS, 1.6)) == 1
    assert len(server.handle(gcs.mission_request_int_encode(1, 1, 1, 0), GCS, 1.7)) == 1
    twice = server.handle(gcs.mission_request_int_encode(1, 1, 1, 0), GCS, 2.2)
    assert [o.msg.seq for o in twice] == [1, 1]
