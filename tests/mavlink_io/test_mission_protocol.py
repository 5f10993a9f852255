"""The mission-protocol machines without sockets: scripted exchanges for each hard case, and whole transfers
over a seeded lossy in-memory network."""

from __future__ import annotations

import logging

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavlink_io import codec
from mavlink_io.codec import Codec
from mavlink_io.errors import MissionRejectedError, MissionResult, MissionTimeoutError
from mavlink_io.items import Cmd, MissionItem, MissionType, missions_match
from mavlink_io.mission_download import Download
from mavlink_io.mission_protocol import Clear, Timeouts, TransferPhase, Upload
from tests.mavlink_io.memnet import Faults, MemNet, StrictSequentialPeer, VehiclePeer

GCS = Codec(250, 190)
V = Codec(1, 1)


def mission(n: int, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
    cmd = {0: Cmd.NAV_WAYPOINT, 1: Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, 2: Cmd.NAV_RALLY_POINT}[
        mission_type
    ]
    return [
        MissionItem(
            seq=i,
            command=cmd,
            current=i == 0,
            param1=4.0 if mission_type == 1 else 0.0,
            lat_deg=47.397742 + 1e-5 * i,
            lon_deg=8.545594 - 2e-5 * i,
            alt_m=12.0 + 0.1 * i,
            mission_type=mission_type,
        )
        for i in range(n)
    ]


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
    assert kinds(up.on_message(req(2), 0.3)) == [
        ("MISSION_ITEM_INT", 2)
    ]  # out of order: answer what is asked
    assert up.on_message(req(7), 0.3) == []  # outside the mission: ignored
    assert up.on_message(ack(MissionResult.INVALID_SEQUENCE), 0.35) == []  # stray: not fatal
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
    assert kinds(dl.on_message(wire(V.mav.mission_count_encode(250, 190, 3, 0)), 0.1)) == [
        ("MISSION_REQUEST_INT", 0)
    ]
    assert dl.on_message(wire(V.mav.mission_count_encode(250, 190, 3, 0)), 0.1) == []  # duplicate count
    item0 = wire(codec.item_to_int(V.mav, items[0], target_system=250, target_component=190))
    assert kinds(dl.on_message(item0, 0.2)) == [("MISSION_REQUEST_INT", 1)]
    assert dl.on_message(item0, 0.2) == []  # duplicate item
    legacy1 = wire(codec.item_to_legacy(V.mav, items[1], target_system=250, target_component=190))
    assert kinds(dl.on_message(legacy1, 0.3)) == [("MISSION_REQUEST_INT", 2)]
    assert kinds(dl.on_timeout(0.3 + 0.25)) == [("MISSION_REQUEST_INT", 2)]  # item 2 lost: ask again
    out = dl.on_message(
        wire(codec.item_to_int(V.mav, items[2], target_system=250, target_component=190)), 0.6
    )
    assert [(m.get_type(), m.type) for m in out] == [("MISSION_ACK", 0)]
    assert dl.done and len(dl.result) == 3
    assert dl.result[0].close_to(items[0]) and dl.result[2].close_to(items[2])
    assert dl.result[1].close_to(items[1], pos_tol_deg=1e-5)  # legacy float32 degrees


def test_download_times_out_waiting_for_the_count() -> None:
    dl = Download(
        GCS.mav, target_system=1, mission_type=MissionType.RALLY, timeouts=Timeouts(step_s=0.5, retries=1)
    )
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
            Upload(GCS.mav, mission(3), target_system=1)
        )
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
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 60),
    window=st.integers(1, 8),
    loss=st.sampled_from([0.0, 0.1, 0.3]),
    dup=st.sampled_from([0.0, 0.2]),
    reorder=st.sampled_from([0.0, 0.3]),
)
def test_lossy_network_upload_then_download_matches(
    seed: int, n: int, window: int, loss: float, dup: float, reorder: float
) -> None:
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
    assert up.on_timeout(0.25) == []  # mid-transfer: the vehicle drives, nothing to resend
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
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 80),
    window=st.sampled_from([1, 4, 32]),
    loss=st.sampled_from([0.05, 0.2]),
    strict=st.booleans(),
)
def test_download_matches_on_both_kinds_of_vehicle(
    seed: int, n: int, window: int, loss: float, strict: bool
) -> None:
    peer = StrictSequentialPeer() if strict else VehiclePeer()
    peer.lists[0] = mission(n)
    try:
        got = MemNet(peer, faults=Faults(loss=loss, duplicate=0.1), rng=seed).run(
            Download(GCS.mav, target_system=1, timeouts=Timeouts(step_s=0.5, item_s=0.1, window=window))
        )
    except MissionTimeoutError:
        return  # allowed on a lossy link; a wrong mission never is
    assert missions_match(got, mission(n))


