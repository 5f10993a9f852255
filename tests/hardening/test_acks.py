"""The acknowledgement rule, made exact: a vehicle's detection is acknowledged only once its reading is durable in
the store (or was already), or at once when it can never be stored. A raw MAVLink "vehicle" on a loopback UDP
socket talks to the service's vehicle adapter; what it was acknowledged is compared with what the store holds.

The first test is the case behind the crash test's intermittent failure (seed 12: readings (1, 21), (1, 22),
(1, 23) acknowledged, never stored): the person's last action ends the game while the drone's last leg is still
reading; before the fix the adapter acknowledged those readings and dropped them ("mission ended").
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from api.service import MissionService
from api.vehicles import VehicleAdapter
from mavlink_io import codec
from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mission import STUDY_GRID, EventStore, MissionConfig, Reading, StoreError
from tests.hardening.loop import LoopThread

pytestmark = pytest.mark.integration
VEHICLE = Codec(1, 1)
MID = "acks"


class RawVehicle:
    """System 1 on a plain UDP socket: heartbeats, detections, and the ACKs that come back."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.address = address
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.acked: list[int] = []
        self.sent = 0  # detections sent (the only messages after the first heartbeat that the adapter observes)

    def heartbeat(self) -> None:
        m = VEHICLE.mav
        self.sock.sendto(VEHICLE.pack(m.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0,
                                                         0, mavlink.MAV_STATE_ACTIVE)), self.address)

    def detect(self, seq: int, row: int, col: int, *, present: bool = False) -> None:
        det = codec.Detection(seq=seq, time_s=float(seq), lat_deg=0.0, lon_deg=0.0, alt_m=10.0, row=row, col=col,
                              present=present, confidence=0.99)
        self.sock.sendto(VEHICLE.pack(codec.detection_to_wire(VEHICLE.mav, det, target_system=250)), self.address)
        self.sent += 1

    def collect_acks(self, *, block_s: float, count: int = 1) -> list[int]:
        """The ACKs received, waiting up to ``block_s`` until ``count`` have come (0: only what has arrived)."""
        got: list[int] = []
        deadline = time.monotonic() + block_s
        while True:
            remaining = deadline - time.monotonic()
            if block_s > 0 and len(got) < count and remaining > 0:
                self.sock.settimeout(remaining)
            else:
                self.sock.setblocking(False)
            try:
                data = self.sock.recv(4096)
            except (BlockingIOError, TimeoutError):
                break
            got += [m.seq for m in Codec.parse(data) if m.get_type() == "MARS_DETECTION_ACK"]
        self.acked += got
        return got

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def rig(loop: LoopThread, tmp_path: Path) -> Iterator[tuple[MissionService, VehicleAdapter, RawVehicle, EventStore]]:
    store = EventStore(tmp_path / "acks.db")
    service = MissionService(store, drone_source="vehicles")
    adapter = VehicleAdapter(service, ["udpin://127.0.0.1:0"], leg_timeout_s=5.0, takeoff_timeout_s=2.0,
                             command_timeout_s=0.2)

    async def setup() -> tuple[str, int]:
        await service.start()
        await adapter.start()
        await service.create(MissionConfig(mission_id=MID, grid=STUDY_GRID, pacing="live", expected_targets=1.0,
                                           person_start=(3, 0)))
        host, port = adapter.links[0].local_address[:2]
        return host, port

    vehicle = RawVehicle(loop.run(setup()))
    try:
        vehicle.heartbeat()
        loop.run(adapter.links[0].wait_vehicle(1, timeout_s=5.0))
        _joined(loop, adapter)
        yield service, adapter, vehicle, store
    finally:
        vehicle.close()
        loop.run(adapter.close())
        store.close()


def _joined(loop: LoopThread, adapter: VehicleAdapter, *, bound: bool = True) -> None:
    """Until the adapter has taken the vehicle on (a detection the link hears before that is not handed to it,
    and a real vehicle would resend it), and bound it to the running mission (``bound``)."""
    async def wait() -> None:
        for _ in range(500):
            d = adapter.drones.get(1)
            if d is not None and (d.mission is not None or not bound):
                return
            await asyncio.sleep(0.01)
        raise AssertionError("the adapter did not take the vehicle on")
    loop.run(wait())


def _drained(loop: LoopThread, adapter: VehicleAdapter, vehicle: RawVehicle) -> None:
    """Until the adapter has received and handled every detection ``vehicle`` sent it (what a test then finds
    acknowledged or stored, or not, is the adapter's doing, not a datagram still on its way)."""
    async def wait() -> None:
        for _ in range(1000):
            d = adapter.drones.get(1)
            if d is not None and d.processed >= vehicle.sent and adapter._queue.empty():
                return
            await asyncio.sleep(0.01)
        raise AssertionError(f"the adapter did not handle the {vehicle.sent} detections sent to it")
    loop.run(wait())


def _stored(store: EventStore) -> list[int]:
    return [e.seq for _, e in store.events(MID) if isinstance(e, Reading) and e.seq is not None]


def test_readings_of_the_last_leg_after_the_game_ended_are_stored_before_they_are_acknowledged(
        loop: LoopThread, rig: tuple[MissionService, VehicleAdapter, RawVehicle, EventStore]) -> None:
    service, adapter, vehicle, store = rig
    runtime = service.get(MID)
    loop.run(runtime.person_action("act", outcome="target"))  # the one target: the game is over
    assert runtime.state.ended
    for seq, col in ((21, 1), (22, 2), (23, 3)):  # the drone's last leg goes on reading, as in seed 12
        vehicle.detect(seq, 4, col)
    _drained(loop, adapter, vehicle)
    acked = vehicle.collect_acks(block_s=5.0, count=3)
    assert acked, "the readings were never acknowledged"
    stored = _stored(store)
    assert set(acked) <= set(stored), f"acknowledged detections lost: {sorted(set(acked) - set(stored))}"
    assert sorted(stored) == [21, 22, 23] and runtime.state.late_readings == 3
    assert runtime.state.readings == 3


