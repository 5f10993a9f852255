"""One MARS turn (Algorithm 1) as a pure function: the drones' next legs and the person's explained guidance."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mission.events import Event
from mission.state import MissionState
from planner.config import PlannerConfig
from planner.count import condition_on_count
from planner.errors import PlanningError
from planner.guidance import Guidance, GuidanceMemory, cell_changes, explain, find_alerts
from planner.hindsight import choose
from planner.human import Route, human_mdp, rollout_route, route_value, solve_human
from planner.legs import drone_legs
from planner.mdp import Solution
from planner.windows import LocalSolution, shift_route, warm_guess, window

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
    legs = drone_legs(pmf, plan_pmf, drones if robots else {}, person, route, fp_rate, fn_rate, mem, config, solutions,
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
    # large grids: the person's MDP on a window around them (see LocalSolution)
    r0, r1, c0, c1 = 0, rows, 0, cols
    if config.local_radius and rows * cols > config.local_above_cells:
        r0, r1, c0, c1 = window((rows, cols), person, config.local_radius)
    w_pmf, w_res = plan_pmf[r0:r1, c0:c1], resolved[r0:r1, c0:c1]
    w_cols = c1 - c0
    w_walls = walls[r0:r1, c0:c1] if walls is not None else None
    mdp = human_mdp(w_pmf, w_res, config=config, goals_left=goals_left, walls=w_walls)
    # each stage warm-starts from the same stage last turn (windows shifted)
    guesses = [warm_guess(solutions.get(f"human{i}"), (r0, c0), w_pmf.shape, mdp) for i in range(config.human_stages)]
    stages: list[Solution] = []
    sol, mdp = solve_human(mdp, config=config, warm=guesses[0], pmf=w_pmf, warm_stages=guesses, stages_out=stages)
    for i, s in enumerate(stages):
        solutions[f"human{i}"] = LocalSolution(origin=(r0, c0), policy=s.policy.reshape(w_pmf.shape),
                                                values=s.values)
    max_steps = config.max_rollout or (r1 - r0) * w_cols
    new = shift_route(rollout_route(mdp, sol.policy, (person[0] - r0, person[1] - c0), w_cols, max_steps), r0, c0)
    old = old_full.after_move(person) if old_full is not None else None
    if old is not None and not all(r0 <= r < r1 and c0 <= c < c1 for r, c in old.path):
        old = None  # it left the window

    def value_of(route: Route) -> float:
        return route_value(mdp, shift_route(route, -r0, -c0), w_cols, sol.values)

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


__all__ = ["LAYOUT_SEED", "Plan", "plan_arrays", "plan_step"]
