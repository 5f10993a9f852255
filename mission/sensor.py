"""The drone's noisy target sensor: a false-positive and a false-negative rate."""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.errors import SpecError

# A rate of exactly 0 would make a reading certain (log-odds of +-inf); one tiny floor keeps every update
# finite while still driving the probability to 0 or 1 to within float precision.
_RATE_FLOOR = 1e-300


@dataclass(frozen=True, slots=True)
class SensorModel:
    """``fp_rate`` = P(reads present | no target), ``fn_rate`` = P(reads absent | target); each in [0, 0.5)."""

    fp_rate: float = 0.10
    fn_rate: float = 0.01

    def __post_init__(self) -> None:
        for name in ("fp_rate", "fn_rate"):
            value = getattr(self, name)
            try:
                rate = float(value)
            except (TypeError, ValueError):
                raise SpecError(name, f"must be a number, got {value!r}") from None
            if not math.isfinite(rate) or not 0.0 <= rate < 0.5:
                raise SpecError(name, f"must be in [0, 0.5) (a sensor worse than chance is an error), got {value!r}")
            object.__setattr__(self, name, rate)

    @property
    def log_lr_present(self) -> float:
        """Log-likelihood ratio of a *present* reading: ln((1 - fn) / fp)."""
        return math.log((1.0 - self.fn_rate) / max(self.fp_rate, _RATE_FLOOR))

    @property
    def log_lr_absent(self) -> float:
        """Log-likelihood ratio of an *absent* reading: ln(fn / (1 - fp))."""
        return math.log(max(self.fn_rate, _RATE_FLOOR) / (1.0 - self.fp_rate))
