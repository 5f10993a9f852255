"""One MARS turn (Algorithm 1) as a pure function: the drones' next legs and the person's explained guidance."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mission.events import Event
from mission.state import MissionState
from planner.baselines import band, greedy_leg, lawnmower_path, random_leg
from planner.config import PlannerConfig
from planner.count import condition_on_count, missing_mass
from planner.errors import PlanningError
from planner.guidance import Guidance, GuidanceMemory, cell_changes, explain, find_alerts
from planner.hindsight import choose
from planner.human import Route, human_mdp, rollout_route, route_value, solve_human
from planner.lookahead import lookahead_legs
from planner.mdp import GridMDP, Solution
from planner.robot import best_leg, cell_reward_mdp, information_gain, manhattan_sum, paper_legs, solve

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
BoolArray = npt.NDArray[np.bool_]
OPPOSITE = {"N": "S", "S": "N", "E": "W", "W": "E"}
_DIRECTION = {(-1, 0): "N", (1, 0): "S", (0, 1): "E", (0, -1): "W"}
#: The ``"hindsight"`` layouts' seed (followed by ``plan_arrays``' ``sample_seed``; :func:`plan_step` adds none).
LAYOUT_SEED = 0


@dataclass(frozen=True, eq=False)
class Plan:
    """``robot_legs``: drone system id -> its next cells in order (its current cell not included)."""

    robot_legs: dict[int, tuple[Cell, ...]]
    guidance: Guidance
    memory: GuidanceMemory


def plan_step(state: MissionState, memory: GuidanceMemory | None, config: PlannerConfig, *,
              new_events: Sequence[Event] = (), robots: bool = True) -> Plan:
    """Algorithm 1, one turn, on a :class:`mission.MissionState`.

    ``memory`` is the previous plan's ``memory`` (None on the first turn); ``new_events`` are the events applied
    since the previous plan, named in the explanation. ``robots=False`` re-plans the person's guidance only
    (``robot_legs`` is then empty), e.g. after the drones' readings of this turn arrived.
    """
    return plan_arrays(
        state.belief.pmf(), state.belief.resolved, person=state.person, drones=dict(state.drones),
        goals_left=state.goals_left, fp_rate=state.sensor.fp_rate, fn_rate=state.sensor.fn_rate,
        memory=memory, config=config, new_events=new_events, robots=robots,
        targets_known=state.config.targets_known, walls=state.config.walls if state.config.area is not None else None,
    )


def plan_arrays(pmf: FloatArray, resolved: BoolArray, *, person: Cell | None, drones: dict[int, Cell],
                goals_left: float, fp_rate: float, fn_rate: float, memory: GuidanceMemory | None,
                config: PlannerConfig, new_events: Sequence[Event] = (), robots: bool = True,
                targets_known: bool = False, walls: BoolArray | None = None, sample_seed: Sequence[int] = ()) -> Plan:
    """:func:`plan_step` on plain arrays: ``pmf`` and ``resolved`` are ``(rows, cols)``.

    ``walls`` ``(rows, cols)`` (the mission's :attr:`~mission.MissionConfig.walls`: outside the area, no-go) are
    cells no drone leg and no recommended route enters.

    ``targets_known``: ``goals_left`` is the exact number of targets left (the study's rule); the ``"mars"``
    and ``"hindsight"`` variants then plan on the PMF held to that number (the shown PMF and the explanations
    stay on ``pmf``). ``sample_seed`` (after :data:`LAYOUT_SEED`) seeds the ``"hindsight"`` layouts.
    :func:`plan_step` passes none: every plan of a mission draws its layouts from the same random numbers (common
    random numbers), so two plans differ only where the belief did, not by a fresh draw; a restart replays to the
    same recommendations, and a round served over HTTP draws the evaluator's layouts (whatever the mission is
    called and whatever ``config.seed`` is: that seeds the random-walk drones only).
    """
    pmf = np.asarray(pmf, dtype=np.float64)
    plan_pmf = pmf
    k = round(goals_left)
    if config.variant != "mars-paper" and config.count_conditioning and targets_known and abs(goals_left - k) < 1e-6:
        plan_pmf = condition_on_count(np.where(resolved, 0.0, pmf), k)
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    for cell in [*drones.values(), *([person] if person is not None else [])]:
        if not (0 <= cell[0] < shape[0] and 0 <= cell[1] < shape[1]):
            raise PlanningError(f"agent at {cell} is outside the {shape[0]}x{shape[1]} grid")
    mem = memory or GuidanceMemory()
    if shape == (1, 1):  # one cell: nowhere to fly or walk
        actions: tuple[str, ...] = ("act",) if person is not None and not bool(resolved[0, 0]) else ()
        guidance = Guidance(path=(person,) if person is not None else (), actions=actions,
                            act_cell=person if actions else None, explanation=("A one-cell grid.",))
        return Plan(robot_legs={sid: () for sid in drones}, guidance=guidance,
                    memory=dataclasses.replace(mem, pmf=pmf.copy(), person=person, turn=mem.turn + 1))
    solutions: dict[str, object] = dict(mem.solutions)
    count = k if targets_known and abs(goals_left - k) < 1e-6 else None
    rng = np.random.default_rng([LAYOUT_SEED, *[int(x) & 0xFFFFFFFF for x in sample_seed]])
    guidance, route, last_move, switchbacks = _guidance(plan_pmf, pmf, resolved, person, goals_left, mem, config,
                                                         new_events, solutions, _Sampling(count, rng), walls)
    legs = _legs(pmf, plan_pmf, drones if robots else {}, person, route, fp_rate, fn_rate, mem, config, solutions,
                 goals_left, walls, resolved=resolved, count_known=count is not None)
    new_sweeps = dict(mem.sweeps)
    for sid, rest in legs.sweeps.items():
        new_sweeps[sid] = rest
    memory_out = GuidanceMemory(route=route, pmf=pmf.copy(), person=person, last_move=last_move,
                                switchbacks=switchbacks, turn=mem.turn + 1, solutions=solutions, sweeps=new_sweeps)
    return Plan(robot_legs=legs.legs, guidance=guidance, memory=memory_out)


# -- the person ----------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Sampling:
    """What the ``"hindsight"`` person planner draws its layouts with: the count left (None: unknown)."""

    count: int | None
    rng: np.random.Generator


def _guidance(plan_pmf: FloatArray, pmf: FloatArray, resolved: BoolArray, person: Cell | None, goals_left: float,
              mem: GuidanceMemory,
              config: PlannerConfig, events: Sequence[Event],
              solutions: dict[str, object], sampling: _Sampling,
              walls: BoolArray | None = None) -> tuple[Guidance, Route | None, str | None, int]:
    if person is None:
        return Guidance(path=(), actions=(), act_cell=None, explanation=("No person on the grid.",)), None, None, 0
    last_move = mem.last_move
    if mem.person is not None and mem.person != person:
        last_move = _DIRECTION.get((person[0] - mem.person[0], person[1] - mem.person[1]), last_move)
    old_full = mem.route if isinstance(mem.route, Route) else None
    headline: str | None = None
    kept_line: str | None = None
    if config.variant == "hindsight":
        choice = choose(pmf, resolved, person, count=sampling.count,
                        old=old_full.after_move(person) if old_full is not None else None, config=config,
                        rng=sampling.rng, walls=walls, heading=last_move)
        route, old, kept, headline, kept_line = choice.route, choice.old, choice.kept, choice.headline, \
            choice.kept_line
    else:
        route, old, kept = _mdp_route(plan_pmf, resolved, person, goals_left, old_full, config, solutions, walls)
    changed = old is None or route.actions != old.actions
    switchbacks = mem.switchbacks
    if changed and old is not None and route.actions and last_move is not None \
            and route.actions[0] == OPPOSITE[last_move]:
        switchbacks += 1
    changes = cell_changes(mem.pmf, pmf, events, threshold=config.change_threshold, limit=config.max_explained_changes)
    alerts = find_alerts(mem.pmf, pmf, events, likely_p=config.likely_target_p, confident_p=config.confident_p,
                         drop_to_p=config.drop_to_p)
    lines = explain(route_actions=route.actions, path=route.path, act_cell=route.act_cell, pmf=pmf, changed=changed,
                    kept=kept, old_act_cell=old.act_cell if old is not None else None,
                    changes=changes if changed or alerts else (), headline=headline, kept_line=kept_line)
    guidance = Guidance(path=route.path, actions=route.actions, act_cell=route.act_cell, explanation=lines,
                        changes=changes, alerts=alerts, changed=changed, switchbacks=switchbacks)
    return guidance, route, last_move, switchbacks


def _mdp_route(plan_pmf: FloatArray, resolved: BoolArray, person: Cell, goals_left: float, old_full: Route | None,
               config: PlannerConfig, solutions: dict[str, object],
               walls: BoolArray | None) -> tuple[Route, Route | None, bool]:
    """The MDP variants' route (the person's MDP solved, rolled out to the first act), the previous route's
    remainder (None when gone) and whether the hysteresis kept it."""
    rows, cols = plan_pmf.shape
    # large grids: the person's MDP on a window around them (see _LocalSolution)
    r0, r1, c0, c1 = 0, rows, 0, cols
    if config.local_radius and rows * cols > config.local_above_cells:
        r0, r1, c0, c1 = _window((rows, cols), person, config.local_radius)
    w_pmf, w_res = plan_pmf[r0:r1, c0:c1], resolved[r0:r1, c0:c1]
    w_cols = c1 - c0
    w_walls = walls[r0:r1, c0:c1] if walls is not None else None
    mdp = human_mdp(w_pmf, w_res, config=config, goals_left=goals_left, walls=w_walls)
    # each stage warm-starts from the same stage last turn (windows shifted)
    guesses = [_guess(solutions.get(f"human{i}"), (r0, c0), w_pmf.shape, mdp) for i in range(config.human_stages)]
    stages: list[Solution] = []
    sol, mdp = solve_human(mdp, config=config, warm=guesses[0], pmf=w_pmf, warm_stages=guesses, stages_out=stages)
    for i, s in enumerate(stages):
        solutions[f"human{i}"] = _LocalSolution(origin=(r0, c0), policy=s.policy.reshape(w_pmf.shape),
                                                values=s.values)
    max_steps = config.max_rollout or (r1 - r0) * w_cols
    new = _shift_route(rollout_route(mdp, sol.policy, (person[0] - r0, person[1] - c0), w_cols, max_steps), r0, c0)
    old = old_full.after_move(person) if old_full is not None else None
    if old is not None and not all(r0 <= r < r1 and c0 <= c < c1 for r, c in old.path):
        old = None  # it left the window

    def value_of(route: Route) -> float:
        return route_value(mdp, _shift_route(route, -r0, -c0), w_cols, sol.values)

    if old is not None and (not old.actions or value_of(old) == float("-inf")):
        old = None  # finished, or its act cell got resolved
    kept = False
    route = new
    if old is not None and old.actions != new.actions:
        margin = config.hysteresis_margin if config.variant == "mars" else 0.0
        gain = value_of(new) - value_of(old)
        if gain <= margin:
            route, kept = old, True
    elif old is not None:
        route = old
    return route, old, kept


# -- the drones ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Legs:
    legs: dict[int, tuple[Cell, ...]]
    sweeps: dict[int, tuple[Cell, ...]]


def _legs(pmf: FloatArray, plan_pmf: FloatArray, drones: dict[int, Cell], person: Cell | None, route: Route | None, fp_rate: float,
          fn_rate: float, mem: GuidanceMemory, config: PlannerConfig, solutions: dict[str, object],
          goals_left: float | None = None, walls: BoolArray | None = None,
          resolved: BoolArray | None = None, count_known: bool = False) -> _Legs:
    """The drones' legs; ``count_known``: ``goals_left`` is the exact count left and ``plan_pmf`` is held to it."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    k = config.cells_per_leg
    kind = config.drones
    if not drones:
        return _Legs({}, {})
    if kind == "none":
        return _Legs({sid: () for sid in drones}, {})
    if kind == "mars-paper":
        warm = {sid: s for sid in drones if isinstance(s := solutions.get(f"robot{sid}"), Solution)}
        legs, sols = paper_legs(pmf, drones, person, alpha=config.robot_alpha, beta=config.robot_beta,
                                gamma=config.gamma, steps=k, dtype=config.dtype, solver=config.solver, tol=config.tol,
                                warm=warm, walls=walls)
        solutions.update({f"robot{sid}": s for sid, s in sols.items()})
        return _Legs(legs, {})
    if kind == "mars":
        return _Legs(_mars_legs(plan_pmf, drones, person, route, fp_rate, fn_rate, config, solutions, goals_left,
                                walls), {})
    if kind == "lookahead":
        value = _lookahead_value(pmf, plan_pmf, resolved, person, route, fp_rate, fn_rate, config, goals_left,
                                 count_known)
        return _Legs(lookahead_legs(value, drones, k, config.lookahead_gamma, tail_weight=config.lookahead_tail,
                                    walls=walls), {})
    if kind == "random":
        rng = np.random.default_rng([config.seed, mem.turn, len(drones)])
        return _Legs({sid: random_leg(shape, drones[sid], k, rng, walls=walls) for sid in sorted(drones)}, {})
    if kind == "greedy":
        out: dict[int, tuple[Cell, ...]] = {}
        for sid in sorted(drones):
            claimed = [c for leg in out.values() for c in leg]
            out[sid] = greedy_leg(pmf, drones[sid], k, avoid=claimed, walls=walls)
        return _Legs(out, {})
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
    return _Legs(legs_out, sweeps)


