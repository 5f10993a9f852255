"""The person's MDP (paper eqs. 2-5) and the rollout of its policy up to and including the first act.

States are the cells (row-major); actions ``N, S, E, W, act`` (index 4 = act, terminal). Rewards in expectation over
``is_goal`` (``p = pmf(s)``, ``p' = pmf(s')``):

- ``"mars-paper"``, eqs. 3 and 5 with ``penalty = 1 - alpha * goals_left``:
  move ``(1 - p)(p' - penalty) + p (p' - penalty - beta) = p' - penalty - beta p``; act ``beta p - penalty``.
- ``"mars"``: the same structure with the detonation cost and the act reward apart, and a constant step cost
  (the paper's penalty changes sign with ``goals_left``; see docs/planner.md):
  move ``explore * p' - step - detonation * p``; act ``act_reward * p - false_act_cost * (1 - p) - step``.

In both, acting on a resolved cell (already acted on, detonated, or walked off safely) is not allowed: with a
positive penalty it would beat moving and loop forever (PLANNER-NOTES 2).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.config import PlannerConfig
from planner.mdp import (
    ACT,
    MOVE_DELTAS,
    MOVES,
    GridMDP,
    Solution,
    move_table,
    policy_iteration,
    value_iteration,
)

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
BoolArray = npt.NDArray[np.bool_]
ACTIONS: tuple[str, ...] = (*MOVES, ACT)
ACT_INDEX = 4


def paper_penalty(alpha: float, goals_left: float) -> float:
    """``penalty = 1 - alpha * goals_left`` (eq. 2)."""
    return 1.0 - alpha * goals_left


def human_rewards(pmf: FloatArray, *, config: PlannerConfig, goals_left: float) -> tuple[FloatArray, FloatArray]:
    """``(move, act)``: ``move`` ``(4, n)`` by move action and state, ``act`` ``(n,)``, for ``config.variant``."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    nxt, _ = move_table(shape)
    p = np.asarray(pmf, dtype=np.float64).ravel()
    if config.variant == "mars-paper":
        pen = paper_penalty(config.human_alpha, goals_left)
        move = p[nxt] - pen - config.human_beta * p[None, :]
        act = config.human_beta * p - pen
    else:
        move = config.explore_weight * p[nxt] - config.step_cost - config.detonation_cost * p[None, :]
        act = config.act_reward * p - config.false_act_cost * (1.0 - p) - config.step_cost
    return move, act


