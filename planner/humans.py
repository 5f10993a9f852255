"""The simulated person of `mars eval`, `mars demo` and the benchmarks, on plain arrays (what a headset shows).

``compliant[:C]`` follows the recommendation with probability ``C`` (else takes a random legal action),
``greedy`` ignores the arrows and walks to the best cell of the PMF, ``random`` takes a random legal action.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from mission.events import DIRECTIONS
from mission.rules import legal_actions
from planner.baselines import walk_to
from planner.errors import ConfigError
from planner.reach import reachable

Cell = tuple[int, int]
Kind = Literal["compliant", "greedy", "random"]
_STEP_NAME = {delta: name for name, delta in DIRECTIONS.items()}
#: the greedy person's discount per cell of walking: a cell ``d`` steps away is worth ``p * GREEDY_DISCOUNT**d``
GREEDY_DISCOUNT = 0.9


@dataclass(frozen=True, slots=True)
class SimulatedPerson:
    """``kind`` "compliant" (with ``compliance`` in [0, 1]), "greedy" or "random"; see the module docstring."""

    kind: Kind
    compliance: float = 1.0

    @classmethod
    def parse(cls, text: str) -> SimulatedPerson:
        """``compliant``, ``compliant:C``, ``greedy`` or ``random``; raises :class:`ConfigError` ("human")."""
        name, _, arg = text.partition(":")
        if name == "compliant":
            try:
                c = float(arg) if arg else 1.0
            except ValueError:
                raise ConfigError("human", f"compliance must be a number in [0, 1], got {arg!r}") from None
            if not 0.0 <= c <= 1.0:
                raise ConfigError("human", f"compliance must be in [0, 1], got {arg}")
            return cls("compliant", c)
        if name in ("greedy", "random") and not arg:
            return cls("greedy" if name == "greedy" else "random")
        raise ConfigError("human", f"expected compliant[:C], greedy or random, got {text!r}")

    @property
    def label(self) -> str:
        return f"compliant:{self.compliance:g}" if self.kind == "compliant" else self.kind

    def choose(self, pmf: npt.ArrayLike, resolved: npt.ArrayLike, here: Cell, recommended: str | None,
               rng: np.random.Generator, *, walls: npt.ArrayLike | None = None) -> str:
        """The next action ("N", "S", "E", "W" or "act"), always one the rules accept.

        ``pmf``, ``resolved`` and ``walls`` (cells nobody may enter, none when omitted) are ``(rows, cols)``;
        ``here`` the person's cell; ``recommended`` the action the guidance shows (``None`` when it shows none).
        """
        valid = legal_actions(resolved, here, walls=walls)
        if self.kind == "compliant":
            if recommended in valid and rng.random() < self.compliance:
                return str(recommended)
            return valid[int(rng.integers(len(valid)))]
        if self.kind == "greedy":
            return greedy_action(np.asarray(pmf, dtype=np.float64), np.asarray(resolved, dtype=bool), here,
                                 walls=None if walls is None else np.asarray(walls, dtype=bool))
        return valid[int(rng.integers(len(valid)))]


def greedy_action(pmf: npt.NDArray[np.float64], resolved: npt.NDArray[np.bool_], here: Cell, *,
                  walls: npt.NDArray[np.bool_] | None = None) -> str:
    """Walk (around ``walls``) to the reachable unresolved cell with the best ``p * GREEDY_DISCOUNT**distance``
    (the own cell included) and act there; with nothing left to walk to, act here or step away."""
    rr, cc = np.indices(pmf.shape)
    dist = np.abs(rr - here[0]) + np.abs(cc - here[1])
    score = np.where(resolved, -1.0, pmf * GREEDY_DISCOUNT ** dist)
    if walls is not None:
        score = np.where(reachable(walls, here), score, -2.0)
    flat = int(np.argmax(score))
    goal = (flat // pmf.shape[1], flat % pmf.shape[1])
    if goal == here or score[goal] < 0:
        if not resolved[here]:
            return "act"
        valid = legal_actions(resolved, here, walls=walls)
        return "S" if "S" in valid else valid[0]
    nxt = walk_to(here, goal, walls)[0]
    return _STEP_NAME[(nxt[0] - here[0], nxt[1] - here[1])]
