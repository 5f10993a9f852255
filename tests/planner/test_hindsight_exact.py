"""The ``hindsight`` planner on hand-made layouts: the cost of a route in each layout action by action (acts,
walks, detonations, the committed step and the risky pass), the route it picks and its tie order, the layout
budget and window, and every line of its explanation word for word."""

from __future__ import annotations

import numpy as np
import pytest

from planner import PlannerConfig
from planner.hindsight import choose, next_act, plan_route, route_costs
from planner.layouts import (
    HEURISTIC_LAYOUTS,
    TABLE_BUDGET,
    Group,
    Layouts,
    _budget,
    _popcount,
    _sampling_window,
)
from planner.human import Route
from planner.tour import TourTable, heuristic_order

Cell = tuple[int, int]


def _layouts(per_layout: list[list[Cell]], shape: tuple[int, int] = (3, 3), **kw: object) -> Layouts:
    """One group per number of targets, in the order given."""
    groups: dict[int, list[list[Cell]]] = {}
    for targets in per_layout:
        groups.setdefault(len(targets), []).append(targets)
    out = []
    for k in sorted(groups):
        rc = np.array(groups[k], dtype=np.int64).reshape(len(groups[k]), k, 2)
        out.append(Group(cells=rc[..., 0] * shape[1] + rc[..., 1], table=TourTable(rc)))
    kw.setdefault("detonation_cost", 20.0)
    return Layouts(out, shape, **kw)  # type: ignore[arg-type]


def test_a_routes_cost_counts_actions_acts_left_walks_and_detonations() -> None:
    lay = _layouts([[(0, 2), (2, 2)]])
    w = lay.start((0, 0))
    assert lay.costs(w).tolist() == [2 + 4]  # two acts left and the walk (0,0) -> (0,2) -> (2,2)
    w = lay.moved(w, (0, 1))
    assert (w.cell, w.actions, lay.costs(w).tolist()) == ((0, 1), 1, [1 + 2 + 3])
    w = lay.moved(w, (0, 2))
    on_target = w
    w = lay.acted(w)
    assert (w.cell, w.actions, lay.costs(w).tolist()) == ((0, 2), 3, [3 + 1 + 2])
    assert lay.share((0, 2), w) == 0.0 and lay.share((2, 2), w) == 1.0 and lay.share((0, 2)) == 1.0
    w = lay.moved(w, (1, 2))
    assert lay.costs(w).tolist() == [4 + 1 + 1]
    # stepping off a target without acting sets it off: 20 actions, and it is no longer to be walked to
    off = lay.moved(on_target, (1, 2))
    assert off.detonated[0].tolist() == [1]
    assert lay.costs(off).tolist() == [3 + 20 + 1 + 1]
    assert lay.anything_left(off)
    assert not lay.anything_left(lay.acted(lay.moved(lay.moved(off, (2, 2)), (2, 2))))


def test_layouts_of_different_counts_are_priced_side_by_side() -> None:
    lay = _layouts([[(2, 2)], [(0, 1), (1, 0)], [(0, 2), (2, 0)]], detonation_cost=5.0)
    assert lay.size == 3 and len(lay.groups) == 2
    w = lay.start((0, 0))
    assert lay.costs(w).tolist() == [1 + 4, 2 + 1 + 2, 2 + 2 + 4]
    w = lay.moved(lay.moved(w, (0, 1)), (0, 0))  # over (0, 1) without acting: it goes off in layout 2
    assert lay.costs(w).tolist() == [2 + 1 + 4, 2 + 5 + 1 + 1, 2 + 2 + 6]
    assert lay.share((0, 1)) == pytest.approx(1 / 3)


def test_stepping_onto_a_likely_cell_commits_the_person_to_act_there() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = 0.05  # above 1 / (1 + 20): leaving it would cost more than the act
    pmf[1, 0] = 0.04  # below: no commitment
    lay = _layouts([[(0, 1)], [(2, 2)]], pmf=pmf, enter_cost=3.0)
    w = lay.start((0, 0))
    assert lay.costs(lay.moved(w, (0, 1))).tolist() == [1 + 1 + 0, 1 + 1 + 3 + 3]
    assert lay.costs(lay.moved(w, (1, 0))).tolist() == [1 + 1 + 2, 1 + 1 + 3]
    # without an enter cost nothing is charged
    free = _layouts([[(0, 1)], [(2, 2)]], pmf=pmf)
    assert free.costs(free.moved(free.start((0, 0)), (0, 1))).tolist() == [1 + 1 + 0, 1 + 1 + 3]


