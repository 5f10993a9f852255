"""A loopback UDP proxy that loses, duplicates, delays and reorders datagrams: seeded, bounded, threaded.

::

    with LossyProxy(upstream=("127.0.0.1", vehicle_port), loss=0.1, duplicate=0.05, reorder=0.1, rng=7) as proxy:
        url = f"udpout://127.0.0.1:{proxy.port}"     # talk to the vehicle through the proxy

The first peer that sends to ``proxy.port`` is the *downstream* side; everything it sends goes to ``upstream``
and everything that comes back goes to it. Faults apply to each direction independently (``directions``
selects which: "up", "down" or both); ``up=Faults(...)``/``down=Faults(...)`` set one direction's faults
apart from the others. A packet is reordered by holding it back for an extra random
``reorder_delay_s``; ``delay_s`` delays every packet. The proxy runs in its own thread (so it serves asyncio code,
threads and other processes alike), stops after ``max_packets`` forwarded datagrams or ``max_lifetime_s``, and
``stats`` counts what it did. It binds only 127.0.0.1 on ephemeral ports.
"""

from __future__ import annotations

import heapq
import selectors
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Self

import numpy as np


@dataclass(frozen=True)
class Faults:
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0


@dataclass
class ProxyStats:
    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    by_direction: dict[str, int] = field(default_factory=lambda: {"up": 0, "down": 0})


class LossyProxy:
    def __init__(self, upstream: tuple[str, int], *, loss: float = 0.0, duplicate: float = 0.0,
                 reorder: float = 0.0, delay_s: float = 0.0, reorder_delay_s: float = 0.02,
                 directions: tuple[str, ...] = ("up", "down"), up: Faults | None = None,
                 down: Faults | None = None, rng: np.random.Generator | int | None = None,
                 max_packets: int = 200_000, max_lifetime_s: float = 300.0) -> None:
        for name, p in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability, got {p}")
        if delay_s < 0 or reorder_delay_s < 0:
            raise ValueError("delays must be >= 0")
        self.upstream = upstream
        self.delay_s, self.reorder_delay_s = delay_s, reorder_delay_s
        both = Faults(loss, duplicate, reorder)
        none = Faults()
        self.faults = {d: both if d in directions else none for d in ("up", "down")}
        if up is not None:
            self.faults["up"] = up
        if down is not None:
            self.faults["down"] = down
        for f in self.faults.values():
            for name, p in (("loss", f.loss), ("duplicate", f.duplicate), ("reorder", f.reorder)):
                if not 0.0 <= p <= 1.0:
                    raise ValueError(f"{name} must be a probability, got {p}")
        self.rng = np.random.default_rng(rng)
        self.max_packets = max_packets
        self.max_lifetime_s = max_lifetime_s
        self.stats = ProxyStats()
        self.downstream: tuple[str, int] | None = None
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind(("127.0.0.1", 0))
        for s in (self._front, self._back):
            s.setblocking(False)
        self._heap: list[tuple[float, int, str, bytes]] = []
        self._n = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lossy-proxy", daemon=True)

    @property
    def port(self) -> int:
        port: int = self._front.getsockname()[1]
        return port

    def start(self) -> Self:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self._front.close()
        self._back.close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _schedule(self, now: float, direction: str, data: bytes) -> None:
        self.stats.received += 1
        f = self.faults[direction]
        copies = 1
        if self.rng.random() < f.loss:
            self.stats.dropped += 1
            return
        if self.rng.random() < f.duplicate:
            copies = 2
            self.stats.duplicated += 1
        for _ in range(copies):
            at = now + self.delay_s
            if self.rng.random() < f.reorder:
                at += float(self.rng.uniform(0.0, self.reorder_delay_s))
                self.stats.reordered += 1
            self._n += 1
            heapq.heappush(self._heap, (at, self._n, direction, data))

    def _flush(self, now: float) -> None:
        while self._heap and self._heap[0][0] <= now:
            _, _, direction, data = heapq.heappop(self._heap)
            try:
                if direction == "up":
                    self._back.sendto(data, self.upstream)
                elif self.downstream is not None:
                    self._front.sendto(data, self.downstream)
                else:
                    continue
            except OSError:
                continue
            self.stats.forwarded += 1
            self.stats.by_direction[direction] += 1

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._front, selectors.EVENT_READ, "up")
        sel.register(self._back, selectors.EVENT_READ, "down")
        end = time.monotonic() + self.max_lifetime_s
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                if now > end or self.stats.forwarded >= self.max_packets:
                    break
                timeout = 0.05 if not self._heap else max(0.0, min(0.05, self._heap[0][0] - now))
                for key, _ in sel.select(timeout):
                    sock = key.fileobj
                    assert isinstance(sock, socket.socket)
                    while True:
                        try:
                            data, addr = sock.recvfrom(65535)
                        except (BlockingIOError, InterruptedError):
                            break
                        except OSError:
                            break
                        if key.data == "up":
                            if self.downstream is None:
                                self.downstream = addr
                            elif addr != self.downstream:
                                continue  # one downstream peer only
                        self._schedule(time.monotonic(), key.data, data)
                self._flush(time.monotonic())
        finally:
            sel.close()
