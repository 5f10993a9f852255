"""The UDP transport reads what queued in its socket all at once: a busy event loop still answers in time."""

from __future__ import annotations

import asyncio
import socket

import pytest

from mavlink_io import transport as transport_module
from mavlink_io.transport import open_transport
from mavlink_io.urls import parse_url


async def _queued_then_passes(n: int, passes: int) -> tuple[list[bytes], int]:
    """Send ``n`` datagrams while the loop does not run, then let it make ``passes`` passes after the first one
    that read anything; what was received, and how many receiver calls the first such pass made."""
    got: list[bytes] = []
    transport = open_transport(parse_url("udpin://127.0.0.1:0"), lambda data, _addr: got.append(data))
    await transport.open()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for i in range(n):  # no await: the loop is busy elsewhere while they arrive (a long simulator tick)
            sender.sendto(i.to_bytes(4, "big"), transport.local_address)
        for _ in range(1000):  # each sleep(0) is one pass of the event loop
            if got:
                break
            await asyncio.sleep(0)
        first = len(got)
        for _ in range(passes):
            await asyncio.sleep(0)
        return got, first
    finally:
        sender.close()
        await transport.close()


def test_datagrams_that_queued_while_the_loop_was_busy_are_read_in_one_pass_in_order() -> None:
    # asyncio's own datagram transport reads one a pass: next to two busy processes the soak's fleet made 8
    # passes a second, and the service's mission items and commands waited in its socket by the thousand
    got, first = asyncio.run(_queued_then_passes(20, passes=1))
    assert [int.from_bytes(d, "big") for d in got] == list(range(20)), first
    assert first > 1


def test_a_flood_is_read_in_bounded_batches_and_none_is_lost(monkeypatch: pytest.MonkeyPatch) -> None:
    # a smaller batch than the real one (256), so that the flood fits the kernel's receive buffer
    monkeypatch.setattr(transport_module, "MAX_READ_BATCH", 8)
    got, first = asyncio.run(_queued_then_passes(20, passes=3))
    assert first == 8  # the loop's other work runs between two batches
    assert [int.from_bytes(d, "big") for d in got] == list(range(20))  # the rest in the next passes, in order
