"""The per-cell target probability (the PMF) and its Bayes updates.

Each cell holds an independent Bernoulli belief "a target is here". The belief is stored exactly: the prior
log-odds of every cell plus integer counts of *present* and *absent* readings, so the posterior

    logit p = logit p0 + n_present * ln((1 - fn) / fp) + n_absent * ln(fn / (1 - fp))

does not depend on the order of readings, stays finite after any number of them, and replays bit-identically.
Resolved cells (the person acted there, or a target detonated) have probability 0.

Arrays are ``(rows, cols)``; probabilities are float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt
from scipy.special import expit, logit

from mission.errors import OutsideGridError, SpecError
from mission.sensor import SensorModel

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def posterior(prior: npt.ArrayLike, present: npt.ArrayLike, sensor: SensorModel) -> FloatArray:
    """Closed-form posterior after one reading: for *present*, p(1-fn) / (p(1-fn) + (1-p)fp)."""
    p = np.asarray(prior, dtype=np.float64)
    hit = np.asarray(present, dtype=bool)
    fp, fn = sensor.fp_rate, sensor.fn_rate
    like_t = np.where(hit, 1.0 - fn, fn)
    like_f = np.where(hit, fp, 1.0 - fp)
    num = p * like_t
    den = num + (1.0 - p) * like_f
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, num / np.where(den > 0, den, 1.0), p)
    return np.asarray(out, dtype=np.float64)


def binary_entropy_bits(p: npt.ArrayLike) -> FloatArray:
    """H(p) = -p log2 p - (1-p) log2 (1-p), elementwise, with H(0) = H(1) = 0."""
    q = np.clip(np.asarray(p, dtype=np.float64), 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -(np.where(q > 0, q * np.log2(q), 0.0) + np.where(q < 1, (1 - q) * np.log2(1 - q), 0.0))
    return np.asarray(h, dtype=np.float64)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Belief:
    """Immutable belief over a grid. Every update returns a new :class:`Belief`.

    Attributes (arrays of shape ``(rows, cols)``, read-only):
        sensor: the sensor model the readings are weighed with.
        prior_logodds: float64 prior log-odds per cell.
        n_present, n_absent: int64 counts of present/absent readings per cell.
        resolved: bool, True where the cell was acted on (or detonated) and is known empty now.
    """

    sensor: SensorModel
    prior_logodds: FloatArray
    n_present: IntArray
    n_absent: IntArray
    resolved: BoolArray

    # -- construction ---------------------------------------------------------------------------------------
    @classmethod
    def uniform(cls, shape: tuple[int, int], expected_targets: float, sensor: SensorModel, *,
                walls: BoolArray | None = None) -> Belief:
        """Every open cell at ``expected_targets / open cells``; ``walls`` ``(rows, cols)`` (outside the area or
        no-go) hold no mass: they start resolved, at probability 0."""
        rows, cols = shape
        open_ = np.ones(shape, dtype=bool) if walls is None else ~np.asarray(walls, dtype=bool)
        n = int(open_.sum())
        if not np.isfinite(expected_targets) or not 0 < expected_targets < n:
            raise SpecError("expected_targets", f"must be in (0, {n}) for {n} open cells of a {rows}x{cols} grid, "
                                                f"got {expected_targets!r}")
        return cls.from_prior(np.where(open_, expected_targets / n, 0.5), sensor, walls=walls)

    @classmethod
    def from_prior(cls, prior: npt.ArrayLike, sensor: SensorModel, *, walls: BoolArray | None = None) -> Belief:
        """From an explicit ``(rows, cols)`` grid of probabilities, each in (0, 1) off ``walls`` (cells there are
        resolved from the start, whatever their value)."""
        p = np.array(prior, dtype=np.float64)
        if p.ndim != 2 or 0 in p.shape:
            raise SpecError("prior", f"must be a non-empty 2-D grid, got shape {p.shape}")
        wall = np.zeros(p.shape, dtype=bool) if walls is None else np.array(walls, dtype=bool)
        if wall.shape != p.shape:
            raise SpecError("prior", f"walls of shape {wall.shape} do not fit the prior's {p.shape}")
        p = np.where(wall, 0.5, p)
        if not np.all(np.isfinite(p)) or np.any(p <= 0) or np.any(p >= 1):
            raise SpecError("prior", "every cell must be a probability strictly between 0 and 1")
        zeros = np.zeros(p.shape, dtype=np.int64)
        return cls(
            sensor=sensor,
            prior_logodds=_readonly(logit(p)),
            n_present=_readonly(zeros),
            n_absent=_readonly(zeros.copy()),
            resolved=_readonly(wall),
        )

    @property
    def shape(self) -> tuple[int, int]:
        r, c = self.prior_logodds.shape
        return (int(r), int(c))

    # -- queries ---------------------------------------------------------------------------------------------
    @cached_property
    def _logodds(self) -> FloatArray:
        s = self.sensor
        lo = self.prior_logodds + self.n_present * s.log_lr_present + self.n_absent * s.log_lr_absent
        return _readonly(np.where(self.resolved, -np.inf, lo))

    @cached_property
    def _pmf(self) -> FloatArray:
        return _readonly(np.asarray(expit(self._logodds), dtype=np.float64))

    def logodds(self) -> FloatArray:
        """Posterior log-odds, ``(rows, cols)`` read-only; ``-inf`` on resolved cells."""
        return self._logodds

    def pmf(self) -> FloatArray:
        """Posterior probability of a target per cell, ``(rows, cols)`` float64 in [0, 1], read-only."""
        return self._pmf

    def expected_targets(self) -> float:
        """Sum of the PMF: the expected number of targets still unresolved."""
        return float(self._pmf.sum())

    def entropy_bits(self) -> float:
        """Total entropy of the independent per-cell beliefs, in bits."""
        return float(binary_entropy_bits(self._pmf).sum())

    # -- updates ---------------------------------------------------------------------------------------------
    def _check_cells(self, rows: IntArray, cols: IntArray) -> None:
        r, c = self.shape
        if rows.size and (rows.min() < 0 or rows.max() >= r or cols.min() < 0 or cols.max() >= c):
            raise OutsideGridError(f"reading outside the {r}x{c} grid")

    def update(self, rows: npt.ArrayLike, cols: npt.ArrayLike, present: npt.ArrayLike) -> Belief:
        """Fold in a batch of readings (vectorized; repeated cells count repeatedly). Resolved cells ignore them."""
        rr = np.atleast_1d(np.asarray(rows, dtype=np.int64))
        cc = np.atleast_1d(np.asarray(cols, dtype=np.int64))
        hit = np.broadcast_to(np.atleast_1d(np.asarray(present, dtype=bool)), rr.shape)
        if rr.shape != cc.shape:
            raise SpecError("cols", f"rows and cols differ in shape: {rr.shape} vs {cc.shape}")
        self._check_cells(rr, cc)
        flat = rr * self.shape[1] + cc
        n = self.shape[0] * self.shape[1]
        add_p = np.bincount(flat[hit], minlength=n).reshape(self.shape)
        add_a = np.bincount(flat[~hit], minlength=n).reshape(self.shape)
        return Belief(
            sensor=self.sensor,
            prior_logodds=self.prior_logodds,
            n_present=_readonly(self.n_present + add_p),
            n_absent=_readonly(self.n_absent + add_a),
            resolved=self.resolved,
        )

    def resolve(self, row: int, col: int) -> Belief:
        """The cell is known to hold no (further) target: its probability becomes 0."""
        self._check_cells(np.array([row]), np.array([col]))
        res = self.resolved.copy()
        res[row, col] = True
        return Belief(self.sensor, self.prior_logodds, self.n_present, self.n_absent, _readonly(res))

    def contradicts(self, row: int, col: int, present: bool) -> bool:
        """A reading the sensor model calls impossible: with fp = fn = 0 each reading is a proof, and this one
        proves the opposite of an earlier one on the same unresolved cell. Counting both would cancel them out
        (the cell silently back at its prior), so the caller flags it instead."""
        r, c = self.shape
        if not (isinstance(row, int) and isinstance(col, int)) or not (0 <= row < r and 0 <= col < c):
            return False  # not a cell: the reducer refuses the reading with its own error
        if self.resolved[row, col]:
            return False
        if self.sensor.fp_rate != 0.0 or self.sensor.fn_rate != 0.0:
            return False
        return bool(self.n_absent[row, col] > 0) if present else bool(self.n_present[row, col] > 0)

    def same_as(self, other: Belief) -> bool:
        """Bit-identical beliefs."""
        return (
            self.shape == other.shape
            and self.sensor == other.sensor
            and np.array_equal(self.prior_logodds, other.prior_logodds)
            and np.array_equal(self.n_present, other.n_present)
            and np.array_equal(self.n_absent, other.n_absent)
            and np.array_equal(self.resolved, other.resolved)
        )
