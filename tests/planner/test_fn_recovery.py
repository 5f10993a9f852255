"""The false-negative recovery knobs (all off by default): the count's mass on cells read absent, the
person's detonation cost raised by it, the drones' value of reading the cells the person's route passes (all of
them, or only those read absent: the recheck), and their near-person scale while a target seems missing."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner import PlannerConfig, plan_arrays
from planner.count import ABSENT_P, condition_on_count, missing_mass
from planner.errors import ConfigError
from planner.hindsight import choose
from planner.human import Route
from planner.lookahead import lookahead_legs
from planner.legs import lookahead_value, mars_value, passing_risk, recheck_risk

Cell = tuple[int, int]
READ_ABSENT = 0.0011  # the study's prior 4 / 45 after one absent reading (fp 0.1, fn 0.01)
PRESENT_THEN_ABSENT = 0.0106
UNREAD = 4 / 45


def _held_by_enumeration(pmf: np.ndarray, k: int) -> np.ndarray:
    """The marginals given exactly ``k`` targets, by summing P(S) (the product of the odds) over every set."""
    p = pmf.ravel()
    odds = p / (1 - p)
    out = np.zeros_like(p)
    total = 0.0
    for s in itertools.combinations(range(p.size), k):
        w = float(np.prod(odds[list(s)]))
        total += w
        out[list(s)] += w
    return (out / total).reshape(pmf.shape)


def test_missing_mass_is_the_counts_share_on_cells_read_absent() -> None:
    pmf = np.array([[UNREAD, READ_ABSENT, PRESENT_THEN_ABSENT], [0.5, READ_ABSENT, UNREAD]])
    resolved = np.zeros(pmf.shape, dtype=bool)
    for k in (1, 2, 3):
        held = _held_by_enumeration(pmf, k)
        low = pmf < ABSENT_P
        assert missing_mass(pmf, held, resolved) == pytest.approx(float(held[low].sum()))
    # the more targets the count asks for, the more of them must sit on the cells read absent
    masses = [missing_mass(pmf, _held_by_enumeration(pmf, k), resolved) for k in (1, 2, 3, 4)]
    assert masses == sorted(masses) and masses[0] < 0.05 and masses[3] > 1.0
    # a resolved cell counts for nothing, however low its probability
    resolved[0, 1] = True
    held = _held_by_enumeration(pmf, 2)
    assert missing_mass(pmf, held, resolved) == pytest.approx(float(held[1, 1] + held[0, 2]))
    # every cell read absent: the whole count is missing
    flat = np.full((3, 3), READ_ABSENT)
    assert missing_mass(flat, _held_by_enumeration(flat, 2), np.zeros((3, 3), bool)) == pytest.approx(2.0)


def test_passing_risk_prices_the_cells_the_route_leaves_unacted() -> None:
    held = np.arange(1, 16, dtype=float).reshape(3, 5) / 100
    resolved = np.zeros((3, 5), dtype=bool)
    resolved[0, 2] = True
    route = Route(start=(0, 0), actions=("E", "E", "E", "S", "act"), path=((0, 0), (0, 1), (0, 2), (0, 3), (1, 3)))
    risk = passing_risk(held, resolved, route, 20.0)
    expected = np.zeros((3, 5))
    for cell in [(0, 0), (0, 1), (0, 3)]:  # (0, 2) resolved, (1, 3) acted on
        expected[cell] = 20.0 * held[cell]
    np.testing.assert_allclose(risk, expected)
    # a route that acts where the person stands passes nothing
    assert not passing_risk(held, resolved, Route(start=(2, 2), actions=("act",), path=((2, 2),)), 20.0).any()


def _lookahead(pmf: np.ndarray, config: PlannerConfig, *, person: Cell, drone: Cell, goals_left: float,
               known: bool = True) -> tuple[tuple[Cell, ...], Route]:
    plan = plan_arrays(pmf, np.zeros(pmf.shape, bool), person=person, drones={1: drone}, goals_left=goals_left,
                       fp_rate=0.1, fn_rate=0.01, memory=None, config=config.with_(variant="hindsight"),
                       targets_known=known)
    route = plan.memory.route
    assert isinstance(route, Route)
    return plan.robot_legs[1], route


def _route_game() -> np.ndarray:
    """One target left, likely on (2, 4); the person on (2, 0) walks there over cells read present and absent once
    (2-3% held to the count); every other cell read absent but three unread ones in the corner of the drone, (4, 6)."""
    pmf = np.full((5, 9), READ_ABSENT)
    pmf[2, 0:4] = PRESENT_THEN_ABSENT
    pmf[2, 4] = 0.6
    pmf[4, 6:9] = UNREAD
    return pmf


def _heads_for_the_route(weighted: PlannerConfig) -> tuple[np.ndarray, Route, tuple[Cell, ...]]:
    """The route game's pmf, the person's route (the same with ``weighted``) and the drone's leg with it; without
    the weight the drone reads the unread cells beside it, with it the leg ends nearer the cells the route passes."""
    pmf = _route_game()
    leg, route = _lookahead(pmf, PlannerConfig(), person=(2, 0), drone=(4, 6), goals_left=1.0)
    weighted_leg, weighted_route = _lookahead(pmf, weighted, person=(2, 0), drone=(4, 6), goals_left=1.0)
    assert weighted_route == route and route.act_cell == (2, 4)  # the person's route is the same
    passed = [c for c in route.path if c != route.act_cell]

    def gap(cell: Cell) -> int:
        return min(abs(cell[0] - r) + abs(cell[1] - c) for r, c in passed)

    assert set(leg) & {(4, 7), (4, 8)} and gap(weighted_leg[-1]) < gap(leg[-1])
    return pmf, route, weighted_leg


def test_a_risk_weight_sends_the_drone_to_the_cells_the_person_will_step_off() -> None:
    weighted = PlannerConfig().with_(lookahead_risk_weight=5.0)
    pmf, route, risky_leg = _heads_for_the_route(weighted)
    # exactly the look-ahead legs on the MARS value plus the weighted risk (p held to the count)
    held = condition_on_count(pmf, 1)
    value = mars_value(held, (2, 0), route, 0.1, 0.01, weighted, 1.0) + 5.0 * passing_risk(
        held, np.zeros(pmf.shape, bool), route, weighted.sample_detonation_cost)
    assert {1: risky_leg} == lookahead_legs(value, {1: (4, 6)}, 3, weighted.lookahead_gamma)


def test_the_shortfall_scale_applies_only_while_the_count_puts_a_target_on_cells_read_absent() -> None:
    missing = np.full((5, 9), READ_ABSENT)  # every cell read absent, some present once too: the target was missed
    missing[0:2, 0:9:2] = PRESENT_THEN_ABSENT
    scaled = PlannerConfig(lookahead_shortfall_scale=6.0)
    wider = PlannerConfig(near_person_scale=6.0)

    def leg(pmf: np.ndarray, config: PlannerConfig, drone: Cell, known: bool = True) -> tuple[Cell, ...]:
        return _lookahead(pmf, config, person=(2, 4), drone=drone, goals_left=1.0, known=known)[0]

    # a target missing: the drone flies as with the wider scale, not as by default
    assert leg(missing, scaled, (3, 3)) == leg(missing, wider, (3, 3)) != leg(missing, PlannerConfig(), (3, 3))
    # six unread cells can hold the target (the count puts under half of it on the cells read absent), or the
    # count is unknown (nothing is held to it): the default scale
    found = missing.copy()
    found[0:2, 0:3] = UNREAD
    assert missing_mass(found, condition_on_count(found, 1), np.zeros(found.shape, bool)) < 0.5
    for pmf, drone, known in [(found, (0, 4), True), (missing, (3, 3), False)]:
        assert leg(pmf, scaled, drone, known) == leg(pmf, PlannerConfig(), drone, known) != leg(pmf, wider, drone, known)


def test_a_shortfall_detonation_cost_makes_the_person_act_where_a_missed_target_may_be() -> None:
    # every cell read present and absent once but (2, 1), likely; the person stands on (2, 0). With one target
    # left it is on (2, 1): the person steps there. With two, the second was missed and may be on any of 44
    # cells, about 2.6% each: stepping off costs 20 x 2.6% = 0.5 actions against an act's 1, so by default the
    # person still steps off; the missing target raises the cost of leaving it, and the person acts first
    pmf = np.full((5, 9), PRESENT_THEN_ABSENT)
    pmf[2, 1] = 0.6
    resolved = np.zeros(pmf.shape, bool)
    raised = PlannerConfig(sample_shortfall_detonation=3.0)

    def route(count: int | None, config: PlannerConfig) -> Route:
        return choose(pmf, resolved, (2, 0), count=count, old=None, config=config, rng=np.random.default_rng(0)).route

    assert route(2, PlannerConfig()).actions == ("E", "act") and route(2, raised).actions == ("act",)
    # exactly the detonation cost times 1 + 3 x the targets the count puts on the cells read absent
    held = _held_by_enumeration(pmf, 2)
    missing = float(held[pmf < ABSENT_P].sum())
    assert missing > 1.0
    cost = 20.0 * (1.0 + 3.0 * missing)
    assert route(2, PlannerConfig(sample_detonation_cost=cost)) == route(2, raised)
    # one target left (on (2, 1), nothing missed) or the count unknown: the person steps on as by default
    for count in (1, None):
        assert route(count, raised) == route(count, PlannerConfig()) == Route(
            start=(2, 0), actions=("E", "act"), path=((2, 0), (2, 1)))


def test_the_recheck_risk_is_the_passing_risk_on_the_cells_read_absent_only() -> None:
    # the route passes an unread cell, a cell read absent, one read present and absent, a resolved one (read
    # absent too) and one at exactly ABSENT_P, then acts on a likely cell
    pmf = np.array([[UNREAD, READ_ABSENT, PRESENT_THEN_ABSENT, READ_ABSENT, ABSENT_P, 0.7],
                    [READ_ABSENT, UNREAD, UNREAD, UNREAD, UNREAD, UNREAD]])
    resolved = np.zeros(pmf.shape, dtype=bool)
    resolved[0, 3] = True
    held = np.arange(1, 13, dtype=float).reshape(2, 6) / 100
    route = Route(start=(0, 0), actions=("E", "E", "E", "E", "E", "act"), path=tuple((0, c) for c in range(6)))
    risk = recheck_risk(pmf, held, resolved, route, 20.0)
    expected = np.zeros(pmf.shape)
    for cell in [(0, 1), (0, 2)]:  # (0, 0) unread, (0, 3) resolved, (0, 4) not under ABSENT_P, (0, 5) acted on
        expected[cell] = 20.0 * held[cell]
    np.testing.assert_allclose(risk, expected)
    # (1, 0) is read absent but off the route: nothing; and the same cells as the passing risk where it is read
    assert risk[1, 0] == 0.0 and np.array_equal(risk[pmf < ABSENT_P], passing_risk(held, resolved, route, 20.0)[pmf < ABSENT_P])


def test_a_recheck_weight_adds_its_risk_to_the_drones_value_and_sends_the_drone_to_the_route() -> None:
    # the route game: the cells the route passes are read present and absent, the unread ones are off it
    base = PlannerConfig()
    weighted = base.with_(lookahead_recheck_weight=5.0)
    pmf, route, recheck_leg = _heads_for_the_route(weighted)
    passed = [c for c in route.path if c != route.act_cell]
    held = condition_on_count(pmf, 1)
    resolved = np.zeros(pmf.shape, bool)
    value = lookahead_value(pmf, held, resolved, (2, 0), route, 0.1, 0.01, weighted, 1.0, True)
    plain = lookahead_value(pmf, held, resolved, (2, 0), route, 0.1, 0.01, base, 1.0, True)
    np.testing.assert_allclose(value - plain, 5.0 * recheck_risk(pmf, held, resolved, route, 20.0))
    assert {1: recheck_leg} == lookahead_legs(value, {1: (4, 6)}, 3, weighted.lookahead_gamma)
    # were a cell on that route unread, it would get no recheck value (the risk weight prices it)
    unread = pmf.copy()
    unread[2, 1] = UNREAD
    held = condition_on_count(unread, 1)
    assert (2, 1) in passed
    assert recheck_risk(unread, held, resolved, route, 20.0)[2, 1] == 0.0 < passing_risk(held, resolved, route, 20.0)[2, 1]


def test_the_recheck_waits_for_the_count_to_put_enough_on_the_cells_read_absent() -> None:
    # the route game: the count puts a few hundredths of its one target on the cells read absent (most is on
    # (2, 4), some on the unread)
    pmf = _route_game()
    resolved = np.zeros(pmf.shape, bool)
    held = condition_on_count(pmf, 1)
    missing = missing_mass(pmf, held, resolved)
    assert 0.01 < missing < 0.5
    _, route = _lookahead(pmf, PlannerConfig(), person=(2, 0), drone=(4, 6), goals_left=1.0)
    plain = lookahead_value(pmf, held, resolved, (2, 0), route, 0.1, 0.01, PlannerConfig(), 1.0, True)

    def extra(config: PlannerConfig, known: bool = True) -> np.ndarray:
        return lookahead_value(pmf, held, resolved, (2, 0), route, 0.1, 0.01, config, 1.0, known) - plain

    risk = 5.0 * recheck_risk(pmf, held, resolved, route, 20.0)
    assert risk.any()
    at = PlannerConfig(lookahead_recheck_weight=5.0, lookahead_recheck_missing=missing)
    above = at.with_(lookahead_recheck_missing=missing + 1e-6)
    np.testing.assert_allclose(extra(at), risk)  # the count's missing mass reaches the threshold: it applies
    assert not extra(above).any()  # just above it: the drones fly for the plain value
    assert not extra(at, known=False).any()  # an unknown count holds nothing to it: never
    np.testing.assert_allclose(extra(at.with_(lookahead_recheck_missing=0.0), known=False), risk)  # 0: always


@pytest.mark.parametrize("field, value", [("sample_shortfall_detonation", -0.5), ("lookahead_risk_weight", -1.0),
                                          ("lookahead_recheck_weight", -1.0), ("lookahead_recheck_missing", -0.1),
                                          ("lookahead_shortfall_scale", 0.0)])
def test_the_knobs_refuse_values_that_mean_nothing(field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=field):
        PlannerConfig().with_(**{field: value})


def test_missing_mass_reads_its_inputs_at_their_own_values() -> None:
    """0/1 integer masks mean what bool ones do; a cell exactly at ``absent_p`` is not read absent (strictly
    below it is); a float32 ``held`` is summed in float64 (float32 would lose the small shares beside a big one)."""
    pmf = np.array([[0.01, 0.01, 0.5], [0.02, 0.019, 0.01]])
    held = np.array([[0.25, 0.5, 0.9], [0.4, 0.125, 0.0625]])
    ints = np.array([[0, 1, 0], [0, 0, 1]])
    assert missing_mass(pmf, held, ints) == missing_mass(pmf, held, ints.astype(bool)) == 0.25 + 0.125
    assert missing_mass(pmf, held, np.zeros((2, 3), bool), absent_p=0.02) == 0.25 + 0.5 + 0.125 + 0.0625
    big = np.full((1, 4097), 1.0, dtype=np.float32)
    big[0, 0] = 2.0**24  # float32 cannot hold 2^24 + 1: each 1 added to it is lost
    assert missing_mass(np.zeros((1, 4097)), big, np.zeros((1, 4097), bool)) == 2.0**24 + 4096
