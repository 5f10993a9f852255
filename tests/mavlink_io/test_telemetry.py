"""Telemetry in, without sockets: positions to cells, reached items, battery, detections acknowledged and
deduplicated by (system id, seq)."""

from __future__ import annotations

from mavlink_io import codec
from mavlink_io.codec import Codec
from mavlink_io.link import LinkState
from mavlink_io.telemetry import TelemetryIn
from mission.events import BatteryStatus, DroneMoved, ItemReached, LinkStateChanged, Reading
from mission.grid import Grid, GridSpec

GRID = Grid(GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456))
GCS = Codec(250, 190)


def wire(msg: codec.Message, sender: Codec) -> codec.Message:
    (out,) = Codec.parse(sender.pack(msg))
    return out


def position(sender: Codec, row: int, col: int) -> codec.Message:
    lat, lon = (float(v) for v in GRID.cell_center(row, col))
    return wire(codec.position_to_wire(sender.mav, codec.Position(1.0, lat, lon, 412.0, 12.0)), sender)


def test_positions_become_cell_changes_only() -> None:
    tel, v = TelemetryIn(GCS.mav, grid=GRID), Codec(1, 1)
    assert tel.handle(position(v, 2, 3), 10.0)[0] == [DroneMoved(10.0, 1, 2, 3)]
    assert tel.handle(position(v, 2, 3), 10.1)[0] == []  # same cell
    assert tel.handle(position(v, 2, 4), 10.2)[0] == [DroneMoved(10.2, 1, 2, 4)]
    far = wire(codec.position_to_wire(v.mav, codec.Position(1.0, 10.0, 10.0, 0.0, 0.0)), v)
    assert tel.handle(far, 10.3)[0] == []  # off the grid
    assert tel.positions[1].lat_deg == 10.0


def test_every_copy_of_a_detection_is_its_reading_and_its_ack_leaving_de_duplication_to_the_store() -> None:
    tel = TelemetryIn(GCS.mav, grid=GRID)
    v1, v2 = Codec(1, 1), Codec(2, 1)
    det = codec.Detection(seq=5, time_s=3.0, lat_deg=0.0, lon_deg=0.0, alt_m=0.0, row=1, col=2, present=True,
                          confidence=0.9)
    events, replies = tel.handle(wire(codec.detection_to_wire(v1.mav, det, target_system=250), v1), 20.0)
    assert events == [Reading(20.0, 1, 2, True, source="mavlink", system_id=1, seq=5, confidence=0.9)]
    (ackmsg,) = replies
    assert (ackmsg.get_type(), ackmsg.seq, ackmsg.target_system, ackmsg.target_component) == (
        "MARS_DETECTION_ACK", 5, 1, 1)
    # a resend is the same reading again: whether it was kept is for the store to say (a copy seen here but not
    # stored must not turn its resend into an acknowledged "duplicate")
    again = tel.detection(wire(codec.detection_to_wire(v1.mav, det, target_system=250), v1), 20.5)
    assert again.reading is not None and again.reading.seq == 5 and again.unstorable is None
    assert again.ack.get_type() == "MARS_DETECTION_ACK" and again.ack.seq == 5
    other, _ = tel.handle(wire(codec.detection_to_wire(v2.mav, det, target_system=250), v2), 21.0)
    assert [e.system_id for e in other] == [2]  # same seq, another vehicle: a new reading


def test_detection_without_a_cell_is_placed_by_position_or_dropped() -> None:
    tel, v = TelemetryIn(GCS.mav, grid=GRID), Codec(1, 1)
    lat, lon = (float(x) for x in GRID.cell_center(4, 8))
    placed = codec.Detection(1, 0.0, lat, lon, 412.0, -1, -1, False, 0.5)
    events, _ = tel.handle(wire(codec.detection_to_wire(v.mav, placed), v), 1.0)
    assert [(e.row, e.col, e.present) for e in events] == [(4, 8, False)]
    lost = codec.Detection(2, 0.0, 0.0, 0.0, 0.0, -1, -1, True, 0.5)
    events, replies = tel.handle(wire(codec.detection_to_wire(v.mav, lost), v), 1.0)
    assert events == [] and len(replies) == 1
    unplaced = tel.detection(wire(codec.detection_to_wire(v.mav, lost), v), 1.0)
    assert unplaced.reading is None and unplaced.unstorable == "off_grid" and unplaced.ack.seq == 2


