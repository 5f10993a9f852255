"""Detections, faults and the lossy link over real UDP sockets."""

from __future__ import annotations

import asyncio
import time

import pytest

from mavlink_io.items import MissionItem
from sim_vehicle import LinkFaults, SimFleet
from tests.sim_vehicle.conftest import mavsdk_gcs
from tests.sim_vehicle.rawgcs import RawGcs
from tests.waiting import until

pytestmark = [pytest.mark.integration, pytest.mark.anyio, pytest.mark.timeout(60)]


def _row_mission(fleet: SimFleet, row: int) -> list[MissionItem]:
    alt = fleet.scenario.survey_alt_m
    items = [MissionItem(seq=0, command=22, frame=6, alt_m=alt)]
    for c in range(fleet.grid.cols):
        lat, lon = (float(v) for v in fleet.grid.cell_center(row, c))
        items.append(MissionItem(seq=len(items), command=16, frame=6, lat_deg=lat, lon_deg=lon, alt_m=alt))
    return items


async def test_detections_survive_20_percent_loss_each_way_and_duplicates_are_harmless() -> None:
    async with SimFleet(n=1, seed=8, speedup=8.0) as fleet, RawGcs(fleet.address) as gcs:
        await gcs.wait("HEARTBEAT", system_id=1)
        row = fleet.scenario.drone_starts[0][0]
        assert await gcs.upload(1, _row_mission(fleet, row)) == 0
        gcs.on_message = lambda m: m.get_type() == "MARS_DETECTION" and gcs.send(
            gcs.mav.mars_detection_ack_encode(m.get_srcSystem(), m.get_srcComponent(), m.seq))
        fleet.set_faults(LinkFaults(loss=0.2, duplicate=0.1))
        for _ in range(20):  # commands over a lossy link: resend until the vehicle does it
            if fleet.status(1).armed:
                break
            gcs.command(1, 400, 1)
            await asyncio.sleep(0.1)
        for _ in range(20):
            if fleet.status(1).mode == "mission":
                break
            gcs.command(1, 300, 0, 0)
            await asyncio.sleep(0.1)
        deadline = time.monotonic() + 30
        while fleet.status(1).mission_state != 5 or fleet.status(1).unacked_detections:
            assert time.monotonic() < deadline, fleet.status(1)
            await asyncio.sleep(0.05)
        made = fleet.status(1).readings
        dets = gcs.of("MARS_DETECTION", system_id=1)
        by_seq = {d.seq: d for d in dets}
        assert sorted(by_seq) == list(range(made))  # every reading arrived, none invented
        assert len(dets) > made  # some were resent or duplicated: the seq makes that harmless
        cells = [(by_seq[s].row, by_seq[s].col) for s in sorted(by_seq)]
        assert [c for c in cells if c[0] == row][-fleet.grid.cols:] == [(row, c) for c in range(fleet.grid.cols)]
        assert fleet._in.dropped and fleet._out.dropped


async def test_link_outage_silences_one_vehicle_only_and_then_it_returns() -> None:
    async with SimFleet(n=2, seed=9) as fleet, RawGcs(fleet.address) as gcs:
        await gcs.wait("HEARTBEAT", system_id=1)
        fleet.set_link_outage(1, duration_s=1.5)
        t0 = time.monotonic()
        await asyncio.sleep(1.2)  # an observation interval inside the 1.5 s outage, not a synchronisation
        heard = [t for t, _, m in gcs.received if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1]
        assert [t for t in heard if t0 + 0.05 <= t < t0 + 1.4] == []  # a late wake-up must not count the return
        assert gcs.of("HEARTBEAT", 2, since=t0)
        gcs.command(1, 400, 1)
        await asyncio.sleep(0.1)
        assert not fleet.status(1).armed  # commands do not get through either
        await gcs.wait("HEARTBEAT", system_id=1, since=t0 + 1.3, timeout_s=3)


