"""A full drone survey path over a grid (for ``mars plan``): a lawnmower, the MARS robot MDP, or a random walk."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mission.belief import posterior
from mission.sensor import SensorModel
from planner.baselines import lawnmower_path, random_leg
from planner.config import PlannerConfig
from planner.errors import PlanningError
from planner.mdp import Solution
from planner.robot import best_leg, cell_reward_mdp, information_gain, solve

Cell = tuple[int, int]
METHODS = ("lawnmower", "mars", "random")


def coverage_path(shape: tuple[int, int], start: Cell, *, method: str = "lawnmower",
                  pmf: npt.ArrayLike | None = None, n_cells: int | None = None,
                  rng: np.random.Generator | int | None = None, config: PlannerConfig | None = None,
                  sensor: SensorModel | None = None) -> list[Cell]:
    """The cells a drone flies from ``start`` (not included), one N/S/E/W step apart.

    - ``"lawnmower"``: boustrophedon along rows from the nearest corner, every cell once;
    - ``"mars"``: repeatedly the robot MDP's leg (``config.cells_per_leg`` cells) on ``pmf`` (``(rows, cols)``,
      uniform 0.5 when None), each cell read updating the PMF as if it read negative, until every cell was
      visited or ``n_cells`` cells were flown;
    - ``"random"``: a random walk of ``n_cells`` cells (default ``rows * cols``), ``rng`` seeded.
    """
    rows, cols = shape
    if rows < 1 or cols < 1:
        raise PlanningError(f"an empty grid {shape}")
    if not (0 <= start[0] < rows and 0 <= start[1] < cols):
        raise PlanningError(f"start {start} is outside the {rows}x{cols} grid")
    limit = n_cells if n_cells is not None else None
    if method == "lawnmower":
        path = lawnmower_path(shape, start)
        return path if limit is None else path[:limit]
    if method == "random":
        gen = np.random.default_rng(rng)
        return list(random_leg(shape, start, rows * cols if limit is None else limit, gen))
    if method != "mars":
        raise PlanningError(f"unknown coverage method {method!r}; expected one of {', '.join(METHODS)}")
    cfg = config or PlannerConfig()
    sens = sensor or SensorModel()
    p = np.full(shape, 0.5) if pmf is None else np.array(pmf, dtype=np.float64)
    if p.shape != shape:
        raise PlanningError(f"pmf has shape {p.shape}, expected {shape}")
    visited = np.zeros(shape, dtype=bool)
    visited[start] = True
    p[start] = posterior(p[start], False, sens)
    here = start
    out: list[Cell] = []
    cap = limit if limit is not None else 4 * rows * cols
    sol: Solution | None = None
    while len(out) < cap and not visited.all():
        value = information_gain(p, sens.fp_rate, sens.fn_rate)
        value[visited] *= 0.1  # cover first: a visited cell is worth little until the rest is seen
        sol = solve(cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype), solver=cfg.solver, warm=sol, tol=cfg.tol)
        leg = best_leg(value, sol.values.reshape(shape), here, cfg.cells_per_leg, cfg.leg_gamma)
        if not leg:
            break
        for cell in leg:
            if len(out) >= cap:
                break
            out.append(cell)
            visited[cell] = True
            p[cell] = posterior(p[cell], False, sens)
            here = cell
    return out
