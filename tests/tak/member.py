"""A TAK team member for the tests: a ``pytak`` client (its TX and RX workers) that sends its own position
reports and keeps every event it receives (pytak reads XML only: the relay or server gives it XML)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from configparser import ConfigParser
from typing import Any, Self

import pytak

from api.tak.cot import Cot, to_xml
from api.tak.parse import parse_frame


class _Receiver(pytak.RXWorker):  # type: ignore[misc]
    async def handle_data(self, data: bytes) -> None:  # the queue is read by Member
        pass


class Member:
    """``async with Member(url) as m``: connected, its SA sent after the server's first half second."""

    def __init__(self, url: str, *, uid: str = "ANDROID-tm1", callsign: str = "Tango",
                 where: tuple[float, float] = (47.3977, 8.5456), **config: str) -> None:
        parser = ConfigParser(interpolation=None)
        parser["member"] = {"COT_URL": url, **config}
        self.config = parser["member"]
        self.uid, self.callsign, self.where = uid, callsign, where
        self.events: list[tuple[float, Cot]] = []
        self._changed = asyncio.Condition()
        self._tasks: list[asyncio.Task[Any]] = []
        self._tx_queue: asyncio.Queue[bytes] = asyncio.Queue()
        self._writer: Any = None

    async def __aenter__(self) -> Self:
        reader, self._writer = await pytak.protocol_factory(self.config)
        rx_queue: asyncio.Queue[bytes] = asyncio.Queue()
        tx = pytak.TXWorker(self._tx_queue, self.config, self._writer)
        rx = _Receiver(rx_queue, self.config, reader)
        self._tasks = [asyncio.create_task(tx.run()), asyncio.create_task(rx.run()),
                       asyncio.create_task(self._collect(rx_queue))]
        await asyncio.sleep(1.0)  # a server drops what arrives in a connection's first half second
        await self.report(*self.where)
        return self

    async def __aexit__(self, *exc: object) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        self._writer.close()

    def sa(self, lat_deg: float, lon_deg: float) -> Cot:
        now = time.time()
        return Cot(uid=self.uid, type="a-f-G-U-C", how="h-e", lat_deg=lat_deg, lon_deg=lon_deg, time_s=now,
                   stale_s=now + 120, callsign=self.callsign, endpoint="*:-1:stcp", group_name="Cyan",
                   group_role="Team Member", takv=("pytak", "pytak", "linux", "7"))

    async def report(self, lat_deg: float, lon_deg: float) -> None:
        """A position report (SA with contact and group, as ATAK sends)."""
        await self.send(to_xml(self.sa(lat_deg, lon_deg)))

    async def send(self, data: bytes) -> None:
        await self._tx_queue.put(data)

    async def _collect(self, queue: asyncio.Queue[bytes]) -> None:
        while True:
            data = await queue.get()
            cot = parse_frame(bytes(data))
            async with self._changed:
                self.events.append((time.monotonic(), cot))
                self._changed.notify_all()

    async def wait_for(self, pred: Callable[[Cot], bool], *, timeout: float = 60.0, after: int = 0) -> Cot:
        """The first event (from index ``after``) that satisfies ``pred``, waiting up to ``timeout`` seconds."""
        async def find() -> Cot:
            async with self._changed:
                while True:
                    for _, cot in self.events[after:]:
                        if pred(cot):
                            return cot
                    await self._changed.wait()
        return await asyncio.wait_for(find(), timeout)

    def uids(self) -> set[str]:
        return {cot.uid for _, cot in self.events}