async def test_reboot_is_seen_as_a_silent_gap_then_an_empty_vehicle() -> None:
    async with SimFleet(n=1, seed=10) as fleet, RawGcs(fleet.address) as gcs:
        await gcs.wait("HEARTBEAT", system_id=1)
        assert await gcs.upload(1, _row_mission(fleet, 0)) == 0
        before = await gcs.wait("ATTITUDE", system_id=1, where=lambda m: m.time_boot_ms > 1500, timeout_s=4)
        fleet.reboot(1)
        t0 = time.monotonic()
        hb = await gcs.wait("HEARTBEAT", system_id=1, since=t0 + 0.01, timeout_s=4)
        assert hb is not None and time.monotonic() - t0 >= fleet.vehicle(1).config.boot_s - 0.05
        after = await gcs.wait("ATTITUDE", system_id=1, since=time.monotonic())
        assert after.time_boot_ms < before.time_boot_ms
        t1 = time.monotonic()
        gcs.send(gcs.mav.mission_request_list_encode(1, 1, 0))
        count = await gcs.wait("MISSION_COUNT", system_id=1, since=t1)
        assert count.count == 0


async def test_mavsdk_upload_with_duplication_delay_and_reordering() -> None:
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionPlan
    from mavsdk.asyncio.plugins.mission import MissionItem as MItem
    from mavsdk.plugins.mission.mission import MissionError, MissionResult

    faults = LinkFaults(duplicate=0.3, delay_ms=5.0, reorder=0.2, reorder_ms=40.0)
    async with SimFleet(n=1, seed=12, faults=faults) as fleet, mavsdk_gcs(fleet) as (_, [system]):
        st = fleet.status(1)
        items = [MItem(latitude_deg=st.lat_deg + 1e-4 * i, longitude_deg=st.lon_deg, relative_altitude_m=10.0,
                       speed_m_s=float("nan"), is_fly_through=True, acceptance_radius_m=1.0,
                       vehicle_action=MItem.VehicleAction.NONE) for i in range(1, 7)]
        mission = MissionAsync(system)
        # MAVSDK gives up a transfer after its own fixed time-outs and retries (not settable from Python); on a
        # starved machine (the fleet shares this process's loop) that can happen once, and a ground station
        # starts the upload again, as this does, at most three times. Duplicated, delayed and reordered frames
        # must still give exactly the mission uploaded.
        for attempt in range(3):
            try:
                await mission.upload_mission(MissionPlan(items))
                break
            except MissionError as exc:
                if exc.result != MissionResult.TIMEOUT or attempt == 2:
                    raise
        down = (await mission.download_mission()).mission_items
        assert [round(d.latitude_deg, 7) for d in down] == [round(i.latitude_deg, 7) for i in items]
        assert fleet._out.duplicated > 0


async def test_garbage_on_the_link_is_counted_and_the_vehicles_keep_answering() -> None:
    import random

    from mavlink_io import codec
    from mavlink_io.dialect import mars as mavlink

    rng = random.Random(5)
    async with SimFleet(n=2, seed=13) as fleet, RawGcs(fleet.address) as gcs:
        await gcs.wait("HEARTBEAT", system_id=2)
        assert gcs.transport is not None
        good = gcs.codec.pack(gcs.mav.command_long_encode(2, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
        for i in range(300):
            kind = i % 3
            if kind == 0:
                data = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300)))
            elif kind == 1:  # a real frame with bytes flipped (bad CRC)
                b = bytearray(good)
                b[rng.randrange(len(b))] ^= 0xFF
                data = bytes(b)
            else:  # a valid frame of every length-truncation
                data = good[: rng.randint(1, len(good) - 1)]
            gcs.transport.sendto(data, fleet.address)
        # Well-formed messages with hostile values: NaN and huge parameters, bad ids, absurd sequence numbers.
        gcs.send(gcs.mav.command_long_encode(2, 1, 192, 0, *([float("nan")] * 7)))
        gcs.send(gcs.mav.command_int_encode(2, 1, 99, 192, 0, 0, 1e38, 0, 0, 0, 2**31 - 1, -2**31, 1e38))
        gcs.send(gcs.mav.mission_request_int_encode(2, 1, 65535, 7))
        gcs.send(gcs.mav.param_request_read_encode(2, 1, b"\xff" * 16, 30000))
        gcs.send(gcs.mav.mars_detection_ack_encode(2, 1, 2**32 - 1))
        gcs.send(gcs.mav.file_transfer_protocol_encode(0, 2, 1, [255] * 251))
        await until(lambda: fleet.bad_datagrams >= 200, "the bad datagrams counted")
        t0 = time.monotonic()
        gcs.send(gcs.mav.command_long_encode(2, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
        ack = await gcs.wait("COMMAND_ACK", system_id=2, since=t0, where=lambda m: m.command == 512)
        assert ack.result == mavlink.MAV_RESULT_ACCEPTED
        assert codec.Codec.parse(good)  # the reference frame itself was valid
