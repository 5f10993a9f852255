"""The ``hindsight`` person planner: belief sampling and hindsight optimisation.

A few hundred target layouts are drawn from the belief (:mod:`planner.sampling`: exactly the targets left when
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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.config import PlannerConfig
from planner.count import condition_on_count, missing_mass
from planner.explore import explore_goal, explore_score, walk_route
from planner.human import Route
from planner.mdp import MOVE_DELTAS, MOVES
from planner.sampling import sample_any_count, sample_exact
from planner.tour import EXACT_TARGETS, TourTable

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
#: Held-Karp tables are capped at about this many entries (layouts x subsets x targets): fewer layouts for
#: many targets.
TABLE_BUDGET = 300_000


@dataclass(frozen=True, eq=False)
class _Group:
    """Layouts with the same number of targets: their cells ``(M, k)`` (flat indices) and their walks."""

    cells: IntArray
    table: TourTable


@dataclass(eq=False)
class _Walker:
    """The person part-way along a candidate route, in every layout at once: targets still to resolve (bit
    masks per group), detonations so far, actions so far."""

    cell: Cell
    masks: list[IntArray]
    detonated: list[IntArray]
    actions: int = 0
    extra: list[FloatArray] | None = None
    entered: bool = False


_POPCOUNT = np.array([i.bit_count() for i in range(1 << 12)], dtype=np.int64)


def _popcount(x: IntArray, k: int) -> IntArray:
    if k <= 12:
        small: IntArray = _POPCOUNT[x]
        return small
    out: IntArray = ((x[:, None] >> np.arange(k)[None, :]) & 1).sum(axis=1)
    return out


#: On grids of at most this many cells x layouts, each group's bits are tabled for every cell at once.
BIT_TABLE_BUDGET = 1 << 18


def _bit_table(cells: IntArray, n_cells: int) -> IntArray:
    """``(n_cells, M)``: for every cell, each layout's bit of the target there (0 if none) (``cells`` ``(M, k)``
    flat indices)."""
    m = int(cells.shape[0])
    table = np.zeros((n_cells, m), dtype=np.int64)
    rows = np.arange(m)
    for j in range(int(cells.shape[1])):
        table[cells[:, j], rows] = np.int64(1) << j  # a layout's cells are distinct
    table.setflags(write=False)
    return table


class Layouts:
    """Sampled target layouts and the hindsight cost of a route in each."""

    def __init__(self, groups: Sequence[_Group], shape: tuple[int, int], *, detonation_cost: float,
                 pmf: FloatArray | None = None, enter_cost: float = 0.0, pass_risk: float = 0.0) -> None:
        self.groups = tuple(groups)
        self.shape = shape
        self.detonation_cost = detonation_cost
        self.size = sum(int(g.cells.shape[0]) for g in self.groups)
        # stepping onto a cell this likely commits the person to act there (leaving would cost more)
        self.commits = (np.asarray(pmf, dtype=np.float64) > 1.0 / (1.0 + detonation_cost)) if pmf is not None \
            else np.zeros(shape, dtype=np.bool_)
        self.enter_cost = enter_cost
        self.pass_risk = pass_risk
        self._bits: dict[tuple[int, int], IntArray] = {}
        self._bit_tables: dict[int, IntArray] = {}

    @classmethod
    def draw(cls, pmf: FloatArray, *, count: int | None, n_samples: int, rng: np.random.Generator,
             person: Cell, detonation_cost: float, enter_cost: float = 0.0, pass_risk: float = 0.0,
             whole_grid_cells: int = 128 * 128, window_targets: float = 6.0) -> Layouts:
        """Layouts on the live cells of ``pmf`` ``(rows, cols)`` with ``count`` targets left (None: unknown).

        With a known count on a grid of at most ``whole_grid_cells`` cells: exactly ``count`` targets on the
        whole grid. Otherwise (unknown count, or a large grid): layouts of a window around the person, the
        largest of radius 4, 8, ..., 64 expected to hold at most ``window_targets`` (radius 4 at least), the
        count in the window drawn too; targets beyond the window are left to later plans.
        """
        shape = (int(pmf.shape[0]), int(pmf.shape[1]))
        full = np.asarray(pmf, dtype=np.float64)
        r0, c0 = 0, 0
        if count is not None and full.size <= whole_grid_cells:
            flat = full.ravel()
            k = min(count, int(np.count_nonzero(flat > 0)))
            by_count = {k: sample_exact(flat, k, _budget(n_samples, k), rng)}
            sub_cols = shape[1]
        else:
            r0, r1, c0, c1 = _sampling_window(full, person, window_targets)
            sub = full[r0:r1, c0:c1]
            sub_cols = c1 - c0
            by_count = sample_any_count(sub.ravel(), n_samples, rng)
        groups = []
        for k, local in sorted(by_count.items()):
            local = local[:_budget(local.shape[0], k)]
            rc = np.stack([local // sub_cols + r0, local % sub_cols + c0], axis=-1)
            cells = rc[..., 0] * shape[1] + rc[..., 1]
            groups.append(_Group(cells=cells, table=TourTable(rc, start=person, grid=shape)))
        return cls(groups, shape, detonation_cost=detonation_cost, pmf=np.asarray(pmf).reshape(shape),
                   enter_cost=enter_cost, pass_risk=pass_risk)

    # -- the walker -------------------------------------------------------------------------------------------
    def start(self, cell: Cell) -> _Walker:
        return _Walker(cell=cell, masks=[np.full(g.cells.shape[0], g.table.full, dtype=np.int64) for g in self.groups],
                       detonated=[np.zeros(g.cells.shape[0], dtype=np.int64) for g in self.groups])

    def _bit(self, g: _Group, cell: Cell) -> IntArray:
        """``(M,)``: each layout's bit of the target on ``cell`` (0 if none there)."""
        flat = cell[0] * self.shape[1] + cell[1]
        key = (id(g), flat)
        out = self._bits.get(key)
        if out is None:
            table = self._bit_tables.get(id(g))
            if table is None and self.shape[0] * self.shape[1] * g.cells.shape[0] <= BIT_TABLE_BUDGET:
                table = self._bit_tables[id(g)] = _bit_table(g.cells, self.shape[0] * self.shape[1])
            if table is not None:
                out = table[flat]
            else:
                hit = g.cells == flat
                out = (hit.astype(np.int64) << np.arange(g.cells.shape[1], dtype=np.int64)[None, :]).sum(axis=1)
            self._bits[key] = out
        return out

    def _left(self, w: _Walker) -> tuple[list[IntArray], list[IntArray]]:
        """Each group's masks and detonations once the person steps off ``w.cell``: a target left there unacted
        detonates."""
        masks, det = [], []
        for g, m, d in zip(self.groups, w.masks, w.detonated, strict=True):
            boom = self._bit(g, w.cell) & m
            masks.append(m & ~boom)
            det.append(d + _popcount(boom, g.table.k))
        return masks, det

    def _extra_on(self, w: _Walker, to: Cell) -> list[FloatArray] | None:
        """The walker's extra charges after stepping onto ``to`` (None: none anywhere): where no target is there,
        the act a likely cell commits the person to is wasted."""
        if not (self.enter_cost > 0 and bool(self.commits[to])):
            return w.extra
        return [(w.extra[i] if w.extra is not None else 0.0) + self.enter_cost * ((self._bit(g, to) & m) == 0)
                for i, (g, m) in enumerate(zip(self.groups, w.masks, strict=True))]

    def moved(self, w: _Walker, to: Cell) -> _Walker:
        """Step from ``w.cell`` to ``to``: a target left behind unacted detonates."""
        return self.step(w, [to], act=False)[0]

    def acted(self, w: _Walker) -> _Walker:
        return self.step(w, [], act=True)[0]

    def step(self, w: _Walker, dests: Sequence[Cell], *, act: bool) -> list[_Walker]:
        """The walkers one action on from ``w``: acting on ``w.cell`` (first, if ``act``), then stepping onto each
        of ``dests``. Either way no target is left on ``w.cell`` (acted on, or gone off), so they share their
        masks (and the moves their detonations): :meth:`costs_of` prices them together."""
        masks, det = self._left(w)
        out = [_Walker(cell=w.cell, masks=masks, detonated=list(w.detonated), actions=w.actions + 1,
                       extra=w.extra)] if act else []
        return out + [_Walker(cell=to, masks=masks, detonated=det, actions=w.actions + 1, extra=self._extra_on(w, to),
                              entered=True) for to in dests]

    def costs(self, w: _Walker) -> FloatArray:
        """``(layouts,)``: actions so far, detonation costs, one act per target left and the walk through them."""
        out: FloatArray = self.costs_of([w])[0]
        return out

    def costs_of(self, walkers: Sequence[_Walker]) -> FloatArray:
        """``(len(walkers), layouts)``: :meth:`costs` of walkers with the same masks and actions (those of one
        :meth:`step`, or one walker), priced together."""
        if not self.size:
            return np.zeros((len(walkers), 0))
        first = walkers[0]
        cells = [w.cell for w in walkers]
        # per group, for each walker that may pass risky: the layouts with a target still on its cell
        rows = [row for row, w in enumerate(walkers) if self._may_pass(w)]
        here = [{row: (self._bit(g, cells[row]) & m) != 0 for row in rows}
                for g, m in zip(self.groups, first.masks, strict=True)]
        risky = {row for row in rows if self._passing(sum(int(np.count_nonzero(h[row])) for h in here))}
        parts = []
        for i, (g, m) in enumerate(zip(self.groups, first.masks, strict=True)):
            pop = _popcount(m, g.table.k)
            bases: dict[int, FloatArray] = {}
            for w in walkers:  # the detonations differ between acting and moving on
                d = w.detonated[i]
                if id(d) not in bases:
                    bases[id(d)] = first.actions + self.detonation_cost * d + pop
            base = bases[id(first.detonated[i])] if len(bases) == 1 else np.stack(
                [bases[id(w.detonated[i])] for w in walkers])
            cost = base + g.table.walks(cells, m)
            for row, w in enumerate(walkers):
                if row in risky:  # the person will walk on without acting: where a target is here, it goes off
                    cost[row] = cost[row] + self.pass_risk * self.detonation_cost * here[i][row]
                if w.extra is not None:
                    cost[row] = cost[row] + w.extra[i]
            parts.append(cost)
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    def _may_pass(self, w: _Walker) -> bool:
        """Whether a risky pass is priced at all for the walker: it just stepped onto its cell, and passing is
        charged (``pass_risk`` and the detonation cost above 0)."""
        return bool(self.pass_risk) and w.entered and self.detonation_cost > 0

    def _passing(self, hits: int) -> bool:
        """Whether a walker that just stepped onto a cell will leave it without acting (``hits``, the layouts
        with a target left there, fewer than ``1 / detonation_cost`` of them): the clairvoyant walk acts there
        only in the layouts with a target, the person cannot tell which."""
        return 0.0 < hits / self.size < 1.0 / self.detonation_cost

    def share(self, cell: Cell, w: _Walker | None = None) -> float:
        """The share of the layouts with a target still on ``cell`` (given the walker's progress)."""
        if not self.size:
            return 0.0
        hits = 0
        for i, g in enumerate(self.groups):
            bit = self._bit(g, cell)
            if w is not None:
                bit = bit & w.masks[i]
            hits += int(np.count_nonzero(bit))
        return hits / self.size

    def anything_left(self, w: _Walker) -> bool:
        return any(bool(np.any(m)) for m in w.masks)