def test_passing_over_a_cell_rarely_holding_a_target_is_charged_its_risk() -> None:
    # one layout in 30 has its target on (0, 1): the person would walk on without acting
    per = [[(0, 1)]] + [[(2, 2)]] * 29
    lay = _layouts(per, pass_risk=0.5)
    w = lay.moved(lay.start((0, 0)), (0, 1))
    costs = lay.costs(w)
    assert costs[0] == 1 + 1 + 0 + 0.5 * 20 and costs[1] == 1 + 1 + 3
    assert lay.costs(lay.start((0, 0)))[0] == 1 + 1  # not charged where the person starts
    # one in 20 is not rare enough (the act is worth it); nor is any cell without pass_risk or detonation cost
    common = _layouts([[(0, 1)]] + [[(2, 2)]] * 19, pass_risk=0.5)
    assert common.costs(common.moved(common.start((0, 0)), (0, 1)))[0] == 1 + 1
    for kw in ({"pass_risk": 0.0}, {"pass_risk": 0.5, "detonation_cost": 0.0}):
        calm = _layouts(per, **kw)
        assert calm.costs(calm.moved(calm.start((0, 0)), (0, 1)))[0] == 1 + 1
    # a cell no layout holds a target on is not risky either
    none = _layouts([[(2, 2)]] * 30, pass_risk=0.5)
    assert none.costs(none.moved(none.start((0, 0)), (0, 1)))[0] == 1 + 1 + 3


def test_the_route_goes_straight_to_the_target_and_ties_go_to_act_then_n_s_e_w() -> None:
    open_cells = np.ones((3, 3), bool)
    route, cost = plan_route(_layouts([[(0, 2)]]), (0, 0), open_cells, max_steps=9)
    assert (route.actions, route.path, cost) == (("E", "E", "act"), ((0, 0), (0, 1), (0, 2)), 3.0)
    # (1, 1) from (0, 0): south or east first cost the same: south first
    route, _ = plan_route(_layouts([[(1, 1)]]), (0, 0), open_cells, max_steps=9)
    assert route.actions == ("S", "E", "act")
    # from (1, 1) to (1, 1) - nothing to walk: act at once; from the centre to a corner: N before W
    route, _ = plan_route(_layouts([[(0, 0)]]), (1, 1), open_cells, max_steps=9)
    assert route.actions == ("N", "W", "act")
    route, _ = plan_route(_layouts([[(2, 2)]]), (1, 1), open_cells, max_steps=9)
    assert route.actions == ("S", "E", "act")
    route, _ = plan_route(_layouts([[(1, 1)]]), (1, 1), open_cells, max_steps=9)
    assert route.actions == ("act",) and route.act_cell == (1, 1)


def test_the_route_never_acts_where_it_may_not_or_no_layout_has_a_target_and_stops_at_max_steps() -> None:
    lay = _layouts([[(0, 2)]])
    closed = np.ones((3, 3), bool)
    closed[0, 2] = False  # resolved: no act there
    route, _ = plan_route(lay, (0, 0), closed, max_steps=9)
    assert "act" not in route.actions
    assert len(route.path) == len(set(route.path))  # never back onto a cell of the route
    short, _ = plan_route(lay, (0, 0), np.ones((3, 3), bool), max_steps=1)
    assert short.actions == ("E",) and short.path == ((0, 0), (0, 1))
    # nothing left in any layout: no action, the cost of standing there
    done, cost = plan_route(_layouts([[]] * 2), (1, 1), np.ones((3, 3), bool), max_steps=9)
    assert (done.actions, done.path, cost) == ((), ((1, 1),), 0.0)


def test_walls_keep_the_route_out() -> None:
    walls = np.zeros((3, 3), bool)
    walls[0, 1] = walls[1, 1] = True
    route, _ = plan_route(_layouts([[(0, 2)]]), (0, 0), np.ones((3, 3), bool), max_steps=9, walls=walls)
    assert route.actions == ("S", "S", "E", "E", "N", "N", "act")


def test_route_costs_price_the_first_steps_then_the_best_walk_on() -> None:
    lay = _layouts([[(0, 2), (2, 0)]])
    route = Route(start=(0, 0), actions=("E", "E", "act"), path=((0, 0), (0, 1), (0, 2)))
    assert route_costs(lay, route).tolist() == [3 + 1 + 4]
    assert route_costs(lay, route, 1).tolist() == [1 + 2 + 1 + 4]  # from (0, 1): (0, 2) then (2, 0)
    assert next_act(lay, route, np.ones((3, 3), bool), 9) == (2, 0)
    assert (
        next_act(lay, Route(start=(0, 0), actions=("E",), path=((0, 0), (0, 1))), np.ones((3, 3), bool), 9)
        is None
    )
    only = _layouts([[(0, 2)]])
    assert next_act(only, route, np.ones((3, 3), bool), 9) is None  # nothing left after its act


