"""Large grids. The ``hindsight`` person exploring (``PlannerConfig.sample_explore_above_cells``): while no act cell
is likely, the route walks to the likeliest cell nearby (the greedy person's rule) instead of a faint cell the
layouts' walks pass first; on small grids and near a likely cell nothing changes. The look-ahead drones reading
ahead on the person's route (``PlannerConfig.lookahead_route_above_cells``): the route's cells weigh
``lookahead_route_weight_large`` instead of ``route_weight``; on small grids nothing changes. A found target first
(``PlannerConfig.sample_bank_above_cells``): while a cell is likely, the route acts there before walking on to a
faint one; on small grids nothing changes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import GuidanceMemory, PlannerConfig, plan_arrays
from planner.errors import ConfigError
from planner.explore import explore_goal, walk_route
from planner.human import Route
from planner.legs import lookahead_value, mars_value
from planner.reach import reachable
from planner.step import Plan

Cell = tuple[int, int]
#: the planner without its large-grid settings (found targets first and the route read ahead are the defaults)
PLAIN = PlannerConfig(variant="hindsight", sample_bank_above_cells=0, lookahead_route_above_cells=0)
EXPLORE = PLAIN.with_(sample_explore_above_cells=16 * 16)
DEFAULT = PlannerConfig(variant="hindsight")


def _plan(pmf: np.ndarray, person: Cell, goals: int, config: PlannerConfig, *,
          memory: GuidanceMemory | None = None, resolved: np.ndarray | None = None) -> Plan:
    return plan_arrays(pmf, pmf == 0 if resolved is None else resolved, person=person, drones={1: (0, 0)},
                       goals_left=goals, fp_rate=0.1, fn_rate=0.01, memory=memory, config=config,
                       targets_known=True)


def _large(present: Cell = (5, 14)) -> np.ndarray:
    """32 x 32, 8 targets: the drones have read the 12 x 12 corner around the person absent (one reading each),
    the rest unread, and one cell east read present once."""
    pmf = np.full((32, 32), 0.0078)
    pmf[:12, :12] = 0.0001
    pmf[present] = 0.074
    return pmf


@settings(max_examples=60, deadline=None)
@given(data=st.data(), rows=st.integers(1, 6), cols=st.integers(1, 6),
       discount=st.floats(0.05, 0.95))
def test_the_goal_is_the_best_discounted_cell_the_person_can_reach(data: st.DataObject, rows: int, cols: int,
                                                                  discount: float) -> None:
    live = np.array(data.draw(st.lists(st.sampled_from([0.0, 0.01, 0.05, 0.3]), min_size=rows * cols,
                                       max_size=rows * cols))).reshape(rows, cols)
    walls = np.array(data.draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols))).reshape(
        rows, cols)
    person = (data.draw(st.integers(0, rows - 1)), data.draw(st.integers(0, cols - 1)))
    walls[person] = False
    live[walls] = 0.0
    goal = explore_goal(live, person, discount=discount, walls=walls)
    near = reachable(walls, person)
    scores = {(r, c): live[r, c] * discount ** (abs(r - person[0]) + abs(c - person[1]))
              for r in range(rows) for c in range(cols) if near[r, c] and (r, c) != person and live[r, c] > 0}
    if not scores:
        assert goal is None
    else:
        assert goal is not None and goal != person and near[goal]
        assert scores[goal] == max(scores.values())
        route = walk_route(person, goal, walls)
        assert route.act_cell == goal and route.path[0] == person and not any(walls[c] for c in route.path)
        assert len(route.actions) - 1 == len(route.path) - 1  # one move per cell, then the act


@pytest.mark.parametrize(("heading", "goal"), [(None, (4, 5)), ("N", (4, 5)), ("S", (6, 5)), ("E", (5, 6)),
                                               ("W", (5, 4))])
def test_among_equally_good_unread_cells_the_person_walks_on(heading: str | None, goal: Cell) -> None:
    # all four neighbours unread and alike: the one along the last move (first in row-major order without one)
    live = np.full((12, 12), 0.0078)
    assert explore_goal(live, (5, 5), discount=0.9, heading=heading) == goal
    live[4, 5] = 0.0079  # a better one is taken whatever the heading
    assert explore_goal(live, (5, 5), discount=0.9, heading="S") == (4, 5)


def test_the_plan_walks_on_the_way_the_person_came() -> None:
    pmf = np.full((32, 32), 8 / 1024)  # nobody has read anything but the person's cell, read absent
    pmf[5, 5] = 0.0001
    for was, here, step in (((4, 5), (5, 5), "S"), ((5, 4), (5, 5), "E"), ((5, 6), (5, 5), "W")):
        g = _plan(pmf, here, 8, EXPLORE, memory=GuidanceMemory(person=was)).guidance
        assert g.actions == (step, "act")


def test_on_a_large_grid_with_nothing_likely_it_walks_to_the_present_reading() -> None:
    pmf = _large()
    plain = _plan(pmf, (3, 3), 8, PLAIN).guidance
    assert plain.act_cell != (5, 14) and plain.explanation[0].startswith("Act at")  # a faint cell on the way
    g = _plan(pmf, (3, 3), 8, EXPLORE).guidance
    assert g.act_cell == (5, 14) and len(g.actions) == 2 + 11 + 1  # straight there, then act
    assert g.explanation[0].startswith("Act at (5, 14) (in 13 steps): a target there in 8% of the likely layouts")
    pmf[5, 14] = 0.02  # fainter (read present and absent): still the best cell nearby, but not a likely one
    g = _plan(pmf, (3, 3), 8, EXPLORE).guidance
    assert g.act_cell == (5, 14)
    assert g.explanation[0] == ("Explore toward (5, 14) (in 13 steps): the likeliest cell nearby (p = 0.02); no "
                                "cell has a target in 5% of the likely layouts yet.")


def test_on_the_present_reading_the_layouts_decide_whether_to_act() -> None:
    pmf = _large()
    assert _plan(pmf, (5, 14), 8, EXPLORE).guidance.actions == ("act",)  # 7% of the layouts: worth an act
    pmf[5, 14] = 0.001  # read absent since: walk on to the next best cell
    g = _plan(pmf, (5, 14), 8, EXPLORE).guidance
    assert g.actions[0] != "act" and g.act_cell != (5, 14)


def test_a_likely_cell_is_named_as_such() -> None:
    pmf = _large()
    pmf[20, 3] = 0.6  # read present twice: the best cell nearby, and a likely one
    g = _plan(pmf, (3, 3), 8, EXPLORE).guidance
    assert g.act_cell == (20, 3) and len(g.actions) == 17 + 1
    assert g.explanation[0].startswith("Act at (20, 3) (in 17 steps): a target there in ")


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), person=st.tuples(st.integers(0, 4), st.integers(0, 8)))
def test_on_the_study_grid_nothing_changes(seed: int, person: Cell) -> None:
    rng = np.random.default_rng(seed)
    pmf = rng.choice([0.0001, 0.002, 0.02, 0.09, 0.4], size=(5, 9))
    a = _plan(pmf, person, 4, PLAIN).guidance
    b = _plan(pmf, person, 4, EXPLORE.with_(sample_explore_above_cells=9 * 5 - 1)).guidance
    c = _plan(pmf, person, 4, EXPLORE).guidance
    assert (a.actions, a.explanation) == (c.actions, c.explanation)
    assert b.actions and b.path[0] == person  # engaged on a 45-cell grid, still a route


def test_exploring_keeps_a_route_within_one_step_of_the_best_and_leaves_a_worse_one() -> None:
    pmf = _large()
    first = _plan(pmf, (3, 3), 8, EXPLORE)
    assert first.guidance.act_cell == (5, 14)  # 13 steps away
    # another present reading, as likely and 12 steps away: within one step's discount, the route is kept
    other = pmf.copy()
    other[13, 5] = 0.074
    assert _plan(other, (3, 3), 8, EXPLORE).guidance.act_cell == (13, 5)  # what a fresh plan would take
    kept = _plan(other, (3, 3), 8, EXPLORE, memory=first.memory).guidance
    assert kept.act_cell == (5, 14) and not kept.changed
    assert any(line == "Route kept: (5, 14) is within one step of the likeliest cell nearby (13, 5)."
               for line in kept.explanation)
    # a fainter reading next to the person scores better (0.03 x 0.9 against 0.074 x 0.9 ** 13): the route moves
    nearer = pmf.copy()
    nearer[4, 3] = 0.03
    moved = _plan(nearer, (3, 3), 8, EXPLORE, memory=first.memory).guidance
    assert moved.act_cell == (4, 3) and moved.changed


@pytest.mark.parametrize(("field", "value", "message"), [
    ("sample_explore_above_cells", -1, "must be >= 0, got -1"),
    ("sample_explore_discount", 1.0, "must be in (0, 1), got 1.0"),
    ("sample_explore_discount", 0.0, "must be in (0, 1), got 0.0"),
    ("lookahead_route_above_cells", -1, "must be >= 0, got -1"),
    ("lookahead_route_weight_large", -0.5, "must be >= 0, got -0.5"),
    ("sample_bank_above_cells", -1, "must be >= 0, got -1"),
    ("sample_bank_share", 0.0, "must be in (0, 1], got 0.0"),
    ("sample_bank_share", 1.5, "must be in (0, 1], got 1.5"),
])
def test_bad_explore_settings_are_refused_by_name(field: str, value: float, message: str) -> None:
    with pytest.raises(ConfigError) as exc:
        EXPLORE.with_(**{field: value})
    assert exc.value.field == field and message in str(exc.value)


def test_the_goal_weighs_the_row_and_the_column_distance_each_from_the_persons_own() -> None:
    # from (0, 3): (0, 1) is 2 steps away, 0.45 x 0.9^2 = 0.3645, beating (3, 3) at 3 steps, 0.4 x 0.9^3 = 0.2916
    live = np.zeros((4, 4))
    live[3, 3], live[0, 1] = 0.4, 0.45
    assert explore_goal(live, (0, 3), discount=0.9) == (0, 1)
    # from (3, 0): (0, 1) at 4 steps, 0.45 x 0.9^4 = 0.2952, still beats (3, 3) at 3, 0.2916; at 0.8 it does not
    assert explore_goal(live, (3, 0), discount=0.9) == (0, 1)
    assert explore_goal(live, (3, 0), discount=0.8) == (3, 3)  # 0.4 x 0.512 = 0.2048 > 0.45 x 0.4096 = 0.1843


READ_AHEAD = PLAIN.with_(lookahead_route_above_cells=16 * 16)


@pytest.mark.parametrize(("shape", "engaged"), [((32, 32), True), ((16, 16), False), ((5, 9), False)])
def test_on_a_large_grid_the_drones_weigh_the_route_by_the_large_weight(shape: tuple[int, int], engaged: bool) -> None:
    rng = np.random.default_rng(3)
    pmf = rng.choice([0.0001, 0.0078, 0.07, 0.4], size=shape)
    resolved = np.zeros(shape, dtype=bool)
    resolved[0, 0] = True
    pmf[0, 0] = 0.0
    route = Route(start=(1, 1), actions=("E", "E", "S", "act"), path=((1, 1), (1, 2), (1, 3), (2, 3)))
    args = (pmf, pmf, resolved, (1, 1), route, 0.1, 0.01)
    value = lookahead_value(*args, READ_AHEAD.with_(lookahead_route_weight_large=3.0), 4.0, True)
    plain = lookahead_value(*args, PLAIN, 4.0, True)
    assert np.array_equal(plain, mars_value(pmf, (1, 1), route, 0.1, 0.01, PLAIN, 4.0))
    if not engaged:  # 256 cells or fewer: exactly as before
        assert np.array_equal(value, plain)
        return
    np.testing.assert_allclose(value, mars_value(pmf, (1, 1), route, 0.1, 0.01, PLAIN.with_(route_weight=3.0), 4.0),
                               rtol=1e-12)
    on_route = np.zeros(shape, dtype=bool)
    for cell in route.path[1:]:
        on_route[cell] = True
    assert np.array_equal(value[~on_route], plain[~on_route])  # only the route's cells (not the person's own)
    assert np.all(value[on_route] > plain[on_route])


def test_on_a_large_grid_a_drone_reads_ahead_on_the_route_instead_of_nearer_unread_cells() -> None:
    # 32 x 32, one target left, very likely 15 steps east of the person; the drone sits at the edge of a large
    # unread band (rows 0-5) and 5 rows north of the route's unread cells (row 10, the rest read absent)
    pmf = np.full((32, 32), 0.0001)
    pmf[0:6, :] = 0.0078
    pmf[10, 11:25] = 0.0078
    pmf[10, 25] = 0.9

    def plan(config: PlannerConfig) -> Plan:
        return plan_arrays(pmf, pmf == 0, person=(10, 10), drones={1: (5, 17)}, goals_left=1, fp_rate=0.1,
                           fn_rate=0.01, memory=None, config=config, targets_known=True)

    plain, ahead = plan(PLAIN), plan(READ_AHEAD)
    assert plain.guidance.actions == ahead.guidance.actions == ("E",) * 15 + ("act",)  # the same route
    assert all(r == 5 for r, _ in plain.robot_legs[1])  # stays in the band
    assert ahead.robot_legs[1] == ((6, 17), (7, 17), (8, 17))  # heads for the route's cells
    small = plan(READ_AHEAD.with_(lookahead_route_above_cells=32 * 32))  # the grid is not above it: as before
    assert small.robot_legs == plain.robot_legs
    assert plan(DEFAULT).robot_legs == ahead.robot_legs  # the default reads ahead on grids above 256 cells


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), person=st.tuples(st.integers(0, 4), st.integers(0, 8)))
def test_on_the_study_grid_the_drones_plan_as_before(seed: int, person: Cell) -> None:
    rng = np.random.default_rng(seed)
    pmf = rng.choice([0.0001, 0.002, 0.02, 0.09, 0.4], size=(5, 9))
    a = plan_arrays(pmf, pmf == 0, person=person, drones={1: (0, 0)}, goals_left=4, fp_rate=0.1, fn_rate=0.01,
                    memory=None, config=PLAIN, targets_known=True)
    b = plan_arrays(pmf, pmf == 0, person=person, drones={1: (0, 0)}, goals_left=4, fp_rate=0.1, fn_rate=0.01,
                    memory=None, config=READ_AHEAD.with_(lookahead_route_weight_large=50.0), targets_known=True)
    assert a.robot_legs == b.robot_legs and a.guidance.actions == b.guidance.actions


BANK = PLAIN.with_(sample_bank_above_cells=16 * 16)


def _found(cell: Cell = (13, 23), p: float = 0.99) -> np.ndarray:
    """32 x 32, 8 targets: the 12 x 12 corner read absent, the rest unread, and one cell read present often."""
    pmf = np.full((32, 32), 0.0078)
    pmf[:12, :12] = 0.0001
    pmf[cell] = p
    return pmf


def test_on_a_large_grid_a_found_target_is_acted_on_before_faint_cells() -> None:
    pmf = _found()
    plain = _plan(pmf, (8, 5), 8, PLAIN).guidance
    assert plain.act_cell != (13, 23) and plain.explanation[0].endswith("(p = 0.01); then (20, 5).")  # a faint cell
    g = _plan(pmf, (8, 5), 8, BANK).guidance
    assert g.act_cell == (13, 23) and len(g.actions) == 5 + 18 + 1  # straight there (rows first), then act
    assert g.actions[:5] == ("S",) * 5 and g.explanation[0].startswith(
        "Act at (13, 23) (in 23 steps): a target there in 99% of the likely layouts (p = 0.99)")
    small = _plan(pmf, (8, 5), 8, BANK.with_(sample_bank_above_cells=32 * 32)).guidance  # not above: as before
    assert (small.actions, small.explanation) == (plain.actions, plain.explanation)
    default = _plan(pmf, (8, 5), 8, DEFAULT).guidance  # the default banks found targets on grids above 256 cells
    assert (default.actions, default.explanation) == (g.actions, g.explanation)


def test_a_found_target_is_banked_only_above_the_share() -> None:
    pmf = _found(p=0.3)  # read present once or twice: in fewer than half of the layouts
    share = BANK.with_(sample_bank_share=0.2)
    plain = _plan(pmf, (8, 5), 8, PLAIN).guidance
    assert _plan(pmf, (8, 5), 8, BANK).guidance.actions == plain.actions  # under 0.5: the layouts' route
    assert _plan(pmf, (8, 5), 8, share).guidance.act_cell == (13, 23)  # over 0.2: banked


def test_the_best_found_target_by_share_and_distance_is_first() -> None:
    pmf = _found((13, 23), 0.99)
    pmf[20, 5] = 0.8  # 12 + 0 steps from (8, 5) against 5 + 18: nearer, a little less likely
    g = _plan(pmf, (8, 5), 8, BANK).guidance
    assert g.act_cell == (20, 5)
    pmf[20, 5] = 0.2  # no longer likely: the far one
    assert _plan(pmf, (8, 5), 8, BANK).guidance.act_cell == (13, 23)


def test_standing_on_a_found_target_the_person_acts_and_a_likely_route_is_left_alone() -> None:
    pmf = _found()
    assert _plan(pmf, (13, 23), 8, BANK).guidance.actions == ("act",)
    near = _found((9, 5), 0.99)  # the layouts' own route already goes for it
    plain = _plan(near, (8, 5), 8, PLAIN).guidance
    assert plain.act_cell == (9, 5)
    assert _plan(near, (8, 5), 8, BANK).guidance.actions == plain.actions


def test_a_kept_route_to_a_faint_cell_gives_way_to_a_found_target() -> None:
    pmf = _found()
    pmf[13, 23] = 0.0078  # nothing found yet: the layouts' route to a faint cell
    first = _plan(pmf, (8, 5), 8, BANK)
    assert first.guidance.act_cell != (13, 23)
    pmf[13, 23] = 0.99  # the drones found it since
    g = _plan(pmf, (8, 5), 8, BANK, memory=first.memory).guidance
    assert g.act_cell == (13, 23) and g.changed


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), person=st.tuples(st.integers(0, 4), st.integers(0, 8)))
def test_on_the_study_grid_found_targets_are_left_to_the_layouts(seed: int, person: Cell) -> None:
    rng = np.random.default_rng(seed)
    pmf = rng.choice([0.0001, 0.002, 0.02, 0.09, 0.4, 0.9], size=(5, 9))
    a = _plan(pmf, person, 4, PLAIN).guidance
    b = _plan(pmf, person, 4, BANK).guidance
    assert (a.actions, a.explanation) == (b.actions, b.explanation)


def test_a_found_target_walled_in_is_not_banked_and_the_walk_goes_around_walls() -> None:
    """(8, 9), 4 cells east of the person, is walled in: the person cannot reach it, so they bank (30, 0), as
    likely, 27 cells away, and walk there around the wall across row 20 (open only at column 6)."""
    pmf = _found((13, 23), 0.0078)
    pmf[8, 9] = pmf[30, 0] = 0.99
    walls = np.zeros((32, 32), bool)
    walls[7, 9] = walls[9, 9] = walls[8, 8] = walls[8, 10] = True
    walls[20, :6] = True
    pmf[walls] = 0.0
    plan = plan_arrays(pmf, pmf == 0, person=(8, 5), drones={1: (0, 0)}, goals_left=8, fp_rate=0.1, fn_rate=0.01,
                       memory=None, config=BANK, targets_known=True, walls=walls)
    g = plan.guidance
    assert g.act_cell == (30, 0) and len(g.actions) == 29 + 1  # one step east to (20, 6) and one back: 27 + 2
    assert (20, 6) in g.path and not any(walls[c] for c in g.path)
    free = plan_arrays(pmf, pmf == 0, person=(8, 5), drones={1: (0, 0)}, goals_left=8, fp_rate=0.1, fn_rate=0.01,
                       memory=None, config=BANK, targets_known=True)
    assert free.guidance.act_cell == (8, 9)  # without the walls: the nearer one


def test_the_layouts_shares_are_each_cells_share_of_the_layouts() -> None:
    from tests.planner.test_hindsight_exact import _layouts

    shape = (3, 4)  # not square
    one = _layouts([[(0, 1), (2, 3)]], shape)
    assert one.shares().tolist() == [[1.0 if (r, c) in {(0, 1), (2, 3)} else 0.0 for c in range(4)]
                                     for r in range(3)]
    groups = _layouts([[(0, 1)], [(2, 3), (0, 1)], [(1, 0), (2, 2)]], shape)  # two groups (one and two targets)
    assert len(groups.groups) == 2
    assert groups.shares().tolist() == [[groups.share((r, c)) for c in range(4)] for r in range(3)]
    assert groups.shares()[0, 1] == 2 / 3


def test_the_found_target_first_from_hand_made_layouts() -> None:
    """_bank_goal on two hand-made layouts of a 30 x 10 grid (300 cells: above 256, and not square): (5, 5) and
    (10, 0) hold a target in both, (20, 2) and (25, 8) in one each (a share of exactly 0.5)."""
    from planner.hindsight import _bank_goal
    from tests.planner.test_hindsight_exact import _layouts

    shape = (30, 10)
    lay = _layouts([[(5, 5), (10, 0), (20, 2)], [(5, 5), (10, 0), (25, 8)]], shape)
    open_cells = np.ones(shape, bool)
    config = PLAIN.with_(sample_bank_above_cells=256)

    def bank(actions: tuple[str, ...], path: tuple[Cell, ...], heading: str | None = None,
             cfg: PlannerConfig = config) -> Cell | None:
        return _bank_goal(lay, Route(start=(0, 0), actions=actions, path=path), (0, 0), open_cells, cfg, None,
                          heading)

    faint = (("S", "act"), ((0, 0), (1, 0)))  # acts on a cell no layout has a target on
    assert bank(*faint) == (5, 5)  # 1.0 * 0.9 ** 10 ties (10, 0): the first in row-major order
    assert bank(*faint, heading="S") == (10, 0)  # the tie goes to the cell furthest along the heading
    assert bank(*faint, cfg=config.with_(sample_bank_above_cells=300)) is None  # not above
    assert bank(*faint, cfg=config.with_(sample_bank_share=1.0)) == (5, 5)  # a share of 1.0 is in 1.0
    assert bank(("S", "S"), ((0, 0), (1, 0), (2, 0))) == (5, 5)  # no act yet: banked too
    assert bank(("act",), ((0, 0),)) is None  # an act here first: left alone
    assert bank((), ((0, 0),)) is None  # nothing to do
    on_half = (("S",) * 20 + ("E", "E", "act"), ((0, 0), *((r, 0) for r in range(1, 21)), (20, 1), (20, 2)))
    assert bank(*on_half) is None  # the route acts on a cell with a target in 0.5 of the layouts: likely enough


@pytest.mark.parametrize(("heading", "act"), [(None, (8, 25)), ("S", (28, 5)), ("E", (8, 25))])
def test_between_equally_good_found_targets_the_person_walks_on(heading: str | None, act: Cell) -> None:
    """Two certain cells 20 steps away, south and east: the tie goes to the one along the person's last move
    (none: the first in row-major order)."""
    from planner.hindsight import choose

    pmf = _found((13, 23), 0.0078)
    pmf[28, 5] = pmf[8, 25] = 1.0
    resolved = np.zeros(pmf.shape, bool)

    def act_cell(config: PlannerConfig) -> Cell | None:
        return choose(pmf, resolved, (8, 5), count=8, old=None, config=config, rng=np.random.default_rng(0),
                      heading=heading).route.act_cell

    assert act_cell(PLAIN) not in {(28, 5), (8, 25)}  # the layouts' route acts on a faint cell first
    assert act_cell(BANK) == act
