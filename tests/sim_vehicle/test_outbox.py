"""The detection outbox keeps every reading until it is acknowledged, however long the link is out."""

from __future__ import annotations

from sim_vehicle.sensor import DetectionOutbox, SensorReading


def _reading(seq: int) -> SensorReading:
    return SensorReading(seq=seq, t_s=0.0, lat_deg=47.0, lon_deg=8.0, alt_m=500.0, row=0, col=seq % 9,
                         present=False, confidence=0.9)


def test_a_long_outage_delays_readings_but_loses_none() -> None:
    box = DetectionOutbox(resend_s=0.5, max_interval_s=4.0)
    for seq in range(10):
        box.add(_reading(seq), now_s=0.0)
    sends: dict[int, int] = {}
    t = 0.0
    while t < 600.0:  # ten minutes of outage, nothing acknowledged
        for r in box.due(t):
            sends[r.seq] = sends.get(r.seq, 0) + 1
        t += 0.1
    assert len(box) == 10 and box.dropped == 0
    # backing off: 0.5, 1, 2, then every 4 s -> about 150 sends in 600 s, not 1200
    assert 140 <= sends[0] <= 160
    for seq in range(10):
        assert box.ack(seq)
    assert len(box) == 0 and not box.ack(3)  # a duplicate ACK is harmless
    assert box.due(t + 10) == []


def test_capacity_bounds_memory_and_counts_what_it_drops() -> None:
    box = DetectionOutbox(capacity=5)
    for seq in range(8):
        box.add(_reading(seq), now_s=0.0)
    assert len(box) == 5 and box.dropped == 3
    assert sorted(r.seq for r in box.due(0.0)) == [3, 4, 5, 6, 7]


def test_an_explicit_send_limit_still_gives_up() -> None:
    box = DetectionOutbox(resend_s=1.0, max_sends=2)
    box.add(_reading(0), now_s=0.0)
    assert [r.seq for r in box.due(0.0)] == [0]
    assert [r.seq for r in box.due(1.0)] == [0]
    assert box.due(10.0) == [] and box.dropped == 1


def test_no_resend_comes_sooner_than_the_floor() -> None:
    box = DetectionOutbox(resend_s=0.5, min_interval_s=25.0)  # the fleet's floor at 100x: 0.25 s of wall time
    box.add(_reading(0), now_s=0.0)
    assert [r.seq for r in box.due(0.0)] == [0]  # the first send is at once
    assert box.due(4.0) == [] and box.due(24.9) == []  # without the floor: resent at 0.5, 1.5 and 3.5
    assert [r.seq for r in box.due(25.0)] == [0]
    assert box.due(49.9) == [] and [r.seq for r in box.due(50.0)] == [0]
    assert box.ack(0) and box.due(100.0) == []


def test_a_fleet_floors_the_resends_at_a_fixed_wall_time() -> None:
    from sim_vehicle import SimFleet
    from sim_vehicle.clock import DETECTION_RESEND_WALL_S

    fleet = SimFleet(n=2, speedup=40.0, seed=1)
    assert all(v.detections.min_interval_s == DETECTION_RESEND_WALL_S * 40.0 for v in fleet.vehicles.values())