def test_the_layout_budget_and_the_popcount() -> None:
    assert (TABLE_BUDGET, HEURISTIC_LAYOUTS) == (300_000, 48)
    assert _budget(256, 0) == 256
    assert _budget(256, 4) == 256 and _budget(10**6, 4) == 300_000 // 64
    assert _budget(10**6, 8) == 300_000 // (256 * 8) == 146
    assert _budget(10**6, 12) == 16  # 300_000 // (4096 * 12) = 6, but 16 layouts at least
    assert _budget(100, 12) == 16 and _budget(10, 12) == 10
    assert _budget(256, 13) == 48 and _budget(30, 13) == 30
    x = np.array([0, 1, 0b1011, (1 << 13) - 1, 1 << 12], dtype=np.int64)
    assert _popcount(x, 14).tolist() == [0, 1, 3, 13, 1]
    assert _popcount(x[:3], 12).tolist() == [0, 1, 3]


def test_the_sampling_window_is_the_largest_radius_expected_to_hold_few_targets() -> None:
    pmf = np.full((200, 200), 0.001)
    # radius 4: 81 cells (0.081 expected), 8: 289, 16: 1089, 32: 4225 (4.2), 64: 16641 (16.6 > 6)
    assert _sampling_window(pmf, (100, 100), 6.0) == (68, 133, 68, 133)
    assert _sampling_window(pmf, (100, 100), 0.01) == (96, 105, 96, 105)  # radius 4 at least
    assert _sampling_window(pmf, (0, 0), 6.0) == (0, 65, 0, 65)  # clipped at the grid's corner: 4225 cells
    small = np.full((10, 12), 0.001)
    assert _sampling_window(small, (5, 5), 6.0) == (0, 10, 0, 12)  # the whole grid: no larger radius tried
    assert _sampling_window(small, (5, 5), 0.0) == (1, 10, 1, 10)


# -- choose: the recommendation and its words ----------------------------------------------------------------
HS = PlannerConfig(variant="hindsight", samples=16)


def _choose(pmf: np.ndarray, person: Cell, count: int | None, old: Route | None = None,
            config: PlannerConfig = HS, resolved: np.ndarray | None = None, walls: np.ndarray | None = None):  # fmt: skip
    return choose(pmf, np.zeros(pmf.shape, bool) if resolved is None else resolved, person, count=count, old=old,
                  config=config, rng=np.random.default_rng(0), walls=walls)  # fmt: skip


def test_the_headline_names_the_act_cell_its_share_its_probability_and_the_next_act() -> None:
    pmf = np.zeros((3, 5))
    pmf[2, 4] = pmf[0, 4] = 1.0
    c = _choose(pmf, (0, 0), 2)
    assert c.route.act_cell == (0, 4) and not c.kept and c.kept_line is None and c.old is None
    assert (
        c.headline
        == "Act at (0, 4) (in 4 steps): a target there in 100% of the likely layouts (p = 1.00); then (2, 4)."
    )
    one = _choose(pmf, (0, 3), 2)
    assert one.headline.startswith("Act at (0, 4) (in 1 step): ")
    here = _choose(pmf, (2, 4), 2)
    assert (
        here.headline
        == "Act at (2, 4) (here): a target there in 100% of the likely layouts (p = 1.00); then (0, 4)."
    )
    last = pmf.copy()
    last[0, 4] = 0.0
    alone = _choose(last, (2, 2), 1)
    assert (
        alone.headline
        == "Act at (2, 4) (in 2 steps): a target there in 100% of the likely layouts (p = 1.00)."
    )


def test_the_headline_when_there_is_nothing_to_act_on_yet_or_at_all() -> None:
    pmf = np.zeros((1, 9))
    pmf[0, 8] = 1.0
    far = _choose(pmf, (0, 0), 1, config=HS.with_(max_rollout=3))
    assert far.route.actions == ("E", "E", "E")
    assert far.headline == "Move E E E: no cell is worth acting on yet."
    longer = _choose(pmf, (0, 0), 1, config=HS.with_(max_rollout=7))
    assert longer.headline == "Move E E E E E E: no cell is worth acting on yet."  # the first six moves
    nothing = _choose(np.zeros((3, 3)), (1, 1), None)
    assert (
        nothing.route.actions == ()
        and nothing.headline == "Nothing left to do: no target in the likely layouts."
    )
    # resolved cells and walls hold no target
    res = np.zeros((1, 9), bool)
    res[0, 8] = True
    assert _choose(pmf, (0, 0), None, resolved=res).headline.startswith("Nothing left to do")
    assert _choose(pmf, (0, 0), None, walls=res).headline.startswith("Nothing left to do")


