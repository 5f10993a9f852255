"""The mission-protocol machines without sockets: scripted exchanges for each hard case, and whole transfers
over a seeded lossy in-memory network."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavlink_io import codec
from mavlink_io.codec import Codec
from mavlink_io.errors import MissionRejectedError, MissionResult, MissionTimeoutError
from mavlink_io.items import Cmd, MissionItem, MissionType, missions_match
from mavlink_io.mission_download import Download
from mavlink_io.mission_protocol import Clear, Timeouts, Upload
from tests.mavlink_io.memnet import Faults, MemNet, StrictSequentialPeer, VehiclePeer

GCS = Codec(250, 190)
V = Codec(1, 1)


def mission(n: int, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
    cmd = {0: Cmd.NAV_WAYPOINT, 1: Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, 2: Cmd.NAV_RALLY_POINT}[mission_type]
    return [MissionItem(seq=i, command=cmd, current=i == 0, param1=4.0 if mission_type == 1 else 0.0,
                        lat_deg=47.397742 + 1e-5 * i, lon_deg=8.545594 - 2e-5 * i, alt_m=12.0 + 0.1 * i,
                        mission_type=mission_type) for i in range(n)]


def wire(msg: codec.Message, sender: Codec = V) -> codec.Message:
    (out,) = Codec.parse(sender.pack(msg))
    return out


def req(seq: int, mtype: int = 0, legacy: bool = False) -> codec.Message:
    enc = V.mav.mission_request_encode if legacy else V.mav.mission_request_int_encode
    return wire(enc(250, 190, seq, mtype))


def ack(result: int, mtype: int = 0) -> codec.Message:
    return wire(V.mav.mission_ack_encode(250, 190, result, mtype))


def kinds(msgs: list[codec.Message]) -> list[tuple[str, int]]:
    return [(m.get_type(), getattr(m, "seq", getattr(m, "count", -1))) for m in msgs]


def test_upload_answers_duplicates_and_out_of_order_requests_idempotently() -> None:
    up = Upload(GCS.mav, mission(3), target_system=1)
    assert kinds(up.start(0.0)) == [("MISSION_COUNT", 3)]
    assert kinds(up.on_message(req(0), 0.1)) == [("MISSION_ITEM_INT", 0)]
    assert kinds(up.on_message(req(0), 0.2)) == [("MISSION_ITEM_INT", 0)]  # duplicate: same answer
    assert kinds(up.on_message(req(2), 0.3)) == [("MISSION_ITEM_INT", 2)]  # out of order: answer what is asked
    assert up.on_message(req(7), 0.3) == []                                 # outside the mission: ignored
    assert up.on_message(ack(MissionResult.INVALID_SEQUENCE), 0.35) == []   # stray: not fatal
    assert not up.done
    assert kinds(up.on_message(req(1), 0.4)) == [("MISSION_ITEM_INT", 1)]
    assert kinds(up.on_message(req(2), 0.5)) == [("MISSION_ITEM_INT", 2)]
    up.on_message(ack(MissionResult.ACCEPTED), 0.6)
    assert up.done and up.result == 3


def test_upload_ignores_an_early_accepted_ack_from_an_earlier_transfer() -> None:
    up = Upload(GCS.mav, mission(2), target_system=1)
    up.start(0.0)
    up.on_message(ack(MissionResult.ACCEPTED), 0.01)
    assert not up.done
    up.on_message(req(0), 0.02)
    up.on_message(req(1), 0.03)
    up.on_message(ack(MissionResult.ACCEPTED), 0.04)
    assert up.done


def test_upload_answers_legacy_requests_with_int_items_unless_asked_otherwise() -> None:
    up = Upload(GCS.mav, mission(2), target_system=1)
    up.start(0.0)
    assert kinds(up.on_message(req(0, legacy=True), 0.1)) == [("MISSION_ITEM_INT", 0)]
    old = Upload(GCS.mav, mission(2), target_system=1, legacy_items=True)
    old.start(0.0)
    (item,) = old.on_message(req(1, legacy=True), 0.1)
    assert item.get_type() == "MISSION_ITEM"
    assert codec.item_from_wire(wire(item, GCS)).close_to(mission(2)[1], pos_tol_deg=1e-5)


def test_upload_ignores_other_systems_and_other_mission_types() -> None:
    up = Upload(GCS.mav, mission(2), target_system=1)
    up.start(0.0)
    other = Codec(2, 1)
    assert up.on_message(wire(other.mav.mission_request_int_encode(250, 190, 0, 0), other), 0.1) == []
    assert up.on_message(req(0, mtype=MissionType.FENCE), 0.1) == []
    assert kinds(up.on_message(req(0), 0.1)) == [("MISSION_ITEM_INT", 0)]


def test_upload_rejection_carries_the_mission_result() -> None:
    up = Upload(GCS.mav, mission(5), target_system=1)
    up.start(0.0)
    up.on_message(req(0), 0.1)
    with pytest.raises(MissionRejectedError) as info:
        up.on_message(ack(MissionResult.NO_SPACE), 0.2)
    assert info.value.result is MissionResult.NO_SPACE and info.value.seq == 0
    assert "NO_SPACE" in str(info.value)


def test_upload_resends_the_last_message_then_times_out_with_the_stage() -> None:
    up = Upload(GCS.mav, mission(2), target_system=1, timeouts=Timeouts(step_s=1.0, retries=2))
    up.start(0.0)
    assert up.on_timeout(0.5) == []  # not yet
    assert kinds(up.on_timeout(1.0)) == [("MISSION_COUNT", 2)]
    assert kinds(up.on_timeout(2.0)) == [("MISSION_COUNT", 2)]
    with pytest.raises(MissionTimeoutError) as info:
        up.on_timeout(3.0)
    assert isinstance(info.value, TimeoutError)
    assert info.value.stage == "MISSION_REQUEST" and info.value.attempts == 3


def test_lost_final_ack_the_last_item_is_resent_and_reacknowledged() -> None:
    up = Upload(GCS.mav, mission(2), target_system=1, timeouts=Timeouts(step_s=1.0))
    up.start(0.0)
    up.on_message(req(0), 0.1)
    up.on_message(req(1), 0.2)
    # the vehicle's ACK is lost: on timeout the last item goes out again, the vehicle re-ACKs it
    assert kinds(up.on_timeout(1.2)) == [("MISSION_ITEM_INT", 1)]
    up.on_message(ack(MissionResult.ACCEPTED), 1.3)
    assert up.done


def test_download_skips_duplicates_and_accepts_legacy_items_then_acks() -> None:
    items = mission(3)
    dl = Download(GCS.mav, target_system=1, timeouts=Timeouts(window=1))
    assert kinds(dl.start(0.0)) == [("MISSION_REQUEST_LIST", -1)]
    assert kinds(dl.on_message(wire(V.mav.mission_count_encode(250, 190, 3, 0)), 0.1)) == [("MISSION_REQUEST_INT", 0)]
    assert dl.on_message(wire(V.mav.mission_count_encode(250, 190, 3, 0)), 0.1) == []  # duplicate count
    item0 = wire(codec.item_to_int(V.mav, items[0], target_system=250, target_component=190))
    assert kinds(dl.on_message(item0, 0.2)) == [("MISSION_REQUEST_INT", 1)]
    assert dl.on_message(item0, 0.2) == []  # duplicate item
    legacy1 = wire(codec.item_to_legacy(V.mav, items[1], target_system=250, target_component=190))
    assert kinds(dl.on_message(legacy1, 0.3)) == [("MISSION_REQUEST_INT", 2)]
    assert kinds(dl.on_timeout(0.3 + 0.25)) == [("MISSION_REQUEST_INT", 2)]  # item 2 lost: ask again
    out = dl.on_message(wire(codec.item_to_int(V.mav, items[2], target_system=250, target_component=190)), 0.6)
    assert [(m.get_type(), m.type) for m in out] == [("MISSION_ACK", 0)]
    assert dl.done and len(dl.result) == 3
    assert dl.result[0].close_to(items[0]) and dl.result[2].close_to(items[2])
    assert dl.result[1].close_to(items[1], pos_tol_deg=1e-5)  # legacy float32 degrees


def test_download_times_out_waiting_for_the_count() -> None:
    dl = Download(GCS.mav, target_system=1, mission_type=MissionType.RALLY, timeouts=Timeouts(step_s=0.5, retries=1))
    dl.start(0.0)
    assert kinds(dl.on_timeout(0.5)) == [("MISSION_REQUEST_LIST", -1)]
    with pytest.raises(MissionTimeoutError, match="MISSION_COUNT"):
        dl.on_timeout(1.0)


def test_clear_all_types_and_rejection() -> None:
    c = Clear(GCS.mav, target_system=1, mission_type=MissionType.ALL)
    (msg,) = c.start(0.0)
    assert msg.get_type() == "MISSION_CLEAR_ALL" and msg.mission_type == 255
    c.on_message(ack(0, 255), 0.1)
    assert c.done
    c2 = Clear(GCS.mav, target_system=1)
    c2.start(0.0)
    with pytest.raises(MissionRejectedError) as info:
        c2.on_message(ack(MissionResult.DENIED), 0.1)
    assert info.value.result is MissionResult.DENIED


def test_illegal_restart_names_the_phases() -> None:
    up = Upload(GCS.mav, mission(1), target_system=1)
    up.start(0.0)
    with pytest.raises(RuntimeError, match="expected phase idle, got await_request"):
        up.start(0.1)


@pytest.mark.parametrize("mtype", [MissionType.MISSION, MissionType.FENCE, MissionType.RALLY])
def test_upload_download_clear_each_type_over_a_clean_network(mtype: int) -> None:
    peer = VehiclePeer()
    net = MemNet(peer, rng=1)
    items = mission(7, mtype)
    assert net.run(Upload(GCS.mav, items, target_system=1, mission_type=mtype)) == 7
    assert missions_match(peer.lists[mtype], items)
    assert missions_match(net.run(Download(GCS.mav, target_system=1, mission_type=mtype)), items)
    net.run(Clear(GCS.mav, target_system=1, mission_type=mtype))
    assert net.run(Download(GCS.mav, target_system=1, mission_type=mtype)) == []


def test_empty_upload_clears() -> None:
    peer = VehiclePeer()
    peer.lists[0] = mission(3)
    assert MemNet(peer, rng=2).run(Upload(GCS.mav, [], target_system=1)) == 0
    assert peer.lists[0] == []


def test_vehicle_rejection_of_the_count_surfaces() -> None:
    with pytest.raises(MissionRejectedError) as info:
        MemNet(VehiclePeer(reject_count_with=MissionResult.NO_SPACE), rng=3).run(
            Upload(GCS.mav, mission(3), target_system=1))
    assert info.value.result is MissionResult.NO_SPACE


def test_legacy_vehicle_requests_are_answered_end_to_end() -> None:
    peer = VehiclePeer(legacy_requests=True)
    MemNet(peer, rng=4).run(Upload(GCS.mav, mission(5), target_system=1))
    assert missions_match(peer.lists[0], mission(5))


def test_a_dead_link_times_out_within_the_retry_budget() -> None:
    net = MemNet(VehiclePeer(), faults=Faults(loss=1.0), rng=5)
    with pytest.raises(MissionTimeoutError):
        net.run(Upload(GCS.mav, mission(3), target_system=1, timeouts=Timeouts(step_s=1.5, retries=5)))
    assert 8.9 <= net.now <= 9.1  # 1 try + 5 retries of 1.5 s
    assert net.sent["gcs"] == 6


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 60), window=st.integers(1, 8),
       loss=st.sampled_from([0.0, 0.1, 0.3]), dup=st.sampled_from([0.0, 0.2]), reorder=st.sampled_from([0.0, 0.3]))
def test_lossy_network_upload_then_download_matches(seed: int, n: int, window: int, loss: float, dup: float,
                                                     reorder: float) -> None:
    """Property: on a lossy, duplicating, reordering link a transfer either succeeds with exactly the mission
    or raises a timeout; it never ends with a wrong mission."""
    peer = VehiclePeer()
    net = MemNet(peer, faults=Faults(loss=loss, duplicate=dup, reorder=reorder), rng=seed)
    items = mission(n)
    timeouts = Timeouts(step_s=0.5, item_s=0.1, retries=10, window=window)
    try:
        net.run(Upload(GCS.mav, items, target_system=1, timeouts=timeouts))
    except MissionTimeoutError:
        assert loss > 0
        return
    # The ACK may be the only thing that arrived: the vehicle holds the whole mission.
    assert missions_match(peer.lists[0], items)
    try:
        got = net.run(Download(GCS.mav, target_system=1, timeouts=timeouts))
    except MissionTimeoutError:
        assert loss > 0
        return
    assert missions_match(got, items)


def test_download_resyncs_a_strictly_sequential_vehicle_after_a_stale_request() -> None:
    """A late duplicate request rewinds a MAVSDK-like vehicle; the download walks it forward again."""
    peer = StrictSequentialPeer()
    peer.lists[0] = mission(6)
    dl = Download(GCS.mav, target_system=1, timeouts=Timeouts(window=1, item_s=0.1))
    net = MemNet(peer, rng=6)
    net._send("peer", dl.start(0.0), GCS)
    # Drive by hand: deliver everything up to item 4, then inject a stale request for item 1.
    while len(dl.items) < 4:
        pkt = net._queue.pop(0)
        for m in Codec.parse(pkt.data):
            target = peer if pkt.to == "peer" else dl
            replies = target.on_message(m, pkt.at)
            net._send("gcs" if pkt.to == "peer" else "peer", replies, peer.codec if pkt.to == "peer" else GCS)
    # A late duplicate of the request for item 1 reaches the vehicle: it rewinds, and its answer is dropped.
    peer.on_message(wire(GCS.mav.mission_request_int_encode(1, 1, 1, 0), GCS), net.now)
    got = net.run_more(dl)
    assert missions_match(got, mission(6))
    assert peer.ignored >= 1


def test_download_starts_over_when_the_vehicle_abandons_the_transfer() -> None:
    peer = StrictSequentialPeer()
    peer.lists[0] = mission(5)
    dl = Download(GCS.mav, target_system=1, timeouts=Timeouts(window=3, item_s=0.1, item_retries=2))
    net = MemNet(peer, rng=7)
    # The vehicle forgets the transfer after the first item: only a new MISSION_REQUEST_LIST revives it.
    original = peer.on_message
    served = {"n": 0}

    def forgetful(msg: codec.Message, now: float) -> list[codec.Message]:
        if msg.get_type() == "MISSION_REQUEST_INT":
            served["n"] += 1
            if served["n"] == 2 and dl.restarts == 0:
                peer.next_out = None
        return original(msg, now)

    peer.on_message = forgetful  # type: ignore[method-assign]
    assert missions_match(net.run(dl), mission(5))
    assert dl.restarts == 1


def test_upload_starts_over_when_the_vehicle_stops_requesting() -> None:
    peer = VehiclePeer()
    up = Upload(GCS.mav, mission(4), target_system=1, timeouts=Timeouts(step_s=0.2, retries=1))
    out = up.start(0.0)
    assert kinds(out) == [("MISSION_COUNT", 4)]
    up.on_message(req(0), 0.01)
    assert up.on_timeout(0.25) == []            # mid-transfer: the vehicle drives, nothing to resend
    assert kinds(up.on_timeout(0.5)) == [("MISSION_COUNT", 4)]  # it gave up: start over
    assert up.restarts == 1
    net = MemNet(peer, rng=8)
    assert net.run(Upload(GCS.mav, mission(4), target_system=1)) == 4


def test_pipelined_download_keeps_its_window_with_a_vehicle_that_answers_any_order() -> None:
    peer = VehiclePeer()
    peer.lists[0] = mission(300)
    dl = Download(GCS.mav, target_system=1, timeouts=Timeouts(window=32))
    got = MemNet(peer, faults=Faults(loss=0.1, reorder=0.2), rng=31).run(dl)
    assert missions_match(got, mission(300))
    assert dl.max_window == 32


def test_download_falls_back_to_one_at_a_time_for_a_strictly_sequential_vehicle() -> None:
    peer = StrictSequentialPeer()
    peer.lists[0] = mission(200)
    dl = Download(GCS.mav, target_system=1, timeouts=Timeouts(window=32))
    got = MemNet(peer, faults=Faults(loss=0.1), rng=32).run(dl)
    assert missions_match(got, mission(200))
    assert dl.max_window == 1 and peer.ignored > 0


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 80), window=st.sampled_from([1, 4, 32]),
       loss=st.sampled_from([0.05, 0.2]), strict=st.booleans())
def test_download_matches_on_both_kinds_of_vehicle(seed: int, n: int, window: int, loss: float, strict: bool) -> None:
    peer = StrictSequentialPeer() if strict else VehiclePeer()
    peer.lists[0] = mission(n)
    try:
        got = MemNet(peer, faults=Faults(loss=loss, duplicate=0.1), rng=seed).run(
            Download(GCS.mav, target_system=1, timeouts=Timeouts(step_s=0.5, item_s=0.1, window=window)))
    except MissionTimeoutError:
        return  # allowed on a lossy link; a wrong mission never is
    assert missions_match(got, mission(n))