def _lookahead_value(pmf: FloatArray, plan_pmf: FloatArray, resolved: BoolArray | None, person: Cell | None,
                     route: Route | None, fp_rate: float, fn_rate: float, config: PlannerConfig,
                     goals_left: float | None, count_known: bool) -> FloatArray:
    """The ``"lookahead"`` drones' per-cell value ``(rows, cols)``: :func:`mars_value`, with the false-negative
    recovery knobs of helper "fnrecover" (off by default): a wider or narrower near-person scale while the count
    puts half a target or more on cells read absent, and the detonation risk of the cells the route passes."""
    look = config
    if config.lookahead_shortfall_scale is not None and count_known and resolved is not None \
            and missing_mass(pmf, plan_pmf, resolved) >= 0.5:
        look = config.with_(near_person_scale=config.lookahead_shortfall_scale)
    value = mars_value(plan_pmf, person, route, fp_rate, fn_rate, look, goals_left)
    if config.lookahead_risk_weight and route is not None and resolved is not None:
        value = value + config.lookahead_risk_weight * passing_risk(plan_pmf, resolved, route,
                                                                    config.sample_detonation_cost)
    return value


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


def _mars_legs(pmf: FloatArray, drones: dict[int, Cell], person: Cell | None, route: Route | None,
               fp_rate: float, fn_rate: float, config: PlannerConfig,
               solutions: dict[str, object], goals_left: float | None = None,
               walls: BoolArray | None = None) -> dict[int, tuple[Cell, ...]]:
    value = mars_value(pmf, person, route, fp_rate, fn_rate, config, goals_left)
    legs: dict[int, tuple[Cell, ...]] = {}
    if config.local_radius and value.size > config.local_above_cells:
        for sid in sorted(drones):
            legs[sid] = _local_leg(value, drones[sid], sid, config, solutions, walls)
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


