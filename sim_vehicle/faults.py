"""Link faults: loss, duplication, delay and reordering of datagrams, each direction on its own draw."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_vehicle.errors import SimConfigError


@dataclass(frozen=True, slots=True)
class LinkFaults:
    """Per-datagram fault rates, applied independently to what the vehicle sends and what it receives.

    ``loss`` and ``duplicate`` are probabilities in [0, 1); ``delay_ms`` is a fixed one-way delay;
    ``reorder`` is the probability that a datagram is held back by an extra ``reorder_ms`` (so later datagrams
    overtake it).
    """

    loss: float = 0.0
    duplicate: float = 0.0
    delay_ms: float = 0.0
    reorder: float = 0.0
    reorder_ms: float = 30.0

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            value = float(getattr(self, name))
            if not 0.0 <= value < 1.0:
                raise SimConfigError(name, f"must be a probability in [0, 1), got {value}")
        for name in ("delay_ms", "reorder_ms"):
            value = float(getattr(self, name))
            if not 0.0 <= value <= 10_000.0:
                raise SimConfigError(name, f"must be in [0, 10000] ms, got {value}")

    @property
    def active(self) -> bool:
        return bool(self.loss or self.duplicate or self.delay_ms or self.reorder)


class FaultyChannel:
    """Decides, per datagram, how many copies get through and after what delay (seconds)."""

    def __init__(self, faults: LinkFaults, rng: np.random.Generator | int | None = None) -> None:
        self.faults = faults
        self._rng = np.random.default_rng(rng)
        self.dropped = 0
        self.duplicated = 0

    def deliveries(self) -> list[float]:
        """Delays of the copies to deliver (empty: the datagram is lost)."""
        f = self.faults
        if not f.active:
            return [0.0]
        if f.loss and self._rng.random() < f.loss:
            self.dropped += 1
            return []
        copies = 1
        if f.duplicate and self._rng.random() < f.duplicate:
            copies = 2
            self.duplicated += 1
        out = []
        for _ in range(copies):
            delay = f.delay_ms
            if f.reorder and self._rng.random() < f.reorder:
                delay += f.reorder_ms
            out.append(delay / 1000.0)
        return out
