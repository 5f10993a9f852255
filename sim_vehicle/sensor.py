"""The simulated vehicle's noisy target sensor, and which cells it reads.

The truth is the scenario's, read only through its :class:`mission.environment.Environment`: the sensor draws
its own noise and asks the environment what a reading with that draw is. A :class:`PassTracker` turns the stream of positions into readings: a cell is read once each
time the vehicle enters it at survey altitude (within ``alt_tol_m``); hovering in a cell reads nothing more,
leaving and coming back reads it again. :class:`DetectionOutbox` keeps each reading until it is acknowledged
and says when to resend it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.environment import Environment
from mission.grid import Grid


@dataclass(frozen=True, slots=True)
class SensorReading:
    """One sensor reading of one cell. ``confidence`` in [0, 1]; ``alt_m`` above mean sea level."""

    seq: int
    t_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    row: int
    col: int
    present: bool
    confidence: float


class NoisySensor:
    """Reads a cell: a target is missed with ``fn_rate``, an empty cell reads present with ``fp_rate``.

    ``confidence`` is the reliability of the kind of reading made: ``1 - fp_rate`` for *present* (how often a
    present reading is not a false alarm over an empty cell) and ``1 - fn_rate`` for *absent*.
    """

    def __init__(self, environment: Environment, *, rng: np.random.Generator | int | None = None) -> None:
        self.environment = environment
        self.fp_rate = environment.sensor.fp_rate
        self.fn_rate = environment.sensor.fn_rate
        self._rng = np.random.default_rng(rng)

    def read(self, row: int, col: int) -> tuple[bool, float]:
        """``(present, confidence)`` for one reading of cell ``(row, col)``."""
        present = self.environment.present(row, col, float(self._rng.random()))
        return present, (1.0 - self.fp_rate) if present else (1.0 - self.fn_rate)


class PassTracker:
    """Decides which cells are read as the vehicle moves (one reading per cell per pass).

    It is asked at every physics step (40 a tick per vehicle at 100x); the cell of the last position asked is
    kept, so a vehicle hovering on its waypoint (between two legs, most of a live mission) costs no projection.
    """

    def __init__(self, grid: Grid, *, survey_alt_m: float, alt_tol_m: float) -> None:
        self.grid = grid
        self.survey_alt_m = float(survey_alt_m)
        self.alt_tol_m = float(alt_tol_m)
        self._cell: tuple[int, int] | None = None
        self._at: tuple[float, float] | None = None  # the last position looked up, and its cell
        self._at_cell: tuple[int, int] | None = None

    def reset(self) -> None:
        self._cell = None

    def update(self, lat_deg: float, lon_deg: float, rel_alt_m: float, *, sensing: bool) -> tuple[int, int] | None:
        """The cell to read now, or ``None``. ``rel_alt_m`` is the height above home (the survey reference)."""
        if not sensing or abs(rel_alt_m - self.survey_alt_m) > self.alt_tol_m:
            self._cell = None
            return None
        if self._at != (lat_deg, lon_deg):
            self._at, self._at_cell = (lat_deg, lon_deg), self.grid.cell_of(lat_deg, lon_deg)
        cell = self._at_cell
        if cell == self._cell:
            return None
        self._cell = cell
        return cell


@dataclass(slots=True)
class _Pending:
    reading: SensorReading
    next_send_s: float
    sends: int


class DetectionOutbox:
    """Readings waiting for a ``MARS_DETECTION_ACK``.

    A reading is resent after ``resend_s`` (sim time), the interval doubling on each resend up to
    ``max_interval_s``, until it is acknowledged: a long link outage delays readings but loses none. At most
    ``capacity`` are outstanding (beyond that the oldest is dropped and counted); ``max_sends`` (default: no
    limit) gives up on a reading after that many sends. No resend comes sooner than ``min_interval_s`` after the
    last send (the fleet sets it to a fixed wall time at its speedup: a radio does not resend faster because the
    flight is simulated fast).
    """

    def __init__(self, *, resend_s: float = 0.5, max_sends: int | None = None, capacity: int = 4096,
                 max_interval_s: float = 4.0, min_interval_s: float = 0.0) -> None:
        self.resend_s = resend_s
        self.max_interval_s = max(max_interval_s, resend_s)
        self.min_interval_s = min_interval_s
        self.max_sends = max_sends
        self.capacity = capacity
        self._pending: dict[int, _Pending] = {}
        self.next_seq = 0
        self.dropped = 0

    def __len__(self) -> int:
        return len(self._pending)

    def new_seq(self) -> int:
        seq = self.next_seq
        self.next_seq = (self.next_seq + 1) % 2**32
        return seq

    def add(self, reading: SensorReading, now_s: float) -> None:
        """Queue a reading; it is due at once."""
        if len(self._pending) >= self.capacity:
            oldest = next(iter(self._pending))
            del self._pending[oldest]
            self.dropped += 1
        self._pending[reading.seq] = _Pending(reading, now_s, 0)

    def ack(self, seq: int) -> bool:
        """Drop an acknowledged reading; False when it was not pending (a duplicate ACK)."""
        return self._pending.pop(seq, None) is not None

    def due(self, now_s: float) -> list[SensorReading]:
        """Readings to (re)send now; each call counts as a send."""
        out: list[SensorReading] = []
        for seq in list(self._pending):
            p = self._pending[seq]
            if now_s + 1e-9 < p.next_send_s:
                continue
            if self.max_sends is not None and p.sends >= self.max_sends:
                del self._pending[seq]
                self.dropped += 1
                continue
            p.sends += 1
            backoff = self.resend_s * 2.0 ** max(0, min(p.sends - 1, 16))
            p.next_send_s = now_s + max(min(backoff, self.max_interval_s), self.min_interval_s)
            out.append(p.reading)
        return out

    def clear(self) -> None:
        self._pending.clear()
