"""The drones' next legs, one planner per ``PlannerConfig.drones`` name, and the per-cell values they fly for.

``"lookahead"`` (the default) and ``"mars"`` fly for :func:`mars_value` (the information a reading brings, weighted
near the person and on their route); ``"mars-paper"`` is the paper's robot MDP; ``"lawnmower"``, ``"greedy"``,
``"random"`` and ``"none"`` are the baselines. Called once per turn by :func:`planner.step.plan_arrays`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.baselines import band, greedy_leg, lawnmower_path, random_leg
from planner.config import PlannerConfig
from planner.count import ABSENT_P, missing_mass
from planner.guidance import GuidanceMemory
from planner.human import Route
from planner.lookahead import lookahead_legs
from planner.mdp import Solution
from planner.robot import best_leg, cell_reward_mdp, information_gain, manhattan_sum, paper_legs, solve
from planner.windows import LocalSolution, warm_guess, window

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class Legs:
    """Each drone's next cells (``legs``) and, for the lawnmower, the rest of its sweep (``sweeps``)."""

    legs: dict[int, tuple[Cell, ...]]
    sweeps: dict[int, tuple[Cell, ...]]


def drone_legs(pmf: FloatArray, plan_pmf: FloatArray, drones: dict[int, Cell], person: Cell | None,
               route: Route | None, fp_rate: float, fn_rate: float, mem: GuidanceMemory, config: PlannerConfig,
               solutions: dict[str, object], goals_left: float | None = None, walls: BoolArray | None = None,
               resolved: BoolArray | None = None, count_known: bool = False) -> Legs:
    """The drones' legs; ``count_known``: ``goals_left`` is the exact count left and ``plan_pmf`` is held to it."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    k = config.cells_per_leg
    kind = config.drones
    if not drones:
        return Legs({}, {})
    if kind == "none":
        return Legs({sid: () for sid in drones}, {})
    if kind == "mars-paper":
        warm = {sid: s for sid in drones if isinstance(s := solutions.get(f"robot{sid}"), Solution)}
        legs, sols = paper_legs(pmf, drones, person, alpha=config.robot_alpha, beta=config.robot_beta,
                                gamma=config.gamma, steps=k, dtype=config.dtype, solver=config.solver, tol=config.tol,
                                warm=warm, walls=walls)
        solutions.update({f"robot{sid}": s for sid, s in sols.items()})
        return Legs(legs, {})
    if kind == "mars":
        return Legs(mars_legs(plan_pmf, drones, person, route, fp_rate, fn_rate, config, solutions, goals_left,
                                walls), {})
    if kind == "lookahead":
        value = lookahead_value(pmf, plan_pmf, resolved, person, route, fp_rate, fn_rate, config, goals_left,
                                 count_known)
        return Legs(lookahead_legs(value, drones, k, config.lookahead_gamma, tail_weight=config.lookahead_tail,
                                    walls=walls), {})
    if kind == "random":
        rng = np.random.default_rng([config.seed, mem.turn, len(drones)])
        return Legs({sid: random_leg(shape, drones[sid], k, rng, walls=walls) for sid in sorted(drones)}, {})
    if kind == "greedy":
        out: dict[int, tuple[Cell, ...]] = {}
        for sid in sorted(drones):
            claimed = [c for leg in out.values() for c in leg]
            out[sid] = greedy_leg(pmf, drones[sid], k, avoid=claimed, walls=walls)
        return Legs(out, {})
    # lawnmower: each drone sweeps its own band of rows, boustrophedon, and starts over when done
    legs_out: dict[int, tuple[Cell, ...]] = {}
    sweeps: dict[int, tuple[Cell, ...]] = {}
    ids = sorted(drones)
    for i, sid in enumerate(ids):
        rest = list(mem.sweeps.get(sid, ()))
        here = drones[sid]
        if not rest or abs(rest[0][0] - here[0]) + abs(rest[0][1] - here[1]) != 1:
            rest = lawnmower_path(shape, here, rows=band(shape[0], i, len(ids)), walls=walls)
        leg = rest[:k]
        rest = rest[k:]
        while len(leg) < k:  # the sweep ended inside this leg: start the next one from where it ended
            rest = lawnmower_path(shape, leg[-1] if leg else here, rows=band(shape[0], i, len(ids)), walls=walls)
            if not rest:
                break
            take = k - len(leg)
            leg, rest = leg + rest[:take], rest[take:]
        legs_out[sid] = tuple(leg)
        sweeps[sid] = tuple(rest)
    return Legs(legs_out, sweeps)


def lookahead_value(pmf: FloatArray, plan_pmf: FloatArray, resolved: BoolArray | None, person: Cell | None,
                     route: Route | None, fp_rate: float, fn_rate: float, config: PlannerConfig,
                     goals_left: float | None, count_known: bool) -> FloatArray:
    """The ``"lookahead"`` drones' per-cell value ``(rows, cols)``: :func:`mars_value`, with the route weighed by
    ``lookahead_route_weight_large`` on grids of more than ``lookahead_route_above_cells`` cells, and the
    false-negative recovery knobs of helper "fnrecover" (off by default): a wider or narrower near-person scale
    while the count puts half a target or more on cells read absent, and the detonation risk of the cells the
    route passes; and helper "fn"'s recheck (off by default): that risk on the route's cells read absent only
    (:func:`recheck_risk`), while the count's missing mass is at least ``lookahead_recheck_missing``."""
    look = config
    if config.lookahead_route_above_cells and plan_pmf.size > config.lookahead_route_above_cells:
        look = config.with_(route_weight=config.lookahead_route_weight_large)  # a large grid: read ahead on the route
    if config.lookahead_shortfall_scale is not None and count_known and resolved is not None \
            and missing_mass(pmf, plan_pmf, resolved) >= 0.5:
        look = look.with_(near_person_scale=config.lookahead_shortfall_scale)
    value = mars_value(plan_pmf, person, route, fp_rate, fn_rate, look, goals_left)
    if config.lookahead_risk_weight and route is not None and resolved is not None:
        value = value + config.lookahead_risk_weight * passing_risk(plan_pmf, resolved, route,
                                                                    config.sample_detonation_cost)
    if config.lookahead_recheck_weight and route is not None and resolved is not None and (
            not config.lookahead_recheck_missing
            or (count_known and missing_mass(pmf, plan_pmf, resolved) >= config.lookahead_recheck_missing)):
        value = value + config.lookahead_recheck_weight * recheck_risk(pmf, plan_pmf, resolved, route,
                                                                       config.sample_detonation_cost)
    return value