def _diagonal() -> tuple[np.ndarray, Route]:
    """A target surely at (1, 1); the old route goes east first, the fresh one south first (the same cost)."""
    pmf = np.zeros((3, 3))
    pmf[1, 1] = 1.0
    return pmf, Route(start=(0, 0), actions=("E", "S", "act"), path=((0, 0), (0, 1), (1, 1)))


@pytest.mark.parametrize(("steps", "what"), [(0, "one"), (1, "one's next step"), (2, "one's next 2 steps")])
def test_a_kept_route_says_what_the_new_one_would_have_saved(steps: int, what: str) -> None:
    pmf, old = _diagonal()
    cfg = HS.with_(sample_hysteresis_steps=steps)
    assert _choose(pmf, (0, 0), 1, config=cfg).route.actions == ("S", "E", "act")
    c = _choose(pmf, (0, 0), 1, old=old, config=cfg)
    assert c.kept and c.route == old and c.old == old
    assert c.kept_line == (
        f"Route kept: the new {what} saved only 0.00 actions in the same 16 layouts (margin 0.10)."
    )


def test_a_clear_gain_switches_and_the_margin_includes_the_standard_errors() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = 1.0
    old = Route(start=(0, 0), actions=("S", "E", "N", "act"), path=((0, 0), (1, 0), (1, 1), (0, 1)))
    c = _choose(pmf, (0, 0), 1, old=old)
    assert not c.kept and c.route.actions == ("E", "act") and c.kept_line is None and c.old == old
    # a margin of 2 actions keeps it: the new route's first step saves exactly 2
    kept = _choose(pmf, (0, 0), 1, old=old, config=HS.with_(sample_hysteresis_margin=2.0))
    assert kept.kept and kept.kept_line == (
        "Route kept: the new one's next step saved only 2.00 actions in the same 16 layouts (margin 2.00)."
    )
    switched = _choose(pmf, (0, 0), 1, old=old, config=HS.with_(sample_hysteresis_margin=1.99))
    assert not switched.kept


def test_an_old_route_that_no_longer_fits_is_dropped() -> None:
    pmf, old = _diagonal()
    assert _choose(pmf, (0, 0), 1, old=old).kept
    elsewhere = Route(start=(0, 1), actions=("S", "act"), path=((0, 1), (1, 1)))
    assert _choose(pmf, (0, 0), 1, old=elsewhere).old is None
    resolved = np.zeros((3, 3), bool)
    resolved[1, 1] = True
    assert _choose(pmf, (0, 0), 1, old=old, resolved=resolved).old is None
    off = Route(start=(0, 0), actions=("N", "act"), path=((0, 0), (-1, 0)))
    assert _choose(pmf, (0, 0), 1, old=off).old is None
    off_east = Route(start=(0, 0), actions=("E", "E", "E", "W", "act"),
                     path=((0, 0), (0, 1), (0, 2), (0, 3), (0, 2)))  # fmt: skip
    assert _choose(pmf, (0, 0), 1, old=off_east).old is None
    acts_off = Route(start=(0, 0), actions=("E", "E", "E", "act"), path=((0, 0), (0, 1), (0, 2), (0, 3)))
    assert _choose(pmf, (0, 0), 1, old=acts_off).old is None  # its act cell off the grid (14ebe1d)
    walls = np.zeros((3, 3), bool)
    walls[0, 1] = True
    assert _choose(pmf, (0, 0), 1, old=old, walls=walls).old is None
    assert _choose(pmf, (0, 0), 1, old=Route(start=(0, 0), actions=(), path=((0, 0),))).old is None
    # the same route as the fresh one: not "kept", just the route
    same = Route(start=(0, 0), actions=("S", "E", "act"), path=((0, 0), (1, 0), (1, 1)))
    c = _choose(pmf, (0, 0), 1, old=same)
    assert c.route == same and c.old == same and not c.kept and c.kept_line is None