# -- kill tests (docs/hardening.md, session 4): the timeout's stage and item, the restarts' budget, the log's words
def test_a_request_one_past_the_last_item_is_ignored_and_logged(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG, logger="mavlink_io.mission_protocol")
    up = Upload(GCS.mav, mission(3), target_system=1)
    up.start(0.0)
    assert up.on_message(req(3), 0.1) == [] and up.on_message(req(-1 & 0xFFFF), 0.1) == []
    assert caplog.messages == [
        "upload: ignoring request for seq 3 of 3",
        "upload: ignoring request for seq 65535 of 3",
    ]
    caplog.clear()
    assert up.on_message(ack(MissionResult.INVALID_SEQUENCE), 0.2) == [] and not up.done
    assert caplog.messages == ["upload: ignoring MISSION_ACK(INVALID_SEQUENCE)"]


def test_a_stale_request_is_answered_and_keeps_the_transfer_waiting_a_full_step() -> None:
    up = Upload(GCS.mav, mission(3), target_system=1, timeouts=Timeouts(step_s=1.0, retries=1))
    up.start(0.0)
    up.on_message(req(0), 0.25)
    up.on_message(req(1), 0.5)
    assert kinds(up.on_message(req(0), 0.75)) == [("MISSION_ITEM_INT", 0)]
    assert up.deadline == 1.75 and up.last_seq == 1 and up.phase is TransferPhase.AWAIT_REQUEST


def test_after_the_last_item_the_upload_waits_for_the_ack_and_times_out_naming_it() -> None:
    up = Upload(
        GCS.mav,
        mission(2),
        target_system=1,
        mission_type=MissionType.MISSION,
        timeouts=Timeouts(step_s=1.0, retries=1),
        restarts=2,
    )
    up.start(0.0)
    up.on_message(req(0), 0.25)
    up.on_message(req(1), 0.5)
    assert up.phase is TransferPhase.AWAIT_ACK
    assert kinds(up.on_timeout(1.5)) == [("MISSION_ITEM_INT", 1)]  # the last item again, not a restart
    with pytest.raises(MissionTimeoutError) as info:
        up.on_timeout(2.5)
    assert (info.value.stage, info.value.seq, info.value.attempts, info.value.operation) == (
        "MISSION_ACK",
        1,
        2,
        "upload",
    )
    assert str(info.value) == "upload timed out waiting for MISSION_ACK (item 1) after 2 attempts"
    assert up.restarts == 0


def test_a_vehicle_that_stops_requesting_makes_the_upload_start_over_up_to_its_restarts(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger="mavlink_io.mission_protocol")
    up = Upload(GCS.mav, mission(4), target_system=1, timeouts=Timeouts(step_s=0.25, retries=1), restarts=2)
    up.start(0.0)
    t = 0.0
    for restart in (1, 2):
        up.on_message(req(0), t)
        up.on_message(req(1), t)
        assert up.on_timeout(t + 0.25) == []  # mid-transfer: nothing to resend
        assert kinds(up.on_timeout(t + 0.5)) == [("MISSION_COUNT", 4)]  # exactly at the deadline: start over
        assert (up.restarts, up.restarts_left, up.last_seq, up.sent) == (restart, 2 - restart, None, set())
        t += 0.5
    up.on_message(req(0), t)
    up.on_message(req(1), t)
    up.on_timeout(t + 0.25)
    with pytest.raises(MissionTimeoutError) as info:  # the restarts are used up
        up.on_timeout(t + 0.5)
    assert (info.value.stage, info.value.seq, info.value.attempts) == ("MISSION_REQUEST", 2, 2)
    assert str(info.value) == "upload timed out waiting for MISSION_REQUEST (item 2) after 2 attempts"
    assert up.restarts == 2 and up.restarts_left == 0
    assert caplog.messages == ["upload: vehicle stopped requesting after item 1; starting over"] * 2


