"""A full drone survey path over a grid (for ``mars plan``): a lawnmower, the MARS robot MDP, or a random walk."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mission.belief import posterior
from mission.sensor import SensorModel
from planner.baselines import lawnmower_path, random_leg, walk_to
from planner.config import PlannerConfig
from planner.errors import PlanningError
from planner.mdp import Solution
from planner.robot import best_leg, cell_reward_mdp, information_gain, solve

Cell = tuple[int, int]
METHODS = ("lawnmower", "mars", "random")
#: Beyond this many cells the "mars" survey plans each leg on a window around the drone (radius below), and
#: flies straight to the nearest unvisited cell when its window is all visited.
WINDOW_ABOVE_CELLS = 32 * 32
WINDOW_RADIUS = 12


def _window_leg(p: npt.NDArray[np.float64], visited: npt.NDArray[np.bool_], here: Cell, cfg: PlannerConfig,
                sens: SensorModel) -> tuple[Cell, ...]:
    rows, cols = p.shape
    r0, r1 = max(0, here[0] - WINDOW_RADIUS), min(rows, here[0] + WINDOW_RADIUS + 1)
    c0, c1 = max(0, here[1] - WINDOW_RADIUS), min(cols, here[1] + WINDOW_RADIUS + 1)
    seen = visited[r0:r1, c0:c1]
    if seen.all():  # nothing new nearby: head for the nearest unvisited cell
        rr, cc = np.nonzero(~visited)
        k = int(np.argmin(np.abs(rr - here[0]) + np.abs(cc - here[1])))
        return tuple(walk_to(here, (int(rr[k]), int(cc[k])))[: cfg.cells_per_leg])
    value = information_gain(p[r0:r1, c0:c1], sens.fp_rate, sens.fn_rate)
    value[seen] *= 0.1
    sol = solve(cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype), solver=cfg.solver, tol=cfg.tol)
    leg = best_leg(value, sol.values.reshape(value.shape), (here[0] - r0, here[1] - c0), cfg.cells_per_leg,
                   cfg.leg_gamma)
    return tuple((r + r0, c + c0) for r, c in leg)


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
    windowed = rows * cols > WINDOW_ABOVE_CELLS
    while len(out) < cap and not visited.all():
        if windowed:
            leg = _window_leg(p, visited, here, cfg, sens)
        else:
            value = information_gain(p, sens.fp_rate, sens.fn_rate)
            value[visited] *= 0.1  # cover first: a visited cell is worth little until the rest is seen
            sol = solve(cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype), solver=cfg.solver, warm=sol,
                        tol=cfg.tol)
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