def human_mdp(pmf: FloatArray, resolved: BoolArray, *, config: PlannerConfig, goals_left: float,
              walls: BoolArray | None = None) -> GridMDP:
    """The person's MDP on ``pmf`` ``(rows, cols)``; ``resolved`` ``(rows, cols)`` forbids acting there, ``walls``
    ``(rows, cols)`` (outside the area, no-go) forbids walking there."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    nxt, ok = move_table(shape, walls)
    move, act = human_rewards(pmf, config=config, goals_left=goals_left)
    n = shape[0] * shape[1]
    dtype = config.dtype
    next_state = np.concatenate([nxt, np.arange(n, dtype=np.int64)[None, :]])
    open_cell = ~np.asarray(resolved, dtype=np.bool_).ravel()
    if config.variant == "mars" and config.safe_leave_p < 1.0:
        ok = ok & ~(open_cell & (np.asarray(pmf, dtype=np.float64).ravel() > config.safe_leave_p))[None, :]
    allowed = np.concatenate([ok, open_cell[None, :]])
    reward = np.concatenate([move, act[None, :]]).astype(dtype)
    return GridMDP(next_state=next_state, reward=reward, allowed=allowed, terminal=(False,) * 4 + (True,),
                   gamma=config.human_gamma, grid_shape=shape, walls=walls)


#: Exact ties are broken in this order: act first (a sure act beats an equal walk), then N, S, E, W.
PREFERENCE = np.array([4, 0, 1, 2, 3], dtype=np.int64)


def _solve(mdp: GridMDP, config: PlannerConfig, warm: Solution | None) -> Solution:
    if config.solver == "value":
        return value_iteration(mdp, values=None if warm is None else warm.values, tol=config.tol,
                               preference=PREFERENCE, policy_stop=config.policy_stop)
    return policy_iteration(mdp, policy=None if warm is None else warm.policy, tol=config.tol, preference=PREFERENCE)


def solve_human(mdp: GridMDP, *, config: PlannerConfig, warm: Solution | None = None,
                pmf: FloatArray | None = None, warm_stages: Sequence[Solution | None] = (),
                stages_out: list[Solution] | None = None) -> tuple[Solution, GridMDP]:
    """Solve the person's MDP; returns the solution and the MDP it solves.

    ``warm`` warm-starts the first stage, ``warm_stages[i]`` (when given) stage ``i``; every stage's solution is
    appended to ``stages_out`` (to warm-start the next turn).

    ``"mars"`` with ``human_stages = m > 1`` looks ``m`` acts ahead: the act is still terminal, but its reward
    also carries (discounted) the value of going on from that cell in the ``m - 1``-act MDP, without acting there
    again (its detonation cost is gone once acted on). So a likely cell among others beats an isolated one, and
    acting on a cleared cell no longer "ends" the step costs. ``pmf`` ``(rows, cols)`` is needed for that.
    """
    def warm_for(stage: int, fallback: Solution | None) -> Solution | None:
        return warm_stages[stage] if stage < len(warm_stages) and warm_stages[stage] is not None else fallback

    sol = _solve(mdp, config, warm_for(0, warm))
    if stages_out is not None:
        stages_out.append(sol)
    if config.variant != "mars" or config.human_stages <= 1 or pmf is None:
        return sol, mdp
    p = np.asarray(pmf, dtype=np.float64).ravel()
    base_act = mdp.reward[ACT_INDEX].astype(np.float64)
    assert mdp.grid_shape is not None
    nxt, on_grid = move_table(mdp.grid_shape, mdp.walls)
    for stage in range(1, config.human_stages):
        # once acted on, the cell is resolved: every open move is allowed and leaving it risks nothing
        q = mdp.reward[:ACT_INDEX].astype(np.float64) + mdp.gamma * sol.values.astype(np.float64)[nxt]
        q[~on_grid] = -np.inf
        after = q.max(axis=0) + config.detonation_cost * p
        reward = mdp.reward.copy()
        reward[ACT_INDEX] = (base_act + mdp.gamma * after).astype(reward.dtype)
        mdp = dataclasses.replace(mdp, reward=reward)
        sol = _solve(mdp, config, warm_for(stage, sol))
        if stages_out is not None:
            stages_out.append(sol)
    return sol, mdp


@dataclass(frozen=True, slots=True)
class Route:
    """A recommended route: ``actions`` from ``start``; ``path`` the cells visited (``start`` first)."""

    start: Cell
    actions: tuple[str, ...]
    path: tuple[Cell, ...]

    @property
    def act_cell(self) -> Cell | None:
        return self.path[-1] if self.actions and self.actions[-1] == ACT else None

    def after_move(self, cell: Cell) -> Route | None:
        """The rest of this route once the person has stepped onto ``cell`` along it (None if off the route)."""
        if len(self.path) >= 2 and self.actions and self.actions[0] != ACT and self.path[1] == cell:
            return Route(start=cell, actions=self.actions[1:], path=self.path[1:])
        if cell == self.start:
            return self
        return None


def rollout_route(mdp: GridMDP, policy: npt.NDArray[np.int64], start: Cell, cols: int, max_steps: int) -> Route:
    """Follow ``policy`` from ``start`` up to and including the first act (or ``max_steps`` actions)."""
    r, c = start
    actions: list[str] = []
    path: list[Cell] = [start]
    for _ in range(max_steps):
        a = int(policy[r * cols + c])
        actions.append(ACTIONS[a])
        if a == ACT_INDEX:
            break
        r, c = r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]
        path.append((r, c))
    return Route(start=start, actions=tuple(actions), path=tuple(path))


def route_value(mdp: GridMDP, route: Route, cols: int, values: FloatArray | None = None) -> float:
    """Discounted reward of following ``route`` in ``mdp`` (plus ``values`` at its end when it does not act).

    ``-inf`` when the route takes an action the MDP does not allow.
    """
    total, g = 0.0, 1.0
    r, c = route.start
    for name in route.actions:
        a = ACTIONS.index(name)
        s = r * cols + c
        if not mdp.allowed[a, s]:
            return float("-inf")
        total += g * float(mdp.reward[a, s])
        if a == ACT_INDEX:
            return total
        g *= mdp.gamma
        r, c = r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]
    if values is not None:
        total += g * float(values[r * cols + c])
    return total