@dataclass(frozen=True, eq=False)
class _LocalSolution:
    """A solution on a window whose cell (0, 0) is grid cell ``origin``; ``policy`` is ``(rows, cols)``."""

    origin: Cell
    policy: npt.NDArray[np.int64]
    values: FloatArray | None = None


def _window(shape: tuple[int, int], center: Cell, radius: int) -> tuple[int, int, int, int]:
    """``(r0, r1, c0, c1)``: the cells within ``radius`` rows and columns of ``center``, clipped to the grid."""
    rows, cols = shape
    return (max(0, center[0] - radius), min(rows, center[0] + radius + 1),
            max(0, center[1] - radius), min(cols, center[1] + radius + 1))


def _guess(warm: object, origin: Cell, shape: tuple[int, int], mdp: GridMDP) -> Solution | None:
    """A warm start for a window at ``origin`` from the previous turn's window, shifted (policies are
    translation invariant); cells new to the window start from their first allowed action."""
    if not isinstance(warm, _LocalSolution):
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


def _shift_route(route: Route, dr: int, dc: int) -> Route:
    return Route(start=(route.start[0] + dr, route.start[1] + dc), actions=route.actions,
                 path=tuple((r + dr, c + dc) for r, c in route.path))


def _local_leg(value: FloatArray, here: Cell, sid: int, config: PlannerConfig,
               solutions: dict[str, object], walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """The leg from the robot MDP on a window of ``config.local_radius`` cells around the drone (large grids).

    Values more than ``R`` cells away weigh ``gamma^R`` or less in the drone's next cells; the window's policy is
    warm-started from the previous turn's window, shifted.
    """
    r0, r1, c0, c1 = _window(value.shape, here, config.local_radius)
    sub = value[r0:r1, c0:c1]
    sub_walls = walls[r0:r1, c0:c1] if walls is not None else None
    mdp = cell_reward_mdp(sub, gamma=config.leg_gamma, dtype=config.dtype, walls=sub_walls)
    guess = _guess(solutions.get(f"robot{sid}"), (r0, c0), sub.shape, mdp)
    sol = solve(mdp, solver=config.solver, warm=guess, tol=config.tol, policy_stop=config.policy_stop)
    solutions[f"robot{sid}"] = _LocalSolution(origin=(r0, c0), policy=sol.policy.reshape(sub.shape),
                                              values=sol.values)
    leg = best_leg(sub, sol.values.reshape(sub.shape), (here[0] - r0, here[1] - c0), config.cells_per_leg,
                   config.leg_gamma, walls=sub_walls)
    return tuple((r + r0, c + c0) for r, c in leg)


__all__ = ["Plan", "plan_arrays", "plan_step"]
