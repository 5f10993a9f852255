"""``planner.hindsight.choose`` exactly, where its settings meet: the detonation and enter costs the layouts are
priced with, the exploring mode on a grid with walls and cleared cells, the stronger margin while nothing is
likely, and every word of the headlines those paths write."""

from __future__ import annotations

from itertools import pairwise
from typing import Any

import numpy as np
import pytest

from planner import PlannerConfig
from planner.hindsight import Choice, choose
from planner.layouts import Layouts
from planner.human import Route

Cell = tuple[int, int]
HS = PlannerConfig(variant="hindsight")
EXPLORE = HS.with_(sample_explore_above_cells=16 * 16)
PRESENT_THEN_ABSENT = 0.0106  # one present and one absent reading from the study's prior


def _choose(pmf: np.ndarray, person: Cell, count: int | None, *, config: PlannerConfig = EXPLORE,
            old: Route | None = None, walls: np.ndarray | None = None,
            resolved: np.ndarray | None = None) -> Choice:
    return choose(pmf, np.zeros(pmf.shape, bool) if resolved is None else resolved, person, count=count, old=old,
                  config=config, rng=np.random.default_rng(0), walls=walls)


def _large() -> np.ndarray:
    """32 x 32, 8 targets: the 12 x 12 corner around the person read absent once, the rest unread, one cell east
    read present once."""
    pmf = np.full((32, 32), 0.0078)
    pmf[:12, :12] = 0.0001
    pmf[5, 14] = 0.074
    return pmf


def _walks(route: Route, walls: np.ndarray) -> bool:
    """Every step of ``route`` is to a neighbouring cell that is not a wall."""
    steps = pairwise(route.path)
    return all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 and not walls[b] for a, b in steps)


