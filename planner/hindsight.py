"""The ``hindsight`` person planner: belief sampling and hindsight optimisation.

A few hundred target layouts are drawn from the belief (:mod:`planner.layouts`, with :mod:`planner.sampling`: exactly the targets left when
their number is known, else the count drawn too). In each layout the rest of the round is a known problem: one
action per step, one act per target left, the shortest walk through them (:mod:`planner.tour`), and
``detonation_cost`` for every target the person steps off without acting. An action's cost is its mean over the
layouts, and the recommendation is the action of least mean cost. The same layouts score every action (a paired
comparison), so small differences are real differences of the plans, not sampling noise.

The route shown (up to and including the first act) follows the least-cost action from each cell in turn, on the
same layouts, never stepping back onto a cell already on it, never acting where no layout has a target.
Hysteresis: the previous route's remainder is kept unless the new route costs less, on the same layouts, by
``sample_hysteresis_margin`` actions (plus ``sample_hysteresis_se`` standard errors of the paired difference),
both priced over their first ``sample_hysteresis_steps`` actions followed by the best walk on. Every plan of a
mission draws its layouts from the same random numbers (:func:`planner.step.plan_step`), so a plan differs from
the last only where the belief did and a fresh draw alone does not flip the route. Whole routes are not compared:
a kept route walks on to its act however the readings of the turn changed the cells after its first step, and
that made the person act on cells the drone had just read empty (docs/planner.md, "Hysteresis on the next action").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.config import PlannerConfig
from planner.count import condition_on_count, missing_mass
from planner.explore import explore_goal, explore_score, walk_route
from planner.human import Route
from planner.mdp import MOVE_DELTAS, MOVES
from planner.layouts import Layouts, Walker

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
def _moves_from(shape: tuple[int, int], cell: Cell, walls: BoolArray | None) -> list[tuple[str, Cell]]:
    out = []
    for name, (dr, dc) in zip(MOVES, MOVE_DELTAS, strict=True):
        r, c = cell[0] + dr, cell[1] + dc
        if 0 <= r < shape[0] and 0 <= c < shape[1] and (walls is None or not walls[r, c]):
            out.append((name, (r, c)))
    return out


def plan_route(layouts: Layouts, start: Cell, open_cells: BoolArray, *, max_steps: int,
               walker: Walker | None = None, walls: BoolArray | None = None) -> tuple[Route, float]:
    """The least-cost route from ``start`` up to and including its first act, and its mean cost.

    ``open_cells`` ``(rows, cols)``: where an act is allowed (unresolved cells). At each cell: act (if open and
    not yet left on this route) or one of the moves onto a cell not yet on the route, whichever has the least
    mean cost; exact ties go to act, then N, S, E, W. No move enters ``walls`` ``(rows, cols)``.
    """
    w = walker or layouts.start(start)
    if not layouts.anything_left(w):
        return Route(start=start, actions=(), path=(start,)), float(np.mean(layouts.costs(w))) if layouts.size else 0.0
    actions: list[str] = []
    path: list[Cell] = [start]
    best_cost: float | None = None  # the start's own cost, unless a step is taken
    for _ in range(max_steps):
        act = bool(open_cells[w.cell]) and w.cell not in path[:-1] and layouts.share(w.cell, w) > 0
        moves = [(name, to) for name, to in _moves_from(layouts.shape, w.cell, walls) if to not in path]
        if not act and not moves:
            break
        names = (["act"] if act else []) + [name for name, _ in moves]
        stepped = layouts.step(w, [to for _, to in moves], act=act)  # priced together
        scored = [float(x) for x in layouts.costs_of(stepped).mean(axis=1)]
        lowest = min(scored)
        pick = next(i for i, sc in enumerate(scored) if sc <= lowest + 1e-9)
        name, w = names[pick], stepped[pick]
        best_cost = scored[pick]
        actions.append(name)
        if name == "act":
            break
        path.append(w.cell)
    if best_cost is None:
        best_cost = float(np.mean(layouts.costs(w)))
    return Route(start=start, actions=tuple(actions), path=tuple(path)), best_cost


def _follow(layouts: Layouts, route: Route, steps: int = 0) -> Walker:
    w = layouts.start(route.start)
    step = 1
    for name in route.actions[:steps or None]:
        if name == "act":
            w = layouts.acted(w)
        else:
            w = layouts.moved(w, route.path[step])
            step += 1
    return w


def route_costs(layouts: Layouts, route: Route, steps: int = 0) -> FloatArray:
    """``(layouts,)``: the cost of following ``route`` (its first ``steps`` actions; 0: all), then the best walk
    on, in each layout."""
    return layouts.costs(_follow(layouts, route, steps))


def next_act(layouts: Layouts, route: Route, open_cells: BoolArray, max_steps: int,
             walls: BoolArray | None = None) -> Cell | None:
    """Where the person acts after ``route``'s act, in the layouts with a target at its act cell."""
    if route.act_cell is None:
        return None
    w = _follow(layouts, route)
    if not layouts.anything_left(w):
        return None
    after = open_cells.copy()
    after[route.act_cell] = False
    then, _ = plan_route(layouts, route.act_cell, after, max_steps=max_steps, walker=w, walls=walls)
    return then.act_cell