def test_reached_items_battery_and_link_state() -> None:
    tel, v = TelemetryIn(GCS.mav), Codec(3, 1)
    reached = wire(v.mav.mission_item_reached_encode(4), v)
    assert tel.handle(reached, 1.0)[0] == [ItemReached(1.0, 3, 4)]
    assert tel.handle(reached, 1.1)[0] == []
    status = wire(v.mav.sys_status_encode(0, 0, 0, 500, 12600, -1, 76, 0, 0, 0, 0, 0, 0), v)
    assert tel.handle(status, 2.0)[0] == [BatteryStatus(2.0, 3, 76.0, 12.6)]
    assert tel.handle(status, 3.0)[0] == []  # unchanged
    lower = wire(v.mav.sys_status_encode(0, 0, 0, 500, 12400, -1, 75, 0, 0, 0, 0, 0, 0), v)
    assert tel.handle(lower, 4.0)[0] == [BatteryStatus(4.0, 3, 75.0, 12.4)]
    assert TelemetryIn.link_event(3, LinkState.LOST, 5.0) == LinkStateChanged(5.0, 3, "lost")


# -- observe: one typed observation per message, for a consumer that keeps its own per-leg state ---------------
def test_observe_gives_every_reached_copy_and_the_mission_status_typed() -> None:
    from mavlink_io.enums import MavMissionState
    from mavlink_io.telemetry import ItemReachedIn, MissionStatusIn

    tel, v = TelemetryIn(GCS.mav), Codec(7, 1)
    reached = wire(v.mav.mission_item_reached_encode(3), v)
    assert tel.observe(reached, 1.0) == ItemReachedIn(1.0, 7, 3)
    assert tel.observe(reached, 1.5) == ItemReachedIn(1.5, 7, 3)  # a leg uploaded again reuses seqs: not dropped
    status = tel.observe(wire(v.mav.mission_current_encode(2, 5, int(MavMissionState.ACTIVE)), v), 2.0)
    assert status == MissionStatusIn(2.0, 7, 2, 5, MavMissionState.ACTIVE)
    assert isinstance(status, MissionStatusIn) and status.active and not status.complete
    done = tel.observe(wire(v.mav.mission_current_encode(4, 5, int(MavMissionState.COMPLETE)), v), 3.0)
    assert isinstance(done, MissionStatusIn) and done.complete and not done.active
    odd = tel.observe(wire(v.mav.mission_current_encode(4, 5, 200), v), 3.5)  # a state this dialect lacks
    assert isinstance(odd, MissionStatusIn) and odd.state is MavMissionState.UNKNOWN
    # handle() keeps its own view: repeats dropped, the progress kept
    assert tel.handle(reached, 4.0)[0] == [ItemReached(4.0, 7, 3)] and tel.handle(reached, 4.1)[0] == []
    tel.handle(wire(v.mav.mission_current_encode(4, 5, int(MavMissionState.COMPLETE)), v), 4.2)
    assert tel.progress[7].complete


def test_a_boot_time_that_runs_backwards_is_a_reboot_and_reordered_datagrams_are_not() -> None:
    from mavlink_io.telemetry import RebootIn

    tel, v = TelemetryIn(GCS.mav), Codec(3, 1)

    def attitude(boot_ms: int) -> codec.Message:
        return wire(v.mav.attitude_encode(boot_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), v)

    assert tel.observe(attitude(60_000), 1.0) is None  # the first boot time: nothing to compare with
    assert tel.observe(attitude(59_000), 1.1) is None  # an older datagram arriving late
    assert tel.observe(attitude(61_000), 1.2) is None
    assert tel.observe(attitude(1_500), 1.3) == RebootIn(1.3, 3, 1_500, 61_000)
    assert tel.observe(wire(v.mav.system_time_encode(0, 1_600), v), 1.4) is None  # counting up again
    assert tel.observe(wire(v.mav.system_time_encode(0, 100), v), 1.5) is None  # within the margin: not a reboot
    other = Codec(4, 1)
    assert tel.observe(wire(other.mav.attitude_encode(10, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), other), 1.6) is None


def test_a_vehicle_can_fly_on_its_own_grid() -> None:
    from mavlink_io.telemetry import DetectionIn

    other = Grid(GridSpec(rows=3, cols=3, cell_size_m=4.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456))
    tel, v1, v2 = TelemetryIn(GCS.mav, grid=GRID), Codec(1, 1), Codec(2, 1)
    tel.grids[2] = other
    det = codec.Detection(seq=1, time_s=0.0, lat_deg=0.0, lon_deg=0.0, alt_m=0.0, row=4, col=8, present=True,
                          confidence=0.9)
    on_main = tel.observe(wire(codec.detection_to_wire(v1.mav, det), v1), 1.0)
    on_other = tel.observe(wire(codec.detection_to_wire(v2.mav, det), v2), 1.0)
    assert isinstance(on_main, DetectionIn) and on_main.reading is not None and on_main.system_id == 1
    assert isinstance(on_other, DetectionIn) and on_other.reading is None and on_other.unstorable == "off_grid"
    assert on_other.system_id == 2
    assert tel.observe(position(v2, 1, 1), 2.0) == DroneMoved(2.0, 2, 1, 1)
    assert tel.cell_of(2) == (1, 1) and tel.cell_of(1) is None