@pytest.fixture
def priced(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """The keyword arguments of every ``Layouts.draw`` call ``choose`` makes (the layouts are still drawn)."""
    calls: list[dict[str, Any]] = []
    real = Layouts.draw.__func__  # type: ignore[attr-defined]

    def spy(cls: type[Layouts], *args: Any, **kwargs: Any) -> Layouts:
        calls.append(kwargs)
        return real(cls, *args, **kwargs)  # type: ignore[no-any-return]

    monkeypatch.setattr(Layouts, "draw", classmethod(spy))
    return calls


@pytest.mark.parametrize("scale", [0.5, 3.0])
def test_a_missed_last_target_raises_the_detonation_cost_by_the_mass_read_absent(
        priced: list[dict[str, Any]], scale: float) -> None:
    # one target left, every cell read present and absent once but (2, 1), read present twice: the count puts
    # the target on (2, 1) with the share of its odds, the rest on the cells read absent
    pmf = np.full((5, 9), PRESENT_THEN_ABSENT)
    pmf[2, 1] = 0.6
    odds = pmf / (1 - pmf)
    missing = 1.0 - float(odds[2, 1] / odds.sum())
    config = HS.with_(sample_shortfall_detonation=scale, sample_enter_cost=0.25)
    _choose(pmf, (2, 0), 1, config=config)
    assert priced[-1]["detonation_cost"] == pytest.approx(20.0 * (1.0 + scale * missing), rel=1e-9)
    assert priced[-1]["enter_cost"] == 0.25 and priced[-1]["pass_risk"] == 1.0
    _choose(pmf, (2, 0), 1, config=HS)
    assert priced[-1]["detonation_cost"] == 20.0 and priced[-1]["enter_cost"] == 0.0
    _choose(pmf, (2, 0), None, config=config)  # the count unknown: nothing is known to be missing
    assert priced[-1]["detonation_cost"] == 20.0
    # walls hold no target: the count's share is taken over the open cells only
    walls = np.zeros(pmf.shape, bool)
    walls[:, 5:] = True
    open_odds = np.where(walls, 0.0, odds)
    _choose(pmf, (2, 0), 1, config=config, walls=walls)
    missing = 1.0 - float(open_odds[2, 1] / open_odds.sum())
    assert priced[-1]["detonation_cost"] == pytest.approx(20.0 * (1.0 + scale * missing), rel=1e-9)


def test_exploring_walks_around_walls_to_a_cell_it_can_reach() -> None:
    # a wall from the top edge down to row 10 between the person and the present reading, and a cell as likely
    # closer by, walled in on every side: the route goes for the one it can reach, around the wall's end
    pmf = _large()
    walls = np.zeros(pmf.shape, bool)
    walls[0:11, 8] = True
    pmf[3, 6] = 0.074
    for cell in [(2, 6), (4, 6), (3, 5), (3, 7)]:
        walls[cell] = True
    c = _choose(pmf, (3, 3), 8, walls=walls)
    assert c.route.act_cell == (5, 14) and _walks(c.route, walls)
    assert len(c.route.actions) == (11 - 3) + (14 - 3) + (11 - 5) + 1  # down past the wall, east, up, act
    assert c.headline.startswith("Act at (5, 14) (in 25 steps): a target there in 8% of the likely layouts")


def test_exploring_ignores_cleared_cells() -> None:
    pmf = _large()
    resolved = np.zeros(pmf.shape, bool)
    resolved[0, 0] = resolved[20, 20] = True
    c = _choose(pmf, (3, 3), 8, resolved=resolved)
    assert c.route.act_cell == (5, 14) and len(c.route.actions) == 13 + 1


@pytest.mark.parametrize(("person", "steps"), [((5, 13), "1 step"), ((5, 12), "2 steps")])
def test_the_exploring_headline_counts_the_steps(person: Cell, steps: str) -> None:
    pmf = _large()
    pmf[5, 14] = 0.02  # read present and absent: the best cell nearby, not a likely one
    c = _choose(pmf, person, 8)
    assert c.route.act_cell == (5, 14)
    assert c.headline == (f"Explore toward (5, 14) (in {steps}): the likeliest cell nearby (p = 0.02); no cell has a "
                          "target in 5% of the likely layouts yet.")


def test_a_cell_in_exactly_the_unlikely_share_of_the_layouts_is_named_a_likely_one() -> None:
    pmf = _large()
    layouts = Layouts.draw(pmf, count=8, n_samples=EXPLORE.samples, rng=np.random.default_rng(0), person=(3, 3),
                           detonation_cost=20.0)
    share = layouts.share((5, 14))  # the same layouts choose() draws
    at = _choose(pmf, (3, 3), 8, config=EXPLORE.with_(sample_unlikely_share=share))
    assert at.route.act_cell == (5, 14) and at.headline.startswith("Act at (5, 14) (in 13 steps)")
    above = _choose(pmf, (3, 3), 8, config=EXPLORE.with_(sample_unlikely_share=share + 1e-9))
    assert above.route.act_cell == (5, 14) and above.headline.startswith("Explore toward (5, 14) (in 13 steps)")


def test_exploring_leaves_a_route_for_a_likelier_cell_further_on() -> None:
    pmf = _large()
    first = _choose(pmf, (3, 3), 8)
    assert first.route.act_cell == (5, 14)
    # (13, 5), 12 steps away at 0.1: 0.1 x 0.9 ** 12 x 0.9 = 0.025 against (5, 14)'s 0.074 x 0.9 ** 13 = 0.019
    pmf[13, 5] = 0.1
    c = _choose(pmf, (3, 3), 8, old=first.route)
    assert c.route.act_cell == (13, 5) and not c.kept and c.kept_line is None


def test_when_nothing_the_person_can_reach_is_worth_a_visit_the_route_is_not_exploring() -> None:
    # 17 x 17 (over the exploring threshold): every target the belief allows is walled in; the old route acts on
    # the next cell. It is kept by the everyday margin (the layouts price both the same), not as exploring
    pmf = np.zeros((17, 17))
    walls = np.zeros(pmf.shape, bool)
    walls[10:15, 10] = walls[10:15, 14] = walls[10, 10:15] = walls[14, 10:15] = True
    pmf[11:14, 11:14] = 0.3
    old = Route(start=(0, 0), actions=("E", "act"), path=((0, 0), (0, 1)))
    c = _choose(pmf, (0, 0), None, old=old, walls=walls)
    assert c.kept and c.kept_line is not None and c.kept_line.startswith("Route kept: the new one's next step")
    assert c.headline.startswith("Act at (0, 1) (in 1 step): a target there in 0% of the likely layouts")


def _west_then_east(east: float) -> tuple[np.ndarray, Route]:
    """The person on a cleared cell, faint cells three steps west and east (count unknown): the first plan goes
    west; then the east cell is read to ``east``."""
    pmf = np.full((5, 9), 0.002)
    pmf[2, 4] = 0.0
    pmf[2, 1] = pmf[2, 7] = 0.04
    first = choose(pmf, pmf == 0, (2, 4), count=None, old=None, config=HS, rng=np.random.default_rng(0))
    assert first.route.actions == ("W", "W", "W", "act")
    pmf[2, 7] = east
    return pmf, first.route


def _again(pmf: np.ndarray, old: Route, config: PlannerConfig) -> Choice:
    return choose(pmf, pmf == 0, (2, 4), count=None, old=old, config=config, rng=np.random.default_rng(0))


def test_without_a_stronger_margin_the_everyday_one_holds_while_nothing_is_likely() -> None:
    pmf, old = _west_then_east(0.12)
    assert not _again(pmf, old, HS).kept  # 0.23 actions saved: over the default 0.1
    c = _again(pmf, old, HS.with_(sample_hysteresis_margin=2.0))
    assert c.kept and c.kept_line == (
        "Route kept: the new one's next step saved only 0.23 actions in the same 256 layouts (margin 2.00)."
    )


def test_a_cell_the_layouts_are_sure_of_is_likely_at_any_unlikely_share() -> None:
    # a sure target east: the stronger margin for "nothing likely" (100 actions) does not apply, even when
    # "likely" means in every layout
    pmf, old = _west_then_east(1.0)
    for share in (0.05, 1.0):
        c = _again(pmf, old, HS.with_(sample_hysteresis_unlikely=100.0, sample_unlikely_share=share))
        assert c.route.act_cell == (2, 7) and not c.kept


def test_the_next_act_named_is_one_the_person_can_walk_to() -> None:
    # two sure targets; the second walled into the corner: the headline names no next act
    pmf = np.zeros((5, 5))
    pmf[0, 1] = pmf[4, 4] = 1.0
    walls = np.zeros(pmf.shape, bool)
    walls[3, 4] = walls[4, 3] = True
    open_grid = _choose(pmf, (0, 0), 2, config=HS)
    assert open_grid.headline.endswith("(p = 1.00); then (4, 4).")
    walled = _choose(pmf, (0, 0), 2, config=HS, walls=walls)
    assert walled.route.actions == ("E", "act")
    assert walled.headline == "Act at (0, 1) (in 1 step): a target there in 100% of the likely layouts (p = 1.00)."


@pytest.mark.parametrize(("base", "value", "clipped"), [(0.017, 1.5, 1.0), (0.017, 3.0, 1.0), (0.021, -0.5, 0.0)])
def test_a_probability_outside_0_1_plans_as_the_nearest_one(base: float, value: float, clipped: float) -> None:
    # count unknown on 20 x 20: the layouts' window is the largest expected to hold at most 6 targets, so one
    # cell's value decides between radius 4 and 8 here; a value outside [0, 1] (a caller's rounding, a hand-made
    # PMF) counts as the probability it is nearest to
    def plan(v: float) -> tuple[tuple[str, ...], str]:
        pmf = np.full((20, 20), base)
        pmf[10, 16] = v
        resolved = np.zeros(pmf.shape, bool)
        resolved[10, 10] = True
        c = _choose(pmf, (10, 10), None, config=HS, resolved=resolved)
        return c.route.actions, c.headline

    assert plan(value) == plan(clipped)