def test_a_reading_refused_for_a_passing_reason_is_not_acknowledged_and_its_resend_is_stored(
        loop: LoopThread, rig: tuple[MissionService, VehicleAdapter, RawVehicle, EventStore],
        monkeypatch: pytest.MonkeyPatch) -> None:
    _, adapter, vehicle, store = rig
    real = store.append_many
    failures = iter([True])

    def failing_once(mission_id: str, events: object) -> list[int]:
        if next(failures, False):
            raise StoreError("disk I/O error (injected)")
        return real(mission_id, events)  # type: ignore[arg-type]

    monkeypatch.setattr(store, "append_many", failing_once)
    vehicle.detect(5, 2, 2, present=True)
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=0) == [], "acknowledged although the store failed"
    assert _stored(store) == []
    vehicle.detect(5, 2, 2, present=True)  # the vehicle resends: before the fix, a "duplicate" of a lost copy
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=5.0) == [5]
    assert _stored(store) == [5]
    vehicle.detect(5, 2, 2, present=True)  # our ack was lost: acknowledged again, stored once
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=5.0) == [5]
    assert _stored(store) == [5] and adapter.stats["duplicates"] == 1


def test_a_mission_another_server_took_over_is_left_to_it_and_picked_up_again_when_taken_back(
        loop: LoopThread, rig: tuple[MissionService, VehicleAdapter, RawVehicle, EventStore]) -> None:
    """Several servers on one store (docs/scale.md): a mission another server took over is that server's to fly
    and to store readings in; this one neither stores nor acknowledges them, until it takes the mission back."""
    service, adapter, vehicle, store = rig
    runtime = service.get(MID)
    vehicle.detect(3, 1, 1)
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=5.0) == [3]

    async def taken_over() -> None:  # what api.followers does when the heartbeat finds the lease gone
        async with runtime.lock:
            service.stop_serving(runtime, "team-b")

    loop.run(taken_over())
    assert runtime.mission_view()["written_by"] == "team-b"
    assert MID not in adapter.missions and all(d.mission is None for d in adapter.drones.values())
    vehicle.detect(4, 1, 2)
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=0) == []  # team-b stores and acknowledges it (before: "listed", unbound)
    assert _stored(store) == [3]
    loop.run(service.serve_here(runtime))  # taken back here (POST .../takeover)
    assert runtime.mission_view()["written_by"] is None
    assert [d.mission.mission_id if d.mission else None for d in adapter.drones.values()] == [MID]
    vehicle.detect(4, 1, 2)  # the vehicle resends what nobody acknowledged
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=5.0) == [4]
    assert _stored(store) == [3, 4]


@contextlib.contextmanager
def _restarted(loop: LoopThread, service: MissionService) -> Iterator[tuple[VehicleAdapter, RawVehicle]]:
    """A new vehicle adapter on the same service (the restart's), with the raw vehicle heard on its link."""
    second = VehicleAdapter(service, ["udpin://127.0.0.1:0"], leg_timeout_s=5.0, command_timeout_s=0.2)
    loop.run(second.start())
    try:
        again = RawVehicle(second.links[0].local_address[:2])
        try:
            again.heartbeat()
            loop.run(second.links[0].wait_vehicle(1, timeout_s=5.0))
            _joined(loop, second, bound=False)  # the mission may have ended
            yield second, again
        finally:
            again.close()
    finally:
        loop.run(second.close())


def test_de_duplication_is_seeded_from_the_store_after_a_restart(
        loop: LoopThread, rig: tuple[MissionService, VehicleAdapter, RawVehicle, EventStore]) -> None:
    service, adapter, vehicle, store = rig
    vehicle.detect(7, 1, 1)
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=5.0) == [7]
    loop.run(adapter.close())
    with _restarted(loop, service) as (second, again):
        again.detect(7, 1, 1)  # the ack before the restart was lost: the resend is only acknowledged
        again.detect(8, 1, 2)
        _drained(loop, second, again)
        assert sorted(again.collect_acks(block_s=5.0, count=2)) == [7, 8]
        assert _stored(store) == [7, 8]


def test_a_detection_that_can_never_be_stored_is_acknowledged_counted_and_shown(
        loop: LoopThread, rig: tuple[MissionService, VehicleAdapter, RawVehicle, EventStore]) -> None:
    _, adapter, vehicle, store = rig
    vehicle.detect(9, -1, -1)  # no cell and a position off the grid: nothing can place it
    _drained(loop, adapter, vehicle)
    assert vehicle.collect_acks(block_s=5.0) == [9]
    assert _stored(store) == [] and adapter.unstorable == {"off_grid": 1}


def test_a_reading_resent_after_a_restart_that_followed_the_end_is_stored_in_its_mission(
        loop: LoopThread, rig: tuple[MissionService, VehicleAdapter, RawVehicle, EventStore]) -> None:
    """Crash-test seed 27's case: the game ended, the service was killed before it heard the drone's last reading,
    and the vehicle resends it to the restarted service, where no running mission lists the drone any more."""
    service, adapter, _, store = rig
    loop.run(service.get(MID).person_action("act", outcome="target"))
    loop.run(adapter.close())
    with _restarted(loop, service) as (second, again):
        again.detect(3, 2, 5)
        _drained(loop, second, again)
        assert again.collect_acks(block_s=5.0) == [3]
        assert 3 in _stored(store) and second.unstorable == {}
