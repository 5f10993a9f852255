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
from planner.reach import unreachable
from planner.robot import best_leg, cell_reward_mdp, information_gain, solve

Cell = tuple[int, int]
BoolArray = npt.NDArray[np.bool_]
METHODS = ("lawnmower", "mars", "random")
#: Beyond this many cells the "mars" survey plans each leg on a window around the drone (radius below), and
#: flies straight to the nearest unvisited cell when its window is all visited.
WINDOW_ABOVE_CELLS = 32 * 32
WINDOW_RADIUS = 12


#: ... and follows one window solve for this many legs (the immediate values updated after each leg, the solved
#: values as the tail) before solving again, warm-started from the previous window's policy, shifted.
LEGS_PER_SOLVE = 4
#: ... and values every unvisited cell at least this (bits), so cells the prior calls nearly certain get covered too
COVER_FLOOR = 0.05


def _window_legs(p: npt.NDArray[np.float64], visited: npt.NDArray[np.bool_], here: Cell, cfg: PlannerConfig,
                 sens: SensorModel, warm: tuple[Cell, npt.NDArray[np.int64]] | None, walls: BoolArray | None,
                 ) -> tuple[list[Cell], tuple[Cell, npt.NDArray[np.int64]] | None]:
    """Up to ``LEGS_PER_SOLVE`` legs from one solve on the window around ``here``; marks them visited and read
    (negative) in ``visited`` and ``p``. Returns the cells and the window's ``(origin, policy)``."""
    rows, cols = p.shape
    r0, r1 = max(0, here[0] - WINDOW_RADIUS), min(rows, here[0] + WINDOW_RADIUS + 1)
    c0, c1 = max(0, here[1] - WINDOW_RADIUS), min(cols, here[1] + WINDOW_RADIUS + 1)
    seen = visited[r0:r1, c0:c1]
    if seen.all():  # nothing new nearby: head for the nearest unvisited cell
        rr, cc = np.nonzero(~visited)
        k = int(np.argmin(np.abs(rr - here[0]) + np.abs(cc - here[1])))
        leg = walk_to(here, (int(rr[k]), int(cc[k])), walls)[: cfg.cells_per_leg]
        _read(p, visited, leg, sens)
        return leg, warm
    value = _value(p[r0:r1, c0:c1], seen, sens, floor=COVER_FLOOR)
    sub_walls = walls[r0:r1, c0:c1] if walls is not None else None
    mdp = cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype, walls=sub_walls)
    guess = None
    if warm is not None:  # policies are translation invariant: shift the previous window's onto this one
        (orow, ocol), old = warm
        pol = np.argmax(mdp.allowed, axis=0).reshape(value.shape)
        gr0, gr1 = max(r0, orow), min(r1, orow + old.shape[0])
        gc0, gc1 = max(c0, ocol), min(c1, ocol + old.shape[1])
        if gr0 < gr1 and gc0 < gc1:
            pol[gr0 - r0:gr1 - r0, gc0 - c0:gc1 - c0] = old[gr0 - orow:gr1 - orow, gc0 - ocol:gc1 - ocol]
        guess = Solution(values=np.zeros(value.size, dtype=mdp.reward.dtype), policy=pol.ravel(), iterations=0,
                         sweeps=0)
    sol = solve(mdp, solver=cfg.solver, warm=guess, tol=cfg.tol)
    tail = sol.values.reshape(value.shape)
    out: list[Cell] = []
    pos = (here[0] - r0, here[1] - c0)
    for i in range(LEGS_PER_SOLVE):
        if i:  # the readings of the previous legs, the same tail
            value = _value(p[r0:r1, c0:c1], visited[r0:r1, c0:c1], sens, floor=COVER_FLOOR)
            if visited[r0:r1, c0:c1].all():
                break
        leg = [(r + r0, c + c0) for r, c in best_leg(value, tail, pos, cfg.cells_per_leg, cfg.leg_gamma,
                                                      walls=sub_walls)]
        if not leg:
            break
        _read(p, visited, leg, sens)
        out.extend(leg)
        pos = (leg[-1][0] - r0, leg[-1][1] - c0)
    return out, ((r0, c0), sol.policy.reshape(value.shape))


def _value(p: npt.NDArray[np.float64], visited: npt.NDArray[np.bool_], sens: SensorModel, *,
           floor: float = 0.0) -> npt.NDArray[np.floating]:
    value = information_gain(p, sens.fp_rate, sens.fn_rate)
    value[visited] *= 0.1  # cover first: a visited cell is worth little until the rest is seen
    if floor:  # every unvisited cell is worth visiting, even one the prior calls nearly certain
        value[~visited] = np.maximum(value[~visited], floor)
    return value


def _read(p: npt.NDArray[np.float64], visited: npt.NDArray[np.bool_], cells: list[Cell], sens: SensorModel) -> None:
    for cell in cells:
        visited[cell] = True
        p[cell] = posterior(p[cell], False, sens)


def coverage_path(shape: tuple[int, int], start: Cell, *, method: str = "lawnmower",
                  pmf: npt.ArrayLike | None = None, n_cells: int | None = None,
                  rng: np.random.Generator | int | None = None, config: PlannerConfig | None = None,
                  sensor: SensorModel | None = None, walls: BoolArray | None = None) -> list[Cell]:
    """The cells a drone flies from ``start`` (not included), one N/S/E/W step apart.

    ``walls`` ``(rows, cols)`` (outside the area, no-go) are never entered; every method covers only the open
    cells ``start`` can reach (:func:`planner.reach.unreachable` names the others) and ends when those are done.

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
    if walls is not None:
        walls = np.asarray(walls, dtype=np.bool_)
        if walls.shape != shape:
            raise PlanningError(f"walls have shape {walls.shape}, expected {shape}")
        if walls[start]:
            raise PlanningError(f"start {start} is outside the search area or in a no-go zone")
        if not walls.any():
            walls = None
    limit = n_cells if n_cells is not None else None
    if method == "lawnmower":
        path = lawnmower_path(shape, start, walls=walls)
        return path if limit is None else path[:limit]
    if method == "random":
        gen = np.random.default_rng(rng)
        return list(random_leg(shape, start, rows * cols if limit is None else limit, gen, walls=walls))
    if method != "mars":
        raise PlanningError(f"unknown coverage method {method!r}; expected one of {', '.join(METHODS)}")
    cfg = config or PlannerConfig()
    sens = sensor or SensorModel()
    p = np.full(shape, 0.5) if pmf is None else np.array(pmf, dtype=np.float64)
    if p.shape != shape:
        raise PlanningError(f"pmf has shape {p.shape}, expected {shape}")
    visited = np.zeros(shape, dtype=bool) if walls is None else walls | unreachable(walls, start)
    visited[start] = True
    p[start] = posterior(p[start], False, sens)
    here = start
    out: list[Cell] = []
    cap = limit if limit is not None else 4 * rows * cols
    sol: Solution | None = None
    windowed = rows * cols > WINDOW_ABOVE_CELLS
    warm: tuple[Cell, npt.NDArray[np.int64]] | None = None
    while len(out) < cap and not visited.all():
        if windowed:
            cells, warm = _window_legs(p, visited, here, cfg, sens, warm, walls)
            if not cells:
                break
            out.extend(cells[: cap - len(out)])
            here = out[-1]
            continue
        value = _value(p, visited, sens)
        sol = solve(cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype, walls=walls), solver=cfg.solver,
                    warm=sol, tol=cfg.tol)
        leg = best_leg(value, sol.values.reshape(shape), here, cfg.cells_per_leg, cfg.leg_gamma, walls=walls)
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
