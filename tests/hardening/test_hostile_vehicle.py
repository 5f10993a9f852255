"""A hostile vehicle: well-formed MAVLink (valid CRC, known ids) with absurd field values, sent over UDP to the
service's vehicle adapter. Nothing raises inside the adapter, nothing off the grid is stored, the PMF stays a
PMF, and the mission still takes the person's actions."""

from __future__ import annotations

import asyncio
import logging
import socket
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from api.service import MissionService
from api.vehicles import VehicleAdapter
from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mission import STUDY_GRID, BatteryStatus, DroneMoved, EventStore, MissionConfig, Reading
from mission.grid import Grid
from tests.hardening.loop import LoopThread

pytestmark = pytest.mark.integration
GRID = Grid(STUDY_GRID)
VEHICLE = Codec(1, 1)
m = VEHICLE.mav
i32, i16 = st.integers(-2**31, 2**31 - 1), st.integers(-2**15, 2**15 - 1)
u8, u16, u32 = st.integers(0, 255), st.integers(0, 65535), st.integers(0, 2**32 - 1)
f32 = st.floats(width=32)
# near the grid as often as not, so the absurd values meet the code paths that place readings
lat = st.one_of(i32, st.integers(473975700, 473977400))
lon = st.one_of(i32, st.integers(85456000, 85460700))

HOSTILE = st.one_of(
    st.builds(lambda *a: m.mars_detection_encode(250, 190, *a), u32, st.integers(0, 2**64 - 1), lat, lon, i32,
              i16, i16, u8, u8),
    st.builds(m.global_position_int_encode, u32, lat, lon, i32, i32, i16, i16, i16, u16),
    st.builds(lambda *a: m.sys_status_encode(0, 0, 0, *a), u16, u16, i16, st.integers(-128, 127), u16, u16, u16,
              u16, u16, u16),
    st.builds(m.mission_item_reached_encode, u16),
    st.builds(m.mission_current_encode, u16, u16, u8),
    st.builds(m.attitude_encode, u32, f32, f32, f32, f32, f32, f32),  # boot time back and forth: "reboots"
    st.builds(m.system_time_encode, st.integers(0, 2**64 - 1), u32),
)



def test_absurd_telemetry_from_a_vehicle_changes_nothing_it_should_not(loop: LoopThread, tmp_path: Path,
                                                                       caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING)
    store = EventStore(tmp_path / "hostile.db")
    service = MissionService(store, drone_source="vehicles")
    adapter = VehicleAdapter(service, ["udpin://127.0.0.1:0"], leg_timeout_s=5.0, takeoff_timeout_s=2.0,
                             command_timeout_s=0.2)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))

    async def setup() -> tuple[str, int]:
        await service.start()
        await adapter.start()
        await service.create(MissionConfig(mission_id="h", grid=STUDY_GRID, pacing="live", targets_known=False))
        host, port = adapter.links[0].local_address[:2]
        return host, port

    address = loop.run(setup())
    heartbeat = VEHICLE.pack(m.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0,
                                                mavlink.MAV_STATE_ACTIVE))

    async def drained() -> None:
        for _ in range(200):
            if adapter._queue.empty():
                return
            await asyncio.sleep(0.01)

    sent = 0
    try:
        sock.sendto(heartbeat, address)
        loop.run(adapter.links[0].wait_vehicle(1, timeout_s=5.0))

        @settings(max_examples=40, deadline=None, database=None, suppress_health_check=list(HealthCheck))
        @given(burst=st.lists(HOSTILE, min_size=5, max_size=25))
        def fuzz(burst: list[mavlink.MAVLink_message]) -> None:
            nonlocal sent
            sock.sendto(heartbeat, address)
            for msg in burst:
                sock.sendto(VEHICLE.pack(msg), address)
                sent += 1
            loop.run(drained())

        fuzz()
        runtime = service.get("h")
        pmf = runtime.state.pmf()
        readings = [e for _, e in store.events("h") if isinstance(e, Reading)]
        moved = [e for _, e in store.events("h") if isinstance(e, DroneMoved)]
        battery = [e for _, e in store.events("h") if isinstance(e, BatteryStatus)]
        print(f"\nhostile vehicle: {sent} messages; stored {len(readings)} readings, {len(moved)} moves, "
              f"{len(battery)} battery reports; adapter stats {adapter.stats}")
        assert readings and moved  # some absurd-but-placeable messages did become events
        assert all(GRID.contains(e.row, e.col) for e in [*readings, *moved])
        assert all(0.0 <= e.confidence <= 1.0 for e in readings), sorted({e.confidence for e in readings})[-3:]
        assert np.all(np.isfinite(pmf)) and np.all((pmf >= 0) & (pmf <= 1))
        # an out-of-range level is "unknown", which the log records as None
        assert battery and all(b.remaining_pct is None or 0 <= b.remaining_pct <= 100 for b in battery), \
            sorted({b.remaining_pct for b in battery if b.remaining_pct is not None})[-3:]
        seqs = loop.run(runtime.person_action("S"))  # the mission still works
        assert seqs
        failures = [r for r in caplog.records if r.levelno >= logging.ERROR]
        assert not failures, [f"{r.name}: {r.getMessage()}" for r in failures[:3]]
    finally:
        sock.close()
        loop.run(adapter.close())
        store.close()