def test_an_upload_without_restarts_times_out_on_the_next_request() -> None:
    up = Upload(GCS.mav, mission(3), target_system=1, timeouts=Timeouts(step_s=1.0, retries=0), restarts=0)
    up.start(0.0)
    up.on_message(req(0), 0.0)
    with pytest.raises(MissionTimeoutError) as info:
        up.on_timeout(1.0)
    assert (info.value.stage, info.value.seq) == ("MISSION_REQUEST", 1)


def test_a_rejection_names_the_operation_the_mission_type_and_the_item() -> None:
    up = Upload(GCS.mav, mission(3, MissionType.RALLY), target_system=1, mission_type=MissionType.RALLY)
    up.start(0.0)
    up.on_message(req(0, MissionType.RALLY), 0.1)
    up.on_message(req(1, MissionType.RALLY), 0.2)
    with pytest.raises(MissionRejectedError) as info:
        up.on_message(ack(MissionResult.INVALID_PARAM3, MissionType.RALLY), 0.3)
    err = info.value
    assert (err.operation, err.mission_type, err.seq) == ("upload", MissionType.RALLY, 1)
    assert str(err) == "upload rejected by the vehicle at item 1: MAV_MISSION_INVALID_PARAM3"


def test_clear_waits_for_its_own_ack_only() -> None:
    c = Clear(GCS.mav, target_system=1, mission_type=MissionType.FENCE)
    c.start(0.0)
    assert c.phase is TransferPhase.AWAIT_ACK
    with pytest.raises(RuntimeError, match="^clear: expected phase idle, got await_ack$"):
        c.start(0.1)
    other = Codec(2, 1)
    assert c.on_message(wire(other.mav.mission_ack_encode(250, 190, 0, MissionType.FENCE), other), 0.1) == []
    assert c.on_message(ack(0, MissionType.MISSION), 0.1) == []  # another type's ack
    assert c.on_message(req(0, MissionType.FENCE), 0.1) == []  # not an ack
    assert c.on_message(ack(MissionResult.INVALID_SEQUENCE, MissionType.FENCE), 0.1) == []
    assert not c.done
    c.on_message(ack(0, MissionType.FENCE), 0.2)
    assert c.done and c.result is None and c.deadline is None
    assert c.on_message(ack(MissionResult.DENIED, MissionType.FENCE), 0.3) == []  # done: nothing more


def test_clear_times_out_waiting_for_the_ack_and_a_rejection_names_it() -> None:
    c = Clear(GCS.mav, target_system=1, timeouts=Timeouts(step_s=1.0, retries=1))
    c.start(0.0)
    assert kinds(c.on_timeout(1.0)) == [("MISSION_CLEAR_ALL", -1)]
    with pytest.raises(MissionTimeoutError) as info:
        c.on_timeout(2.0)
    assert str(info.value) == "clear timed out waiting for MISSION_ACK after 2 attempts"
    c2 = Clear(GCS.mav, target_system=1, mission_type=MissionType.FENCE)
    c2.start(0.0)
    with pytest.raises(MissionRejectedError) as rej:
        c2.on_message(ack(MissionResult.DENIED, MissionType.FENCE), 0.1)
    assert (rej.value.operation, rej.value.mission_type, rej.value.seq) == ("clear", MissionType.FENCE, None)
    assert str(rej.value) == "clear rejected by the vehicle: MAV_MISSION_DENIED"