def _exploring(layouts: Layouts, route: Route, config: PlannerConfig) -> bool:
    """Whether the route walks to a cell no more likely than the rest of a large grid (see
    ``PlannerConfig.sample_explore_above_cells``): not an act here, and its act cell (if any) has a target in
    fewer than ``sample_unlikely_share`` of the layouts."""
    above = config.sample_explore_above_cells
    if not above or layouts.shape[0] * layouts.shape[1] <= above or not route.actions or route.actions[0] == "act":
        return False
    return route.act_cell is None or layouts.share(route.act_cell) < config.sample_unlikely_share


def _bank_goal(layouts: Layouts, route: Route, person: Cell, open_cells: BoolArray, config: PlannerConfig,
               walls: BoolArray | None, heading: str | None) -> Cell | None:
    """The likely cell to act on first (see ``PlannerConfig.sample_bank_above_cells``), or None: on a large grid,
    when ``route`` walks on to act on a cell with a target in fewer than ``sample_bank_share`` of the layouts and
    another open cell has one in that share or more, the best of those by ``share * discount ** distance``."""
    above = config.sample_bank_above_cells
    if not above or layouts.shape[0] * layouts.shape[1] <= above or not route.actions or route.actions[0] == "act":
        return None
    if route.act_cell is not None and layouts.share(route.act_cell) >= config.sample_bank_share:
        return None
    shares = layouts.shares()
    likely = np.where(open_cells & (shares >= config.sample_bank_share), shares, 0.0)
    return explore_goal(likely, person, discount=config.sample_explore_discount, walls=walls, heading=heading)


@dataclass(frozen=True)
class Choice:
    """The ``hindsight`` recommendation: ``route``; ``kept`` when it is the previous route's remainder, kept by
    the hysteresis; ``headline`` and ``kept_line`` for the explanation."""

    route: Route
    old: Route | None
    kept: bool
    headline: str
    kept_line: str | None


def _fmt(cell: Cell) -> str:
    return f"({cell[0]}, {cell[1]})"