#: Layouts of more than EXACT_TARGETS targets (heuristic walks, one order per layout) are capped at this many.
HEURISTIC_LAYOUTS = 48


def _budget(n: int, k: int) -> int:
    if k > EXACT_TARGETS:
        return min(n, HEURISTIC_LAYOUTS)
    return min(n, max(16, TABLE_BUDGET // ((1 << k) * k))) if k else n


def _sampling_window(pmf: FloatArray, person: Cell, targets: float) -> tuple[int, int, int, int]:
    """The largest window of radius 4, 8, ..., 64 around the person expected to hold at most ``targets``
    (radius 4 at least): few enough targets that the layouts' walks stay exact."""
    rows, cols = pmf.shape
    best: tuple[int, int, int, int] | None = None
    for radius in (4, 8, 16, 32, 64):
        r0, r1 = max(0, person[0] - radius), min(rows, person[0] + radius + 1)
        c0, c1 = max(0, person[1] - radius), min(cols, person[1] + radius + 1)
        if best is not None and float(pmf[r0:r1, c0:c1].sum()) > targets:
            break
        best = (r0, r1, c0, c1)
        if r1 - r0 == rows and c1 - c0 == cols:
            break
    assert best is not None
    return best


def _moves_from(shape: tuple[int, int], cell: Cell, walls: BoolArray | None) -> list[tuple[str, Cell]]:
    out = []
    for name, (dr, dc) in zip(MOVES, MOVE_DELTAS, strict=True):
        r, c = cell[0] + dr, cell[1] + dc
        if 0 <= r < shape[0] and 0 <= c < shape[1] and (walls is None or not walls[r, c]):
            out.append((name, (r, c)))
    return out


def plan_route(layouts: Layouts, start: Cell, open_cells: BoolArray, *, max_steps: int,
               walker: _Walker | None = None, walls: BoolArray | None = None) -> tuple[Route, float]:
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


def _follow(layouts: Layouts, route: Route, steps: int = 0) -> _Walker:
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
    explore = _exploring(layouts, new, config)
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
    if explore and old is not None and old.actions != new.actions:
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
    if explore and a is not None and a != person and layouts.share(a) < config.sample_unlikely_share:
        steps = sum(1 for x in route.actions if x != "act")
        headline = (f"Explore toward {_fmt(a)} (in {steps} step{'s' if steps != 1 else ''}): the likeliest cell "
                    f"nearby (p = {pmf[a]:.2f}); no cell has a target in {config.sample_unlikely_share:.0%} of the "
                    f"likely layouts yet.")
    elif a is not None:
        steps = sum(1 for x in route.actions if x != "act")
        where = "here" if steps == 0 else f"in {steps} step{'s' if steps != 1 else ''}"
        then = next_act(layouts, route, open_cells, max_steps, walls)
        headline = (f"Act at {_fmt(a)} ({where}): a target there in {layouts.share(a):.0%} of the likely layouts"
                    f" (p = {pmf[a]:.2f})" + (f"; then {_fmt(then)}." if then is not None else "."))
    elif route.actions:
        headline = f"Move {' '.join(route.actions[:6])}: no cell is worth acting on yet."
    else:
        headline = "Nothing left to do: no target in the likely layouts."
    return Choice(route=route, old=old, kept=kept, headline=headline, kept_line=kept_line)


__all__ = ["Choice", "Layouts", "choose", "next_act", "plan_route", "route_costs"]