def test_an_upload_is_addressed_to_component_1_unless_told() -> None:
    (count,) = Upload(GCS.mav, mission(1), target_system=1).start(0.0)
    assert (count.target_system, count.target_component) == (1, 1)
    up = Upload(GCS.mav, mission(1), target_system=3, target_component=7)
    (count,) = up.start(0.0)
    assert (count.target_system, count.target_component) == (3, 7)
    (item,) = up.on_message(
        wire(Codec(3, 7).mav.mission_request_int_encode(250, 190, 0, 0), Codec(3, 7)), 0.1
    )
    assert (item.target_system, item.target_component) == (3, 7)


def test_an_upload_numbers_its_items_in_order() -> None:
    items = [it.with_seq(9 - it.seq) for it in mission(3)]  # numbered 9, 8, 7
    up = Upload(GCS.mav, items, target_system=1)
    assert [it.seq for it in up.items] == [0, 1, 2]
    assert [(it.lat_deg, it.lon_deg) for it in up.items] == [(it.lat_deg, it.lon_deg) for it in items]
    assert up.items[1] == mission(3)[1]


def test_an_upload_refuses_what_it_cannot_send_in_words() -> None:
    with pytest.raises(ValueError) as err:
        Upload(GCS.mav, [], target_system=1, mission_type=MissionType.ALL)
    assert str(err.value) == "upload needs one mission type (mission, fence or rally), not ALL"
    with pytest.raises(ValueError) as err:
        Upload(GCS.mav, mission(2, MissionType.FENCE), target_system=1)
    assert str(err.value) == "item 0 has mission_type 1, upload is 0"
    one = mission(1)[0]
    assert (
        len(Upload(GCS.mav, [one] * 65535, target_system=1).items) == 65535
    )  # MISSION_COUNT's uint16 maximum
    with pytest.raises(ValueError) as err:
        Upload(GCS.mav, [one] * 65536, target_system=1)
    assert str(err.value) == "a MAVLink mission holds at most 65535 items, got 65536"


def test_by_default_an_upload_starts_over_twice() -> None:
    up = Upload(GCS.mav, mission(2), target_system=1, timeouts=Timeouts(step_s=1.0, retries=0))
    up.start(0.0)
    t = 0.0
    for _ in range(2):
        up.on_message(req(0), t)
        assert kinds(up.on_timeout(t + 1.0)) == [("MISSION_COUNT", 2)]
        t += 1.0
    up.on_message(req(0), t)
    with pytest.raises(MissionTimeoutError):
        up.on_timeout(t + 1.0)
    assert up.restarts == 2


def test_an_empty_upload_waits_for_the_ack_of_its_count() -> None:
    up = Upload(GCS.mav, [], target_system=1, timeouts=Timeouts(step_s=1.0, retries=0))
    assert kinds(up.start(0.0)) == [("MISSION_COUNT", 0)] and up.phase is TransferPhase.AWAIT_ACK
    with pytest.raises(MissionTimeoutError) as info:
        up.on_timeout(1.0)
    assert (info.value.stage, info.value.seq) == ("MISSION_ACK", None)


def test_the_vehicle_asking_again_for_the_current_item_is_progress() -> None:
    up = Upload(GCS.mav, mission(3), target_system=1, timeouts=Timeouts(step_s=1.0, retries=1))
    up.start(0.0)
    up.on_message(req(0), 0.0)
    assert up.on_timeout(1.0) == [] and up.attempts == 2
    assert kinds(up.on_message(req(0), 1.5)) == [
        ("MISSION_ITEM_INT", 0)
    ]  # asked again: alive, the count resets
    assert up.attempts == 1 and up.deadline == 2.5
    assert up.on_timeout(2.5) == [] and up.restarts == 0


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"step_s": 0.0}, "timeouts must be positive, got step_s=0.0, item_s=0.25"),
        ({"item_s": 0.0}, "timeouts must be positive, got step_s=1.5, item_s=0.0"),
        ({"step_s": -1.0, "item_s": -1.0}, "timeouts must be positive, got step_s=-1.0, item_s=-1.0"),
        ({"retries": -1}, "retries must be >= 0, got -1, 10"),
        ({"item_retries": -1}, "retries must be >= 0, got 5, -1"),
        ({"window": 0}, "window must be >= 1, got 0"),
    ],
)
def test_timeouts_refuse_what_would_never_wait_or_never_ask(kw: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError) as err:
        Timeouts(**kw)  # type: ignore[arg-type]
    assert str(err.value) == message