def test_layouts_hold_the_known_count_on_a_small_grid_and_a_window_otherwise() -> None:
    pmf = np.full((20, 20), 0.02)
    rng = np.random.default_rng(1)
    whole = Layouts.draw(pmf, count=3, n_samples=40, rng=rng, person=(10, 10), detonation_cost=20.0)
    assert [g.cells.shape for g in whole.groups] == [(40, 3)]
    assert whole.groups[0].cells.max() >= 0 and whole.size == 40
    # more targets asked than cells can hold one: as many as can
    few = np.zeros((4, 4))
    few[0, 0] = few[3, 3] = 0.5
    capped = Layouts.draw(few, count=3, n_samples=5, rng=rng, person=(0, 0), detonation_cost=20.0)
    assert [g.cells.shape for g in capped.groups] == [(5, 2)]
    assert capped.groups[0].cells.tolist() == [[0, 15]] * 5
    # a grid above whole_grid_cells: a window of radius 4 (81 cells, 1.6 expected) .. 8 (289, 5.8) around
    # the person, the count drawn; every target inside it
    win = Layouts.draw(pmf, count=3, n_samples=64, rng=rng, person=(10, 10), detonation_cost=20.0,
                       whole_grid_cells=100)  # fmt: skip
    assert win.size == 64
    for g in win.groups:
        rows, cols = g.cells // 20, g.cells % 20
        assert rows.min() >= 2 and rows.max() <= 18 and cols.min() >= 2 and cols.max() <= 18
        assert g.table.targets.tolist() == np.stack([rows, cols], axis=-1).tolist()


def test_a_cell_exactly_at_the_commit_probability_does_not_commit() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = 1.0 / (1.0 + 20.0)
    lay = _layouts([[(2, 2)]], pmf=pmf, enter_cost=3.0)
    assert lay.costs(lay.moved(lay.start((0, 0)), (0, 1))).tolist() == [1 + 1 + 3]
    pmf[0, 1] = np.nextafter(pmf[0, 1], 1.0)
    lay = _layouts([[(2, 2)]], pmf=pmf, enter_cost=3.0)
    assert lay.costs(lay.moved(lay.start((0, 0)), (0, 1))).tolist() == [1 + 1 + 3 + 3]
    no_pmf = _layouts([[(2, 2)]], enter_cost=3.0)
    assert no_pmf.costs(no_pmf.moved(no_pmf.start((0, 0)), (0, 1))).tolist() == [1 + 1 + 3]
    assert _layouts([]).share((0, 0)) == 0.0