def recheck_risk(pmf: FloatArray, plan_pmf: FloatArray, resolved: BoolArray, route: Route,
                 detonation_cost: float, absent_p: float = ABSENT_P) -> FloatArray:
    """``(rows, cols)``: :func:`passing_risk` on the cells read absent only (``pmf``, the belief's own
    probability, under ``absent_p``), 0 elsewhere: the cells the person will step off where a target the sensor
    missed may hide. A re-reading there is the only way to catch it before it goes off."""
    return np.where(np.asarray(pmf) < absent_p, passing_risk(plan_pmf, resolved, route, detonation_cost), 0.0)


def passing_risk(plan_pmf: FloatArray, resolved: BoolArray, route: Route, detonation_cost: float) -> FloatArray:
    """``(rows, cols)``: the detonation risk, in actions, of the unresolved cells ``route`` leaves without acting
    on them (where the person stands and the cells they walk over before the act cell): ``detonation_cost x p``
    there (``p`` from ``plan_pmf``), 0 elsewhere. A reading there before the person steps off turns a target into
    an act (a present reading) or clears the cell."""
    risk = np.zeros(plan_pmf.shape)
    for cell in route.path:
        if cell != route.act_cell and not resolved[cell]:
            risk[cell] = detonation_cost * float(plan_pmf[cell])
    return risk