def choose(pmf: FloatArray, resolved: BoolArray, person: Cell, *, count: int | None, old: Route | None,
           config: PlannerConfig, rng: np.random.Generator, walls: BoolArray | None = None,
           heading: str | None = None) -> Choice:
    """The person's route on ``pmf`` (the belief's own PMF, ``(rows, cols)``) with ``count`` targets left
    (None: unknown); ``old`` is the previous route's remainder from ``person`` (or None). The route never
    enters ``walls`` (outside the area, no-go) and no layout puts a target there; the walks between targets
    are Manhattan distances (a wall in the way makes them an underestimate)."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    live = np.where(resolved, 0.0, np.clip(np.asarray(pmf, dtype=np.float64), 0.0, 1.0))
    open_cells = ~np.asarray(resolved, dtype=np.bool_)
    if walls is not None:
        wall = np.asarray(walls, dtype=np.bool_)
        live = np.where(wall, 0.0, live)
        open_cells = open_cells & ~wall
    max_steps = config.max_rollout or shape[0] * shape[1]
    detonation_cost = config.sample_detonation_cost
    if config.sample_shortfall_detonation and count is not None and count > 0:
        # the count puts targets on cells the sensor read absent: one was missed, and the cells it may be on are
        # the unlikely ones the person walks over (and would step off without acting)
        missing = missing_mass(live, condition_on_count(live, count), ~open_cells)
        detonation_cost *= 1.0 + config.sample_shortfall_detonation * missing
    layouts = Layouts.draw(live, count=count, n_samples=config.samples, rng=rng, person=person,
                           detonation_cost=detonation_cost, enter_cost=config.sample_enter_cost,
                           pass_risk=config.sample_pass_risk,
                           whole_grid_cells=config.local_above_cells)
    new, _ = plan_route(layouts, person, open_cells, max_steps=max_steps, walls=walls)
    bank = _bank_goal(layouts, new, person, open_cells, config, walls, heading)
    if bank is not None:
        new = walk_route(person, bank, walls)
    explore = bank is None and _exploring(layouts, new, config)
    if explore:
        goal = explore_goal(live, person, discount=config.sample_explore_discount, walls=walls, heading=heading)
        if goal is None:
            explore = False
        else:
            new = walk_route(person, goal, walls)
    # an old route that no longer fits is dropped (its cells bounds-checked before any is looked up)
    if old is not None and (old.start != person
                            or not all(0 <= r < shape[0] and 0 <= c < shape[1] for r, c in old.path)
                            or (old.act_cell is not None and not open_cells[old.act_cell])
                            or (walls is not None and any(bool(walls[c]) for c in old.path[1:]))
                            or not old.actions):
        old = None
    route, kept, kept_line = new, False, None
    if bank is not None:
        pass  # a found target first: no hysteresis toward a fainter cell
    elif explore and old is not None and old.actions != new.actions:
        # exploring: the old route is kept while its cell is within one step's discount of the best
        d = config.sample_explore_discount
        old_cell = old.act_cell
        if old_cell is not None and old_cell != person and \
                explore_score(live, person, old_cell, d) >= d * explore_score(live, person, new.path[-1], d):
            route, kept = old, True
            kept_line = (f"Route kept: {_fmt(old_cell)} is within one step of the likeliest cell nearby "
                         f"{_fmt(new.path[-1])}.")
    elif old is not None and old.actions != new.actions:
        # paired: the same layouts price both routes' next actions; switch only when the new one is shorter by
        # the margin (and the standard errors of the difference asked for)
        steps = config.sample_hysteresis_steps
        diff = route_costs(layouts, old, steps) - route_costs(layouts, new, steps)
        gain = float(diff.mean()) if diff.size else 0.0
        noise = config.sample_hysteresis_se * float(diff.std(ddof=1)) / np.sqrt(diff.size) if diff.size > 1 else 0.0
        margin = config.sample_hysteresis_margin + noise
        if config.sample_hysteresis_unlikely > margin and not any(
                r.act_cell is not None and layouts.share(r.act_cell) >= config.sample_unlikely_share
                for r in (old, new)):
            margin = config.sample_hysteresis_unlikely  # exploring: neither act cell is likely
        if gain <= margin:
            route, kept = old, True
            what = "one" if not steps else "one's next step" if steps == 1 else f"one's next {steps} steps"
            kept_line = (f"Route kept: the new {what} saved only {max(gain, 0.0):.2f} actions in the same "
                         f"{layouts.size} layouts (margin {margin:.2f}).")
    elif old is not None:
        route = old
    a = route.act_cell
    p_a = float(np.clip(pmf[a], 0.0, 1.0)) if a is not None else 0.0  # as planned (a value outside [0, 1] clipped)
    if explore and a is not None and a != person and layouts.share(a) < config.sample_unlikely_share:
        steps = sum(1 for x in route.actions if x != "act")
        headline = (f"Explore toward {_fmt(a)} (in {steps} step{'s' if steps != 1 else ''}): the likeliest cell "
                    f"nearby (p = {p_a:.2f}); no cell has a target in {config.sample_unlikely_share:.0%} of the "
                    f"likely layouts yet.")
    elif a is not None:
        steps = sum(1 for x in route.actions if x != "act")
        where = "here" if steps == 0 else f"in {steps} step{'s' if steps != 1 else ''}"
        then = next_act(layouts, route, open_cells, max_steps, walls)
        headline = (f"Act at {_fmt(a)} ({where}): a target there in {layouts.share(a):.0%} of the likely layouts"
                    f" (p = {p_a:.2f})" + (f"; then {_fmt(then)}." if then is not None else "."))
    elif route.actions:
        headline = f"Move {' '.join(route.actions[:6])}: no cell is worth acting on yet."
    else:
        headline = "Nothing left to do: no target in the likely layouts."
    return Choice(route=route, old=old, kept=kept, headline=headline, kept_line=kept_line)


__all__ = ["Choice", "choose", "next_act", "plan_route", "route_costs"]
