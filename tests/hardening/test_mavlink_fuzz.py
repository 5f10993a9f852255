"""Random bytes and malformed MAVLink frames over real UDP, into the ground station's Link and the simulated
vehicle: nothing crashes, each keeps working right after, bad data is counted and logged once per burst.
Oversized missions are refused: NO_SPACE from the vehicle, and client-side beyond MAVLink's 65535 items.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mavlink_io.client import connect
from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import MissionRejectedError, MissionResult
from mavlink_io.items import MissionItem
from mavlink_io.link import Link
from mavlink_io.mission_protocol import Upload
from mavlink_io.waypoints import build_plan
from mission import STUDY_GRID
from mission.grid import Grid
from sim_vehicle import SimFleet
from tests.hardening.loop import LoopThread

pytestmark = pytest.mark.integration
FUZZ_EXAMPLES = 150
SIM_EXAMPLES = 80



# -- frames ----------------------------------------------------------------------------------------------------

VEHICLE = Codec(7, 1)


def _heartbeat(codec: Codec = VEHICLE) -> bytes:
    return codec.pack(codec.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0,
                                                 mavlink.MAV_STATE_STANDBY))


def _probe(n: int, codec: Codec = VEHICLE) -> bytes:
    return codec.pack(codec.mav.named_value_int_encode(n, b"probe", n))


def _valid_frames() -> list[bytes]:
    m = VEHICLE.mav
    return [
        _heartbeat(),
        VEHICLE.pack(m.mission_count_encode(250, 190, 3, 0)),
        VEHICLE.pack(m.mission_item_int_encode(250, 190, 0, 6, 16, 0, 1, 0, 0, 0, 0, 473977420, 85455940, 10.0, 0)),
        VEHICLE.pack(m.global_position_int_encode(1000, 473977420, 85455940, 498000, 10000, 0, 0, 0, 9000)),
        VEHICLE.pack(m.statustext_encode(6, b"hello " * 8)),
        VEHICLE.pack(m.mars_detection_encode(250, 190, 5, 1000, 473977420, 85455940, 10000, 1, 2, 1, 200)),
    ]


VALID = _valid_frames()


@st.composite
def malformed(draw: st.DrawFn) -> bytes:
    """A frame broken the ways radios and attackers break them."""
    frame = bytearray(draw(st.sampled_from(VALID)))
    kind = draw(st.sampled_from(["flip", "truncate", "extend", "length", "msgid", "signed", "v1", "crc", "glue"]))
    if kind == "flip":
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, len(frame) - 1))
            frame[i] ^= draw(st.integers(1, 255))
    elif kind == "truncate":
        frame = frame[:draw(st.integers(0, len(frame) - 1))]
    elif kind == "extend":
        frame += draw(st.binary(min_size=1, max_size=300))
    elif kind == "length":  # a payload length that does not match the bytes
        frame[1] = draw(st.integers(0, 255))
    elif kind == "msgid":  # an id no dialect knows, or one whose payload has another size
        frame[7:10] = draw(st.integers(0, 2**24 - 1)).to_bytes(3, "little")
    elif kind == "signed":  # the signing flag without a signature
        frame[2] |= 0x01
    elif kind == "v1":  # a MAVLink 1 start byte on a MAVLink 2 body
        frame[0] = 0xFE
    elif kind == "crc":
        frame[-2:] = struct.pack("<H", draw(st.integers(0, 65535)))
    else:  # several frames in one datagram, one of them broken
        frame = bytearray(draw(st.sampled_from(VALID))) + frame[:-1] + bytearray(draw(st.sampled_from(VALID)))
    return bytes(frame)


DATAGRAMS = st.one_of(st.binary(min_size=0, max_size=600), malformed(),
                      st.binary(min_size=1, max_size=64).map(lambda b: b"\xfd" + b),  # starts like MAVLink 2
                      st.binary(min_size=1, max_size=64).map(lambda b: b"\xfe" + b))


# -- the ground station's link -----------------------------------------------------------------------------------

def test_the_link_survives_random_and_malformed_datagrams(loop: LoopThread, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING, logger="mavlink_io.link")
    link = loop.run(Link.open("udpin://127.0.0.1:0"))
    sub = link.subscribe(types={"NAMED_VALUE_INT"})
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    address = link.local_address[:2]
    probes = 0

    def probe() -> None:
        """A valid message right after the garbage arrives and is delivered."""
        nonlocal probes
        probes += 1
        sender.sendto(_probe(probes), address)
        while True:
            msg = loop.run(sub.get(timeout_s=5.0))
            if msg.value == probes:
                return

    try:
        sender.sendto(_heartbeat(), address)
        assert loop.run(link.wait_vehicle(7, timeout_s=5.0)).system_id == 7
        for data in VALID:  # valid frames are not counted as bad
            sender.sendto(data, address)
        probe()
        assert link.bad_datagrams == 0
        bad_before = link.bad_datagrams

        @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(burst=st.lists(DATAGRAMS, min_size=1, max_size=8))
        def fuzz(burst: list[bytes]) -> None:
            for data in burst:
                sender.sendto(data, address)
            probe()

        fuzz()
        counted = link.bad_datagrams - bad_before
        assert counted > FUZZ_EXAMPLES // 2  # most bursts held at least one bad datagram
        assert link.vehicles[7].address == sender.getsockname()  # the vehicle was never displaced
        warnings = [r for r in caplog.records if r.name == "mavlink_io.link" and "malformed" in r.getMessage()]
        assert len(warnings) == 1, [r.getMessage() for r in warnings]  # one burst, one line

        # a quiet spell ends the burst; the next one is logged once more, with the previous count
        link.bad_burst_quiet_s = 0.2
        loop.run(asyncio.sleep(0.3))
        for _ in range(50):
            sender.sendto(b"\xfd\x09garbage-garbage", address)
        probe()
        warnings = [r for r in caplog.records if r.name == "mavlink_io.link" and "malformed" in r.getMessage()]
        assert len(warnings) == 2 and str(counted) in warnings[1].getMessage()
        assert link.bad_datagrams - bad_before == counted + 50
        print(f"\nlink: {probes} probes delivered after {link.bad_datagrams} bad datagrams, "
              f"{len(warnings)} log lines")
    finally:
        sender.close()
        sub.close()
        loop.run(link.close())


# -- the simulated vehicle -----------------------------------------------------------------------------------------

def test_the_sim_vehicle_survives_random_and_malformed_datagrams(loop: LoopThread) -> None:
    fleet = SimFleet(None, "udpin://127.0.0.1:0", 1, seed=5)
    loop.run(fleet.start())
    link = loop.run(Link.open(fleet.gcs_url()))
    sub = link.subscribe(1, {"MISSION_COUNT"})
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    gcs = Codec(251, 190)  # the fuzzer speaks as another ground station, so its frames reach the vehicle
    answered = 0

    def still_answers() -> None:
        nonlocal answered
        link.send(link.codec.mav.mission_request_list_encode(1, 1, 0))
        msg = loop.run(sub.get(timeout_s=5.0))
        assert msg.count == 0
        answered += 1

    try:
        loop.run(link.wait_vehicle(1, timeout_s=10.0))
        hostile = st.one_of(DATAGRAMS, st.sampled_from([
            gcs.pack(gcs.mav.mission_count_encode(1, 1, 65535, 0)),  # far beyond its capacity
            gcs.pack(gcs.mav.mission_item_int_encode(1, 1, 40000, 6, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0.0, 0)),
            gcs.pack(gcs.mav.mission_request_int_encode(1, 1, 65535, 0)),
            gcs.pack(gcs.mav.command_long_encode(1, 1, 0xFFFF, 255, *([float("nan")] * 7))),
            gcs.pack(gcs.mav.mission_count_encode(1, 1, 3, 77)),  # an unknown mission type
            gcs.pack(gcs.mav.param_set_encode(1, 1, b"\xff" * 16, float("inf"), 9)),
            gcs.pack(gcs.mav.mars_detection_ack_encode(1, 1, 2**32 - 1)),
        ]))

        @settings(max_examples=SIM_EXAMPLES, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(burst=st.lists(hostile, min_size=1, max_size=6))
        def fuzz(burst: list[bytes]) -> None:
            for data in burst:
                sender.sendto(data, fleet.address)
            still_answers()

        fuzz()
        assert fleet.status(1).mission_count == 0  # nothing the fuzzer sent became a mission
        assert loop.run(link.wait_vehicle(1, timeout_s=1.0)).state.value in ("connected", "reconnected")
    finally:
        sender.close()
        sub.close()
        loop.run(link.close())
        loop.run(fleet.stop())
    assert answered >= SIM_EXAMPLES


# -- oversized missions --------------------------------------------------------------------------------------------

def _items(n: int) -> list[MissionItem]:
    path = [(r % STUDY_GRID.rows, c % STUDY_GRID.cols) for r, c in zip(range(n), range(n), strict=True)]
    plan = build_plan(Grid(STUDY_GRID), path, alt_m=10.0, speed_m_s=5.0, flavour="px4")
    return list(plan.mission)


def test_a_mission_beyond_the_vehicles_capacity_is_no_space(loop: LoopThread) -> None:
    async def go() -> tuple[MissionRejectedError, int]:
        async with SimFleet(None, "udpin://127.0.0.1:0", 1, seed=6) as fleet:
            client = await connect(fleet.gcs_url(), timeout_s=10)
            try:
                small = _items(20)
                await client.upload(small, verify=True)
                items = _items(600)
                assert len(items) > 500  # the sim holds 500 mission items
                with pytest.raises(MissionRejectedError) as err:
                    await client.upload(items, verify=False)
                kept = len(await client.download(0))
                return err.value, kept - len(small)
            finally:
                await client.close()

    error, lost = loop.run(go(), timeout_s=60)
    assert error.result is MissionResult.NO_SPACE
    assert lost == 0  # the refused upload left the previous mission in place


def test_an_upload_beyond_65535_items_is_refused_before_anything_is_sent() -> None:
    codec = Codec(250, 190)
    item = MissionItem(seq=0, frame=6, command=16, lat_deg=47.0, lon_deg=8.0, alt_m=10.0)
    items = [item.with_seq(i) for i in range(65536)]
    with pytest.raises(ValueError, match="65535"):
        Upload(codec.mav, items, target_system=1).start(0.0)
    out = Upload(codec.mav, items[:65535], target_system=1).start(0.0)  # the largest a count can announce
    assert out[0].count == 65535