def mars_value(pmf: FloatArray, person: Cell | None, route: Route | None, fp_rate: float, fn_rate: float,
               config: PlannerConfig, goals_left: float | None = None) -> FloatArray:
    """The ``"mars"`` drones' per-cell value ``(rows, cols)``: the information a reading brings, weighted up near
    the person and on the person's recommended route (the cells they are about to step on)."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    gain = information_gain(pmf, fp_rate, fn_rate)
    weight = np.ones(shape)
    if person is not None and config.near_person_weight:
        dist = manhattan_sum(shape, [person])
        weight += config.near_person_weight * np.exp(-dist / max(config.near_person_scale, 1e-9))
    if person is not None and config.endgame_far_weight and goals_left is not None \
            and goals_left <= config.endgame_goals:
        # few targets left: a cell far from the person that turns out to hold one costs the walk back; read far
        # cells while the person still works near
        dist = manhattan_sum(shape, [person])
        weight += config.endgame_far_weight * dist / max(shape[0] + shape[1] - 2, 1)
    if config.hole_weight:
        # an unread cell among read ones is a hole the drone would have to come back for: fill it while near
        known = (gain < 0.5 * gain.max()).astype(np.float64) if gain.size else np.zeros(shape)
        padded = np.pad(known, 1)
        around = (padded[:-2, 1:-1] + padded[2:, 1:-1] + padded[1:-1, :-2] + padded[1:-1, 2:]) / 4.0
        weight += config.hole_weight * around
    if route is not None and config.near_goal_weight and route.path:
        dist = manhattan_sum(shape, [route.path[-1]])  # where the person will be next
        weight += config.near_goal_weight * np.exp(-dist / max(config.near_person_scale, 1e-9))
    if route is not None and config.route_weight:
        for cell in route.path[1:]:
            weight[cell] += config.route_weight
    return gain * weight


def mars_legs(pmf: FloatArray, drones: dict[int, Cell], person: Cell | None, route: Route | None,
               fp_rate: float, fn_rate: float, config: PlannerConfig,
               solutions: dict[str, object], goals_left: float | None = None,
               walls: BoolArray | None = None) -> dict[int, tuple[Cell, ...]]:
    value = mars_value(pmf, person, route, fp_rate, fn_rate, config, goals_left)
    legs: dict[int, tuple[Cell, ...]] = {}
    if config.local_radius and value.size > config.local_above_cells:
        for sid in sorted(drones):
            legs[sid] = local_leg(value, drones[sid], sid, config, solutions, walls)
            value = value.copy()
            for cell in legs[sid]:
                value[cell] = 0.0
        return legs
    warm = solutions.get("robot")
    sol = warm if isinstance(warm, Solution) else None
    for sid in sorted(drones):
        mdp = cell_reward_mdp(value, gamma=config.leg_gamma, dtype=config.dtype, walls=walls)
        sol = solve(mdp, solver=config.solver, warm=sol, tol=config.tol, policy_stop=config.policy_stop)
        if sid == min(drones):
            solutions["robot"] = sol
        tail = sol.values.reshape(value.shape)
        legs[sid] = best_leg(value, tail, drones[sid], config.cells_per_leg, config.leg_gamma, walls=walls)
        value = value.copy()
        for cell in legs[sid]:
            value[cell] = 0.0  # read by this drone: the next drones look elsewhere
    return legs


def local_leg(value: FloatArray, here: Cell, sid: int, config: PlannerConfig,
               solutions: dict[str, object], walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """The leg from the robot MDP on a window of ``config.local_radius`` cells around the drone (large grids).

    Values more than ``R`` cells away weigh ``gamma^R`` or less in the drone's next cells; the window's policy is
    warm-started from the previous turn's window, shifted.
    """
    r0, r1, c0, c1 = window(value.shape, here, config.local_radius)
    sub = value[r0:r1, c0:c1]
    sub_walls = walls[r0:r1, c0:c1] if walls is not None else None
    mdp = cell_reward_mdp(sub, gamma=config.leg_gamma, dtype=config.dtype, walls=sub_walls)
    guess = warm_guess(solutions.get(f"robot{sid}"), (r0, c0), sub.shape, mdp)
    sol = solve(mdp, solver=config.solver, warm=guess, tol=config.tol, policy_stop=config.policy_stop)
    solutions[f"robot{sid}"] = LocalSolution(origin=(r0, c0), policy=sol.policy.reshape(sub.shape),
                                              values=sol.values)
    leg = best_leg(sub, sol.values.reshape(sub.shape), (here[0] - r0, here[1] - c0), config.cells_per_leg,
                   config.leg_gamma, walls=sub_walls)
    return tuple((r + r0, c + c0) for r, c in leg)



__all__ = ["Legs", "drone_legs", "local_leg", "lookahead_value", "mars_legs", "mars_value", "passing_risk"]
