"""A spoofer on loopback: frames claiming to be vehicle 1 sent to the service's vehicle link from a socket that
is not vehicle 1's. Used by ``test_spoofing.py``; runs against any version of the code (``python -m
tests.hardening.spoofer`` prints the numbers), so the same probe measures before and after.

``spoof_round`` starts a ``VehicleAdapter`` on ``udpin://127.0.0.1:0`` flying a live mission, lets the genuine
vehicle 1 (a socket of its own, signing with ``genuine_key`` when given) send a heartbeat and three readings
"absent" at that cell, then the spoofer sends HEARTBEAT and ``n`` MARS_DETECTION "present" at one cell as system 1 (signed with
``spoofer_key`` when given, or replaying the genuine vehicle's own signed frames with ``replay=True``), then the
genuine vehicle sends one more reading. That last reading is the synchronisation: it is stored after everything
the spoofer sent before it has been handled (one receiving socket, in order on loopback).
"""

from __future__ import annotations

import asyncio
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from api.service import MissionService
from api.vehicles import VehicleAdapter
from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mission import STUDY_GRID, EventStore, MissionConfig, Reading

CELL = (2, 3)
GENUINE_SEQS = (1, 2, 3)
SENTINEL_SEQ = 99
SPOOF_SEQ0 = 1000


@dataclass
class SpoofResult:
    spoofed_stored: int
    genuine_stored: int
    p_cell: float
    link: Any


def _detection(codec: Codec, seq: int, *, present: bool = True) -> bytes:
    return codec.pack(codec.mav.mars_detection_encode(250, 190, seq, seq * 1000, 0, 0, 12000, CELL[0], CELL[1],
                                                      int(present), 95))


def _heartbeat(codec: Codec) -> bytes:
    return codec.pack(codec.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0,
                                                 mavlink.MAV_STATE_ACTIVE))


async def spoof_round(db: Path, *, n: int = 35, adapter_key: bytes | None = None, genuine_key: bytes | None = None,
                      spoofer_key: bytes | None = None, replay: bool = False) -> SpoofResult:
    store = EventStore(db)
    service = MissionService(store, drone_source="vehicles")
    options: dict[str, Any] = {"signing_key": adapter_key} if adapter_key is not None else {}
    adapter = VehicleAdapter(service, ["udpin://127.0.0.1:0"], leg_timeout_s=5.0, takeoff_timeout_s=2.0,
                             command_timeout_s=0.2, **options)
    genuine, spoofer = Codec(1, 1), Codec(1, 1)
    if genuine_key is not None or spoofer_key is not None:
        from mavlink_io.signing import sign_outgoing

        sign_outgoing(genuine.mav, genuine_key)
        sign_outgoing(spoofer.mav, spoofer_key)
    g_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    g_sock.bind(("127.0.0.1", 0))
    s_sock.bind(("127.0.0.1", 0))
    try:
        await service.start()
        await adapter.start()
        await service.create(MissionConfig(mission_id="s", grid=STUDY_GRID, pacing="live", targets_known=False))
        address = adapter.links[0].local_address[:2]
        recorded: list[bytes] = []
        for data in (_heartbeat(genuine), *(_detection(genuine, s, present=False) for s in GENUINE_SEQS)):
            recorded.append(data)
            g_sock.sendto(data, address)
        await adapter.links[0].wait_vehicle(1, timeout_s=5.0)
        if replay:  # the spoofer has no key: it sends recorded genuine frames again, from the genuine address
            for data in recorded:
                g_sock.sendto(data, address)
            spoofed = [_detection(spoofer, SPOOF_SEQ0 + i) for i in range(n)]  # and unsigned ones of its own
        else:
            spoofed = [_heartbeat(spoofer), *(_detection(spoofer, SPOOF_SEQ0 + i) for i in range(n))]
        for data in spoofed:
            s_sock.sendto(data, address)
            await asyncio.sleep(0.002)
        g_sock.sendto(_heartbeat(genuine), address)
        g_sock.sendto(_detection(genuine, SENTINEL_SEQ, present=False), address)
        runtime = service.get("s")
        for _ in range(500):
            seqs = {e.seq for _, e in store.events("s") if isinstance(e, Reading)}
            if SENTINEL_SEQ in seqs:
                break
            await asyncio.sleep(0.01)
        else:
            raise AssertionError("the genuine vehicle's last reading was never stored")
        spoofed_n = sum(1 for s in seqs if s >= SPOOF_SEQ0)
        genuine_n = sum(1 for s in seqs if s < SPOOF_SEQ0)
        p = float(runtime.state.pmf()[CELL])
        return SpoofResult(spoofed_n, genuine_n, p, adapter.links[0])
    finally:
        g_sock.close()
        s_sock.close()
        await adapter.close()
        await service.stop()
        store.close()


if __name__ == "__main__":  # the probe on whatever code is on the path: before and after
    with tempfile.TemporaryDirectory() as tmp:
        r = asyncio.run(spoof_round(Path(tmp) / "spoof.db"))
        refused = getattr(r.link, "refused", "n/a (no such counter)")
        print(f"spoofer: 35 readings sent as system 1 from another socket; stored {r.spoofed_stored}; "
              f"genuine stored {r.genuine_stored}; P(cell {CELL}) = {r.p_cell:.6f}; link refused: {refused}")
