"""Local windows on large grids: an MDP solved on the cells around an agent, warm-started from last turn's window.

Used by the person's MDP route (:mod:`planner.step`) and the ``"mars"`` drones' legs (:mod:`planner.legs`) on grids
of more than ``PlannerConfig.local_above_cells`` cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.human import Route
from planner.mdp import GridMDP, Solution

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]


@dataclass(frozen=True, eq=False)
class LocalSolution:
    """A solution on a window whose cell (0, 0) is grid cell ``origin``; ``policy`` is ``(rows, cols)``."""

    origin: Cell
    policy: npt.NDArray[np.int64]
    values: FloatArray | None = None


def window(shape: tuple[int, int], center: Cell, radius: int) -> tuple[int, int, int, int]:
    """``(r0, r1, c0, c1)``: the cells within ``radius`` rows and columns of ``center``, clipped to the grid."""
    rows, cols = shape
    return (max(0, center[0] - radius), min(rows, center[0] + radius + 1),
            max(0, center[1] - radius), min(cols, center[1] + radius + 1))


def warm_guess(warm: object, origin: Cell, shape: tuple[int, int], mdp: GridMDP) -> Solution | None:
    """A warm start for a window at ``origin`` from the previous turn's window, shifted (policies are
    translation invariant); cells new to the window start from their first allowed action."""
    if not isinstance(warm, LocalSolution):
        return None
    pol = np.argmax(mdp.allowed, axis=0).reshape(shape)
    r0, c0 = origin
    orow, ocol = warm.origin
    gr0, gr1 = max(r0, orow), min(r0 + shape[0], orow + warm.policy.shape[0])
    gc0, gc1 = max(c0, ocol), min(c0 + shape[1], ocol + warm.policy.shape[1])
    if gr0 < gr1 and gc0 < gc1:
        pol[gr0 - r0:gr1 - r0, gc0 - c0:gc1 - c0] = warm.policy[gr0 - orow:gr1 - orow, gc0 - ocol:gc1 - ocol]
    values = np.zeros(shape, dtype=mdp.reward.dtype)
    if warm.values is not None and gr0 < gr1 and gc0 < gc1:
        old = np.asarray(warm.values).reshape(warm.policy.shape)
        values[gr0 - r0:gr1 - r0, gc0 - c0:gc1 - c0] = old[gr0 - orow:gr1 - orow, gc0 - ocol:gc1 - ocol]
    return Solution(values=values.ravel(), policy=pol.ravel(), iterations=0, sweeps=0)


def shift_route(route: Route, dr: int, dc: int) -> Route:
    return Route(start=(route.start[0] + dr, route.start[1] + dc), actions=route.actions,
                 path=tuple((r + dr, c + dc) for r, c in route.path))


__all__ = ["LocalSolution", "shift_route", "warm_guess", "window"]