def test_timeouts_allow_no_retries_and_a_window_of_one() -> None:
    t = Timeouts(step_s=1e-9, item_s=1e-9, retries=0, item_retries=0, window=1)
    assert (t.retries, t.item_retries, t.window) == (0, 0, 1)


def test_a_fresh_transfer_has_sent_nothing_and_waits_for_nothing() -> None:
    c = Clear(GCS.mav, target_system=1)
    assert (c.attempts, c.resends, c.deadline, c.result, c.done) == (0, 0, None, None, False)
    assert c.on_timeout(100.0) == []  # not started: no deadline
    (msg,) = c.start(0.0)
    assert (msg.target_system, msg.target_component, c.attempts, c.deadline) == (1, 1, 1, 1.5)


def test_resends_count_each_message_sent_again() -> None:
    c = Clear(GCS.mav, target_system=1, timeouts=Timeouts(step_s=1.0, retries=3))
    c.start(0.0)
    c.on_timeout(1.0)
    c.on_timeout(2.0)
    assert (c.resends, c.attempts, c.deadline) == (2, 3, 3.0)
    c.on_message(ack(0), 2.5)
    assert c.done and c.deadline is None and c.on_timeout(10.0) == [] and c.resends == 2


def test_a_timeout_names_the_operation_and_the_mission_type() -> None:
    dl = Download(
        GCS.mav, target_system=1, mission_type=MissionType.FENCE, timeouts=Timeouts(step_s=1.0, retries=0)
    )
    dl.start(0.0)
    with pytest.raises(MissionTimeoutError) as info:
        dl.on_timeout(1.0)
    assert (info.value.operation, info.value.mission_type, info.value.seq) == (
        "download",
        MissionType.FENCE,
        None,
    )
    up = Upload(
        GCS.mav,
        mission(2, MissionType.RALLY),
        target_system=1,
        mission_type=MissionType.RALLY,
        timeouts=Timeouts(step_s=1.0, retries=0),
        restarts=0,
    )
    up.start(0.0)
    up.on_message(req(0, MissionType.RALLY), 0.0)
    with pytest.raises(MissionTimeoutError) as info:
        up.on_timeout(1.0)
    assert (info.value.operation, info.value.mission_type, info.value.seq) == ("upload", MissionType.RALLY, 1)


def test_the_download_acknowledges_to_the_vehicle_with_its_mission_type() -> None:
    dl = Download(GCS.mav, target_system=1, target_component=4, mission_type=MissionType.RALLY)
    dl.start(0.0)
    v = Codec(1, 4)
    (out,) = dl.on_message(wire(v.mav.mission_count_encode(250, 190, 0, MissionType.RALLY), v), 0.1)
    assert out.get_type() == "MISSION_ACK"
    assert (out.target_system, out.target_component, out.type, out.mission_type) == (
        1,
        4,
        0,
        MissionType.RALLY,
    )
    assert dl.done and dl.result == []


def test_a_mavlink_1_frame_without_a_mission_type_counts_as_the_mission() -> None:
    class V1Request:  # what pymavlink gives for a MAVLink 1 MISSION_REQUEST_INT: no mission_type field
        seq = 0

        def get_srcSystem(self) -> int:
            return 1

        def get_type(self) -> str:
            return "MISSION_REQUEST_INT"

    up = Upload(GCS.mav, mission(2), target_system=1)
    up.start(0.0)
    assert kinds(up.on_message(V1Request(), 0.1)) == [("MISSION_ITEM_INT", 0)]  # type: ignore[arg-type]
    fence = Upload(GCS.mav, mission(2, MissionType.FENCE), target_system=1, mission_type=MissionType.FENCE)
    fence.start(0.0)
    assert fence.on_message(V1Request(), 0.1) == []  # type: ignore[arg-type]
