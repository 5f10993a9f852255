"""A pair of serial telemetry radios on one machine: two pseudo-terminals joined by a relay thread.

Each side opens its pty's device (``PtyRadio.paths``) as a serial port. The relay moves bytes at the baud rate's
pace (10 bits a byte, like 8N1) and writes them in random small pieces, so the reader sees frames split across
reads as on a real radio; ``noise_every`` inserts a burst of random bytes every that many pieces. Bounded: the
thread stops when the radio is closed. Counters: ``bytes_relayed``, ``pieces``, ``noise_bytes``.
"""

from __future__ import annotations

import os
import select
import termios
import threading
import time
from typing import Self

import numpy as np


class PtyRadio:
    def __init__(self, baud: int = 57600, *, seed: int = 0, max_piece: int = 23, noise_every: int = 0) -> None:
        self.baud = baud
        self.rng = np.random.default_rng(seed)
        self.max_piece = max_piece
        self.noise_every = noise_every
        self._masters: list[int] = []
        self._slaves: list[int] = []  # held open so a side that reopens its device never sees a hang-up
        self.paths: list[str] = []
        for _ in range(2):
            master, slave = os.openpty()
            self._masters.append(master)
            self._slaves.append(slave)
            self.paths.append(os.ttyname(slave))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pty-radio", daemon=True)
        self.bytes_relayed = 0
        self.pieces = 0
        self.noise_bytes = 0

    def url(self, side: int) -> str:
        return f"serial://{self.paths[side]}:{self.baud}"

    def speeds(self, side: int) -> tuple[int, int]:
        """The (input, output) speed the side's device is set to, as termios constants (``termios.B57600``)."""
        attrs = termios.tcgetattr(self._slaves[side])
        return attrs[4], attrs[5]

    def __enter__(self) -> Self:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        for fd in [*self._masters, *self._slaves]:
            try:
                os.close(fd)
            except OSError:
                pass
        self._masters, self._slaves = [], []

    def _run(self) -> None:
        byte_s = 10.0 / self.baud
        pending: list[bytearray] = [bytearray(), bytearray()]  # to be written to side 1, side 0
        next_free = [time.monotonic(), time.monotonic()]
        while not self._stop.is_set():
            ready, _, _ = select.select(self._masters, [], [], 0.005)
            for fd in ready:
                side = self._masters.index(fd)
                try:
                    pending[side] += os.read(fd, 4096)
                except OSError:
                    pass  # nobody has the device open right now
            now = time.monotonic()
            for side in (0, 1):
                buf = pending[side]
                if not buf or now < next_free[side]:
                    continue
                n = int(self.rng.integers(1, self.max_piece + 1))
                piece = bytes(buf[:n])
                del buf[:n]
                self.pieces += 1
                if self.noise_every and self.pieces % self.noise_every == 0:
                    noise = self.rng.bytes(int(self.rng.integers(1, 12)))
                    self.noise_bytes += len(noise)
                    piece = noise + piece
                try:
                    os.write(self._masters[1 - side], piece)
                except OSError:
                    continue
                self.bytes_relayed += len(piece)
                next_free[side] = max(next_free[side], now) + len(piece) * byte_s
