"""The environment of a simulated mission: its scenario's ground truth and noisy sensor, and nothing else.

It is passive (it answers, it never acts) and it is the only reader of the truth: the turn, the action rules,
the simulated live drones and the simulated vehicles ask it; nobody else looks at where the targets are.

Noise is counter-based: reading number ``index`` of a mission (0 for its first reading, whoever made it) draws
``u = splitmix64(seed, index) / 2**64`` and reads *present* iff ``u >= fn_rate`` on a target, ``u < fp_rate``
elsewhere. So the evaluator, the service and a replay of either draw the same noise for the same reading, in
whatever order and batches the readings are stored.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from typing import Literal, TypeVar

from mission.scenario import Cell, Scenario
from mission.sensor import SensorModel

_MASK = (1 << 64) - 1
T = TypeVar("T")


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def uniform(seed: int, index: int) -> float:
    """A uniform draw in ``[0, 1)`` that depends only on ``(seed, index)``."""
    return _splitmix64(_splitmix64(seed & _MASK) ^ (index & _MASK)) / float(1 << 64)


def mission_seed(mission_id: str) -> int:
    """The noise seed of a mission whose scenario names none."""
    return zlib.crc32(mission_id.encode())


class Environment:
    """The truth of ``scenario`` and its sensor; ``seed`` drives the noise (see the module docstring)."""

    __slots__ = ("_scenario", "_targets", "seed")

    def __init__(self, scenario: Scenario, *, seed: int) -> None:
        self._scenario = scenario
        self._targets = frozenset(scenario.targets)
        self.seed = int(seed)

    @classmethod
    def of_mission(cls, mission_id: str, scenario: Scenario) -> Environment:
        """A mission's environment: the scenario's ``noise_seed``, else one derived from the mission id."""
        seed = scenario.noise_seed if scenario.noise_seed is not None else mission_seed(mission_id)
        return cls(scenario, seed=seed)

    @property
    def sensor(self) -> SensorModel:
        """The sensor's error rates (known to everyone: the belief uses them too)."""
        return self._scenario.sensor

    def present(self, row: int, col: int, u: float) -> bool:
        """A reading of cell ``(row, col)`` for the uniform draw ``u`` in ``[0, 1)``."""
        sensor = self._scenario.sensor
        return u >= sensor.fn_rate if (row, col) in self._targets else u < sensor.fp_rate

    def read(self, row: int, col: int, index: int) -> bool:
        """Reading number ``index`` of the mission, of cell ``(row, col)``: True means "present"."""
        return self.present(row, col, uniform(self.seed, index))

    def outcome(self, row: int, col: int) -> Literal["target", "empty"]:
        """What the person finds when acting on ``(row, col)``."""
        return "target" if (row, col) in self._targets else "empty"

    def detonates(self, row: int, col: int) -> bool:
        """Whether leaving ``(row, col)`` unresolved sets a target off."""
        return (row, col) in self._targets

    def score(self, scorer: Callable[[Cell, Sequence[Cell]], T]) -> T:
        """``scorer(person_start, targets)``: how an evaluation compares a round with the truth (the oracle)."""
        return scorer(self._scenario.person_start, tuple(sorted(self._targets)))