def test_layouts_only_put_targets_on_live_cells_in_the_whole_grid_and_in_a_window() -> None:
    rr, cc = np.indices((20, 20))
    pmf = np.where((rr + 2 * cc) % 5 == 0, 0.2, 0.0)  # 80 live cells, 16 targets expected
    rng = np.random.default_rng(2)
    for whole_grid_cells, count in ((400, 4), (399, 4), (400, None)):
        lay = Layouts.draw(pmf, count=count, n_samples=32, rng=rng, person=(9, 11), detonation_cost=20.0,
                           whole_grid_cells=whole_grid_cells)  # fmt: skip
        cells = np.concatenate([g.cells.ravel() for g in lay.groups])
        assert cells.size and np.all(pmf.ravel()[cells] > 0), whole_grid_cells
        for g in lay.groups:
            assert g.table.targets.tolist() == np.stack([g.cells // 20, g.cells % 20], axis=-1).tolist()
        if whole_grid_cells == 400 and count is not None:
            assert [g.cells.shape for g in lay.groups] == [(32, 4)]  # the whole grid, exactly the count
        else:
            rows, cols = cells // 20, cells % 20
            # the window of radius 4 (81 cells around (9, 11), 3.2 targets expected; radius 8 would hold 11.6)
            assert rows.min() >= 5 and rows.max() <= 13 and cols.min() >= 7 and cols.max() <= 15
            assert sum(g.cells.shape[0] for g in lay.groups) == 32


def test_popcount_on_both_sides_of_its_table() -> None:
    x = np.array([0, (1 << 13) - 1, 1 << 12, 0b1010101], dtype=np.int64)
    assert _popcount(x, 13).tolist() == [0, 13, 1, 4]
    assert _popcount(x[3:], 12).tolist() == [4] and _popcount(np.array([4095]), 12).tolist() == [12]


def test_by_default_nothing_is_charged_for_entering_or_passing() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = 0.5
    lay = Layouts(_layouts([[(0, 1)]] + [[(2, 2)]] * 29).groups, (3, 3), detonation_cost=20.0, pmf=pmf)
    assert (lay.enter_cost, lay.pass_risk) == (0.0, 0.0)
    costs = lay.costs(lay.moved(lay.start((0, 0)), (0, 1)))
    assert costs[0] == 1 + 1 and costs[1] == 1 + 1 + 3
    drawn = Layouts.draw(
        pmf, count=1, n_samples=4, rng=np.random.default_rng(0), person=(0, 0), detonation_cost=20.0
    )
    assert (drawn.enter_cost, drawn.pass_risk) == (0.0, 0.0)


def test_an_enter_cost_below_one_is_charged_and_stays_charged_along_the_route() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = 0.5
    lay = _layouts([[(0, 1)], [(2, 2)]], pmf=pmf, enter_cost=0.5)
    w = lay.moved(lay.start((0, 0)), (0, 1))
    assert lay.costs(w).tolist() == [1 + 1, 1 + 1 + 3 + 0.5]
    w = lay.moved(w, (0, 2))  # stepped off (0, 1) unacted: it goes off where it was; the charge stays
    assert lay.costs(w).tolist() == [2 + 20, 2 + 1 + 2 + 0.5]


def test_drawn_layouts_commit_on_likely_cells_and_order_many_targets_from_the_person() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = pmf[2, 2] = 0.5
    lay = Layouts.draw(pmf, count=1, n_samples=16, rng=np.random.default_rng(0), person=(0, 0),
                       detonation_cost=20.0, enter_cost=3.0)  # fmt: skip
    costs = lay.costs(lay.moved(lay.start((0, 0)), (0, 1)))
    assert set(costs.tolist()) == {1 + 1 + 0, 1 + 1 + 3 + 3}
    many = np.full((6, 6), 0.4)
    big = Layouts.draw(
        many, count=13, n_samples=4, rng=np.random.default_rng(1), person=(5, 5), detonation_cost=20.0
    )
    (g,) = big.groups
    assert not g.table.exact and g.cells.shape == (4, 13)
    for i in range(4):
        assert g.table.order[i].tolist() == heuristic_order(g.table.targets[i], np.array([5, 5])).tolist()


def test_the_layouts_window_holds_at_most_six_targets_by_default() -> None:
    pmf = np.full(
        (20, 20), 6.5 / 289
    )  # radius 8 around (10, 10): 289 cells, 6.5 targets expected; radius 4: 1.8
    lay = Layouts.draw(pmf, count=None, n_samples=64, rng=np.random.default_rng(3), person=(10, 10),
                       detonation_cost=20.0)  # fmt: skip
    cells = np.concatenate([g.cells.ravel() for g in lay.groups])
    rows, cols = cells // 20, cells % 20
    assert rows.min() >= 6 and rows.max() <= 14 and cols.min() >= 6 and cols.max() <= 14


def test_acting_keeps_what_the_walk_was_charged() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 1] = 0.5
    lay = _layouts([[(0, 1)], [(2, 2)]], pmf=pmf, enter_cost=0.5)
    w = lay.acted(lay.moved(lay.start((0, 0)), (0, 1)))
    assert lay.costs(w).tolist() == [2 + 0, 2 + 1 + 3 + 0.5]


def test_route_costs_follow_the_whole_route_unless_told_how_many_steps() -> None:
    lay = _layouts([[(1, 1)]])
    detour = Route(
        start=(0, 0), actions=("E", "E", "S", "W", "act"), path=((0, 0), (0, 1), (0, 2), (1, 2), (1, 1))
    )
    assert route_costs(lay, detour).tolist() == [5.0]
    assert route_costs(lay, detour, 1).tolist() == [1 + 1 + 1]
    assert route_costs(lay, detour, 3).tolist() == [3 + 1 + 1]


def test_the_sampling_window_radii_axes_and_edges() -> None:
    pmf = np.full((200, 200), 0.001)
    assert _sampling_window(pmf, (100, 100), 2.0) == (84, 117, 84, 117)  # radius 16: 1.09; 32 would hold 4.2
    assert _sampling_window(pmf, (100, 60), 2.0) == (
        84,
        117,
        44,
        77,
    )  # rows from the row, columns from the column
    # exactly the targets asked: still taken
    quarter = np.full((200, 200), 0.25)
    assert _sampling_window(quarter, (100, 100), 289 * 0.25) == (92, 109, 92, 109)
    # all rows (or all columns) covered, but not the whole grid: go on growing
    assert _sampling_window(np.full((10, 200), 0.001), (5, 100), 6.0) == (0, 10, 36, 165)
    assert _sampling_window(np.full((200, 10), 0.001), (100, 5), 6.0) == (36, 165, 0, 10)
    assert _sampling_window(np.full((10, 201), 0.001), (5, 100), 6.0) == (0, 10, 36, 165)
    assert _sampling_window(np.full((201, 10), 0.001), (100, 5), 6.0) == (36, 165, 0, 10)


def test_an_old_route_off_a_non_square_grid_is_dropped() -> None:
    pmf = np.zeros((3, 5))
    pmf[0, 1] = 1.0
    # through row 3, below the last row (inside a 5x5 square): dropped
    low = Route(start=(0, 0), actions=("S", "S", "S", "E", "N", "N", "N", "act"),
                path=((0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (0, 1)))  # fmt: skip
    c = _choose(pmf, (0, 0), 1, old=low)
    assert c.old is None and c.route.actions == ("E", "act")


def test_probabilities_outside_zero_and_one_count_as_zero_and_one() -> None:
    pmf = np.full((20, 20), 0.05)
    pmf[3, 4], pmf[12, 12], pmf[10, 11] = 1.3, -0.2, 0.6
    clipped = np.clip(pmf, 0.0, 1.0)
    for count in (2, None):
        got = _choose(pmf, (10, 10), count, config=HS.with_(samples=64))
        want = _choose(clipped, (10, 10), count, config=HS.with_(samples=64))
        assert got.route == want.route and got.headline.split(" (p = ")[0] == want.headline.split(" (p = ")[0]


def test_a_resolved_or_walled_cell_is_as_good_as_an_empty_one() -> None:
    p = np.random.default_rng(4).uniform(0.05, 0.3, (20, 20))
    resolved = np.zeros((20, 20), bool)
    resolved[10, 11] = resolved[3, 3] = True
    zero = np.where(resolved, 0.0, p)
    for count in (None, 3):
        a = _choose(p, (10, 10), count, resolved=resolved, config=HS.with_(samples=64))
        b = _choose(zero, (10, 10), count, resolved=resolved, config=HS.with_(samples=64))
        assert (a.route, a.headline) == (b.route, b.headline)
        walled = _choose(p, (10, 10), count, walls=resolved, config=HS.with_(samples=64))
        walled_zero = _choose(zero, (10, 10), count, walls=resolved, config=HS.with_(samples=64))
        assert (walled.route, walled.headline) == (walled_zero.route, walled_zero.headline)


def test_walls_block_the_way_not_the_target_and_a_resolved_goal_drops_the_old_route() -> None:
    pmf = np.zeros((3, 5))
    pmf[2, 4] = 1.0
    walls = np.zeros((3, 5), bool)
    walls[0, 2] = walls[1, 2] = True
    c = _choose(pmf, (0, 0), 1, walls=walls)
    assert c.route.actions == ("S", "S", "E", "E", "E", "E", "act")
    assert (
        c.headline == "Act at (2, 4) (in 6 steps): a target there in 100% of the likely layouts (p = 1.00)."
    )
    # with walls given, a route to a resolved cell is still dropped
    goal = np.zeros((3, 5))
    goal[0, 0] = goal[2, 0] = 1.0
    resolved = np.zeros((3, 5), bool)
    resolved[0, 0] = True
    old = Route(start=(1, 0), actions=("N", "act"), path=((1, 0), (0, 0)))
    dropped = _choose(goal, (1, 0), 1, old=old, resolved=resolved, walls=walls)
    assert dropped.old is None and dropped.route.act_cell == (2, 0)


def test_a_long_thin_grid_is_walked_to_its_far_end() -> None:
    pmf = np.zeros((9, 2))
    pmf[8, 1] = 1.0
    c = _choose(pmf, (0, 0), 1)
    assert c.route.act_cell == (8, 1)
    assert (
        c.headline == "Act at (8, 1) (in 9 steps): a target there in 100% of the likely layouts (p = 1.00)."
    )


def test_a_known_count_shapes_the_layouts_and_a_large_grid_draws_the_count() -> None:
    pmf = np.zeros((3, 5))
    pmf[0, 2] = pmf[2, 2] = pmf[1, 4] = 0.5
    cfg = HS.with_(samples=64)
    known = _choose(pmf, (1, 2), 1, config=cfg).headline
    free = _choose(pmf, (1, 2), None, config=cfg).headline
    # exactly one target among three even cells: each holds it in a third of the layouts; free, in a half
    assert (
        known
        == "Act at (1, 4) (in 2 steps): a target there in 34% of the likely layouts (p = 0.50); then (0, 2)."
    )
    assert (
        free
        == "Act at (0, 2) (in 1 step): a target there in 56% of the likely layouts (p = 0.50); then (2, 2)."
    )
    # above local_above_cells the layouts come from the window, the count drawn as without one
    assert _choose(pmf, (1, 2), 1, config=cfg.with_(local_above_cells=10)).headline == free


def _other_way(pmf: np.ndarray, cfg: PlannerConfig) -> Route:
    """The route to the target the fresh plan does not take (two even cells at (0, 2) and (2, 0))."""
    new = _choose(pmf, (0, 0), 1, config=cfg).route
    if new.actions[0] == "E":
        return Route(start=(0, 0), actions=("S", "S", "act"), path=((0, 0), (1, 0), (2, 0)))
    return Route(start=(0, 0), actions=("E", "E", "act"), path=((0, 0), (0, 1), (0, 2)))


@pytest.mark.parametrize(("steps", "line"), [
    (0, "Route kept: the new one saved only 0.16 actions in the same 64 layouts (margin 5.00)."),
    (1, "Route kept: the new one's next step saved only 0.06 actions in the same 64 layouts (margin 5.00)."),
    (2, "Route kept: the new one's next 2 steps saved only 0.12 actions in the same 64 layouts (margin 5.00)."),
])  # fmt: skip
def test_the_kept_lines_gain_prices_both_routes_over_the_same_steps(steps: int, line: str) -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 2] = pmf[2, 0] = 0.5
    cfg = HS.with_(samples=64, sample_hysteresis_steps=steps, sample_hysteresis_margin=5.0)
    assert _choose(pmf, (0, 0), 1, old=_other_way(pmf, cfg), config=cfg).kept_line == line


def test_the_margin_adds_the_standard_errors_of_the_paired_difference() -> None:
    pmf = np.zeros((3, 3))
    pmf[0, 2] = pmf[2, 0] = 0.5
    cfg = HS.with_(samples=64, sample_hysteresis_se=10.0, sample_hysteresis_margin=50.0)
    c = _choose(pmf, (0, 0), 1, old=_other_way(pmf, cfg), config=cfg)
    assert c.kept_line == (
        "Route kept: the new one's next step saved only 0.06 actions in the same 64 layouts (margin 52.52)."
    )
    # one layout: no standard error to add
    one = HS.with_(samples=1, sample_hysteresis_se=10.0, sample_hysteresis_margin=50.0)
    line = _choose(pmf, (0, 0), 1, old=_other_way(pmf, one), config=one).kept_line
    assert line is not None and line.endswith("in the same 1 layouts (margin 50.00).")
    # two layouts: there is one
    two = HS.with_(samples=2, sample_hysteresis_se=10.0, sample_hysteresis_margin=50.0)
    line = _choose(pmf, (0, 0), 1, old=_other_way(pmf, two), config=two).kept_line
    assert line is not None and "in the same 2 layouts" in line and not line.endswith("(margin 50.00).")


def test_no_layouts_cost_nothing_and_plan_nothing() -> None:
    empty = Layouts([], (3, 3), detonation_cost=20.0)
    assert empty.costs(empty.start((1, 1))).tolist() == []
    route, cost = plan_route(empty, (1, 1), np.ones((3, 3), bool), max_steps=9)
    assert (route.start, route.actions, route.path, cost) == ((1, 1), (), ((1, 1),), 0.0)


def test_a_finished_walker_costs_its_actions_and_no_steps_cost_the_start() -> None:
    lay = _layouts([[(1, 1)]])
    done = lay.acted(lay.start((1, 1)))
    route, cost = plan_route(lay, (1, 1), np.ones((3, 3), bool), max_steps=9, walker=done)
    assert (route.start, route.actions, cost) == ((1, 1), (), 1.0)
    route, cost = plan_route(_layouts([[(0, 2)]]), (0, 0), np.ones((3, 3), bool), max_steps=0)
    assert (route.actions, route.path, cost) == ((), ((0, 0),), 1.0 + 2.0)


def test_the_risky_pass_is_not_charged_where_the_person_stands_and_counts_at_a_detonation_cost_of_one() -> (
    None
):
    per = [[(0, 1)]] + [[(2, 2)]] * 29
    lay = _layouts(per, pass_risk=0.5)
    assert lay.costs(lay.start((0, 1)))[0] == 0 + 1 + 0  # standing on it: no pass risk
    one = _layouts([[(0, 1)]] + [[(2, 2)]] * 2, pass_risk=0.5, detonation_cost=1.0)  # share 1/3 < 1/1
    assert one.costs(one.moved(one.start((0, 0)), (0, 1)))[0] == 1 + 1 + 0 + 0.5 * 1.0
