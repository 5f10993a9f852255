"""The ``hindsight`` person planner: routes on known layouts equal the brute-force optimum, determinism and
restart equality, explanations, hysteresis and alerts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission import STUDY_GRID, MissionConfig, MissionCreated, Reading, Scenario, apply, initial_state
from mission.events import Event, GuidancePlanned, PersonMoved
from mission.state import MissionState
from planner import GuidanceMemory, PlannerConfig, plan_arrays, plan_step
from planner.errors import ConfigError
from tests.planner.test_tour import brute_walk

Cell = tuple[int, int]
HS = PlannerConfig(variant="hindsight")


def _plan(pmf: np.ndarray, person: Cell, goals: int, *, memory: GuidanceMemory | None = None,
          seed: tuple[int, ...] = (1, 2), known: bool = True, config: PlannerConfig = HS):
    return plan_arrays(pmf, pmf == 0, person=person, drones={1: (4, 8)}, goals_left=goals, fp_rate=0.1,
                       fn_rate=0.01, memory=memory, config=config, targets_known=known, sample_seed=seed)


@settings(max_examples=25, deadline=None)
@given(targets=st.lists(st.tuples(st.integers(0, 4), st.integers(0, 8)), min_size=1, max_size=4, unique=True),
       person=st.tuples(st.integers(0, 4), st.integers(0, 8)))
def test_with_known_targets_the_route_starts_an_optimal_tour(targets: list[Cell], person: Cell) -> None:
    pmf = np.zeros((5, 9))
    for t in targets:
        pmf[t] = 1.0
    g = _plan(pmf, person, len(targets)).guidance
    assert g.act_cell in targets
    steps = len(g.actions) - 1
    assert steps == abs(g.act_cell[0] - person[0]) + abs(g.act_cell[1] - person[1])  # straight there
    rest = [t for t in targets if t != g.act_cell]
    assert steps + brute_walk(g.act_cell, rest) == brute_walk(person, targets)
    assert "a target there in 100% of the likely layouts" in g.explanation[0]


def test_on_a_likely_cell_it_acts_and_off_unlikely_cells_it_walks() -> None:
    pmf = np.full((5, 9), 0.002)
    pmf[0, 0] = 0.7
    pmf[3, 6] = 0.95
    g = _plan(pmf, (0, 0), 2).guidance
    assert g.actions == ("act",)
    assert g.explanation[0].startswith("Act at (0, 0) (here): a target there in ")
    assert g.explanation[0].endswith("; then (3, 6).")
    pmf[0, 0] = 0.0005
    g = _plan(pmf, (0, 0), 2).guidance
    assert g.act_cell != (0, 0) and g.actions[0] != "act"


def test_explanation_names_the_share_of_layouts() -> None:
    pmf = np.full((5, 9), 0.01)
    pmf[2, 4] = 0.9
    g = _plan(pmf, (2, 2), 1).guidance
    assert g.act_cell == (2, 4)
    share = int(g.explanation[0].split("a target there in ")[1].split("%")[0])
    cond = 0.9 / 0.1 / (0.9 / 0.1 + 44 * 0.01 / 0.99)  # exactly one target: P(it is at (2, 4))
    assert abs(share / 100 - cond) < 0.08
    assert g.explanation[0].startswith("Act at (2, 4) (in 2 steps)")


def test_same_seed_same_recommendation_other_seed_still_valid() -> None:
    pmf = np.random.default_rng(4).uniform(0.02, 0.3, size=(5, 9))
    a = _plan(pmf, (0, 0), 4, seed=(7, 11)).guidance
    b = _plan(pmf, (0, 0), 4, seed=(7, 11)).guidance
    assert (a.path, a.actions, a.explanation) == (b.path, b.actions, b.explanation)
    c = _plan(pmf, (0, 0), 4, seed=(7, 12)).guidance
    assert c.actions and c.path[0] == (0, 0)


def _state() -> MissionState:
    scenario = Scenario(grid=STUDY_GRID, targets=((2, 4), (3, 1), (0, 7), (4, 4)), drone_starts=((4, 8),))
    return initial_state(MissionCreated(t_s=0.0, config=MissionConfig.for_scenario("hs", scenario)))


def _play(turns: int) -> tuple[list[Event], list[tuple]]:
    """A few turns: the drones fly and read (fixed readings), the person follows the guidance."""
    state = _state()
    log: list[Event] = []
    out = []
    memory = None
    rng = np.random.default_rng(0)
    for _ in range(turns):
        plan = plan_step(state, memory, HS)
        pending: list[Event] = []
        for sid, leg in plan.robot_legs.items():
            for cell in leg:
                ev = Reading(t_s=1.0, row=cell[0], col=cell[1], present=bool(rng.random() < 0.2), source="sim",
                             system_id=sid)
                state = apply(state, ev)
                pending.append(ev)
        plan = plan_step(state, plan.memory, HS, new_events=pending, robots=False)
        memory = plan.memory
        out.append((plan.guidance.path, plan.guidance.actions, plan.guidance.explanation))
        log.extend(pending)
        a = plan.guidance.actions[0]
        if a == "act":
            break
        here = state.person
        assert here is not None
        d = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}[a]
        ev = PersonMoved(t_s=2.0, direction=a, row=here[0] + d[0], col=here[1] + d[1], recommended=a)
        state = apply(state, ev)
        log.append(ev)
    return log, out


def test_replaying_the_same_events_gives_the_same_guidance() -> None:
    _, first = _play(6)
    _, again = _play(6)
    assert first == again


def _two_goals() -> tuple[np.ndarray, Cell, Cell, GuidanceMemory]:
    """One target, equally likely at (0, 4) and (4, 0), four steps from the person either way."""
    pmf = np.full((5, 9), 0.001)
    pmf[0, 4] = 0.9
    pmf[4, 0] = 0.9
    plan = _plan(pmf, (0, 0), 1, seed=())
    first = plan.guidance.act_cell
    assert first in {(0, 4), (4, 0)}
    return pmf, first, (4, 0) if first == (0, 4) else (0, 4), plan.memory


def test_hysteresis_keeps_the_route_on_a_near_tie_and_switches_on_a_clear_gain() -> None:
    pmf, first, other, memory = _two_goals()
    # the next plans draw from the same random numbers (as plan_step does): a little more weight on the other
    # cell moves a few layouts, not the route
    for nudge in range(1, 7):
        pmf2 = pmf.copy()
        pmf2[other] = 0.9 + 0.001 * nudge
        kept = _plan(pmf2, (0, 0), 1, memory=memory, seed=()).guidance
        assert kept.act_cell == first and not kept.changed
    # the first goal nearly ruled out -> switch, and the explanation says from where
    pmf3 = pmf.copy()
    pmf3[first] = 0.01
    moved = _plan(pmf3, (0, 0), 1, memory=memory, seed=()).guidance
    assert moved.act_cell == other and moved.changed
    assert any(line.startswith(f"Changed from ({first[0]}, {first[1]})") for line in moved.explanation)


def test_the_margin_keeps_a_route_a_fresh_plan_would_not_take() -> None:
    pmf, first, other, memory = _two_goals()
    kept_by_margin = 0
    for weight in np.linspace(0.905, 0.95, 10):
        pmf2 = pmf.copy()
        pmf2[other] = weight
        fresh = _plan(pmf2, (0, 0), 1, seed=()).guidance
        if fresh.act_cell != other:
            continue
        g = _plan(pmf2, (0, 0), 1, memory=memory, seed=()).guidance
        line = [x for x in g.explanation if x.startswith("Route kept: the new one's next step saved only")]
        if g.act_cell == first:  # kept: the new next step saves less than the margin, and it says so
            assert not g.changed and line and "(margin 0.10)" in line[0]
            kept_by_margin += 1
        else:
            assert g.changed and not line
    assert kept_by_margin > 0


def test_while_no_act_cell_is_likely_the_stronger_margin_keeps_the_route() -> None:
    # the person on a cleared cell, two faint cells three steps west and east, nothing likely anywhere (count
    # unknown): exploring. A reading that makes the east one a little likelier turns a fresh plan east; the
    # everyday margin alone (0.1, the default) follows it, a stronger margin for this case keeps going west and
    # says so
    held_cfg = HS.with_(sample_hysteresis_unlikely=1.0)
    loose = HS.with_(sample_hysteresis_unlikely=0.0)
    pmf = np.full((5, 9), 0.002)
    pmf[2, 4] = 0.0
    pmf[2, 1] = pmf[2, 7] = 0.04
    first = _plan(pmf, (2, 4), 1, seed=(), known=False, config=loose)
    assert first.guidance.act_cell == (2, 1)
    assert _plan(pmf, (2, 4), 1, seed=(), known=False, config=held_cfg).guidance.act_cell == (2, 1)
    for east in (0.12, 0.4):
        pmf2 = pmf.copy()
        pmf2[2, 7] = east
        follows = _plan(pmf2, (2, 4), 1, memory=first.memory, seed=(), known=False, config=loose).guidance
        held = _plan(pmf2, (2, 4), 1, memory=first.memory, seed=(), known=False, config=held_cfg).guidance
        assert follows.act_cell != (2, 1) and follows.changed
        assert held.act_cell == (2, 1) and not held.changed
        assert any(line.startswith("Route kept") and "(margin 1.00)" in line for line in held.explanation)
    # a likely cell appears in the east: the stronger margin no longer applies, and the route switches
    pmf3 = pmf.copy()
    pmf3[2, 7] = 0.95
    for cfg in (loose, held_cfg):
        moved = _plan(pmf3, (2, 4), 1, memory=first.memory, seed=(), known=False, config=cfg).guidance
        assert moved.act_cell == (2, 7) and moved.changed


def test_hysteresis_with_the_standard_error_term_survives_fresh_draws() -> None:
    # fresh layouts every plan (another sample seed) make a 50/50 choice flip by sampling noise alone; the
    # standard-error term of the paired difference keeps the route
    strict = HS.with_(sample_hysteresis_se=2.0, sample_hysteresis_margin=0.5)
    pmf, first, other, _ = _two_goals()
    memory = _plan(pmf, (0, 0), 1, seed=(), config=strict).memory
    flips = 0
    for seq in range(3, 9):
        pmf2 = pmf.copy()
        pmf2[other] = 0.9 + 0.001 * seq
        kept = _plan(pmf2, (0, 0), 1, memory=memory, seed=(1, seq), config=strict).guidance
        assert kept.act_cell == first and not kept.changed
        loose = _plan(pmf2, (0, 0), 1, memory=memory, seed=(1, seq), config=HS.with_(sample_hysteresis_margin=0.0))
        flips += loose.guidance.act_cell != first
    assert flips > 0  # without either term the fresh draws do flip it (so the test above can fail)


def test_plan_steps_on_the_same_belief_draw_the_same_layouts() -> None:
    # later in the mission (more events, the same belief): the same layouts, so the same shares, to the percent
    state = _state()
    first = plan_step(state, None, HS).guidance
    for _ in range(3):
        state = apply(state, GuidancePlanned(t_s=1.0))
        again = plan_step(state, None, HS).guidance
        assert (again.actions, again.explanation) == (first.actions, first.explanation)


@pytest.mark.parametrize("field", ["sample_hysteresis_margin", "sample_hysteresis_se", "sample_hysteresis_steps",
                                   "sample_hysteresis_unlikely", "sample_unlikely_share"])
def test_a_negative_hysteresis_setting_is_refused_by_name(field: str) -> None:
    with pytest.raises(ConfigError) as exc:
        HS.with_(**{field: -1})
    assert exc.value.field == field and "must be >= 0, got -1" in str(exc.value)


def test_unknown_count_and_many_targets_still_give_a_route() -> None:
    pmf = np.full((12, 12), 0.1)
    g = _plan(pmf, (0, 0), 14, known=True, config=HS.with_(samples=32)).guidance
    assert g.actions and g.path[0] == (0, 0)
    g = _plan(pmf, (0, 0), 14, known=False).guidance
    assert g.actions and g.path[0] == (0, 0)
    empty = np.full((5, 9), 0.0)
    g = _plan(empty, (0, 0), 0, known=False).guidance
    assert g.actions == () and g.explanation[0].startswith("Nothing left to do")


def test_alerts_are_the_same_as_the_mdp_planners() -> None:
    pmf = np.full((5, 9), 0.05)
    before = _plan(pmf, (0, 0), 2)
    mars_before = _plan(pmf, (0, 0), 2, config=PlannerConfig())
    after = pmf.copy()
    after[2, 2] = 0.85
    ev = [Reading(t_s=1.0, row=2, col=2, present=True, source="sim", system_id=1)]
    hs = plan_arrays(after, after == 0, person=(0, 0), drones={1: (4, 8)}, goals_left=2, fp_rate=0.1, fn_rate=0.01,
                     memory=before.memory, config=HS, targets_known=True, new_events=ev, sample_seed=(1, 2))
    mdp = plan_arrays(after, after == 0, person=(0, 0), drones={1: (4, 8)}, goals_left=2, fp_rate=0.1,
                      fn_rate=0.01, memory=mars_before.memory, config=PlannerConfig(), targets_known=True,
                      new_events=ev)
    assert hs.guidance.alerts == mdp.guidance.alerts
    assert [a.kind for a in hs.guidance.alerts] == ["likely_target"]


def test_the_route_never_enters_walls() -> None:
    pmf = np.full((5, 9), 0.01)
    pmf[0, 8] = 0.95
    walls = np.zeros((5, 9), dtype=bool)
    walls[0:4, 4] = True  # a no-go wall with a gap in the last row
    walls[2, 8] = True
    pmf[walls] = 0.0
    plan = plan_arrays(pmf, np.zeros((5, 9), dtype=bool), person=(0, 0), drones={1: (4, 8)}, goals_left=1,
                       fp_rate=0.1, fn_rate=0.01, memory=None, config=HS, targets_known=True, walls=walls,
                       sample_seed=(1, 1))
    g = plan.guidance
    assert not any(walls[c] for c in g.path)
    assert g.path[0] == (0, 0) and all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(g.path, g.path[1:]))
    assert not any(walls[c] for leg in plan.robot_legs.values() for c in leg)


def test_the_route_goes_around_a_cell_it_would_walk_off_with_a_small_risk() -> None:
    # two targets: one almost sure at (2, 2), the other most likely far away at (4, 8); (1, 0) was read present
    # and absent (a few per cent: a cell the person would walk over, not act on). Two shortest ways lead to
    # (2, 2); the clairvoyant walk takes the one over (1, 0) (in the layouts with a target there it acts on it on
    # the way), but the person cannot tell those layouts apart and would set it off in them
    pmf = np.full((5, 9), 0.001)
    pmf[2, 2], pmf[4, 8], pmf[1, 0] = 0.99, 0.5, 0.03
    risky = _plan(pmf, (0, 0), 2, config=HS.with_(sample_pass_risk=0.0)).guidance
    assert (1, 0) in risky.path and risky.act_cell == (2, 2)
    safe = _plan(pmf, (0, 0), 2).guidance
    assert (1, 0) not in safe.path and safe.act_cell == (2, 2)
    assert len(safe.actions) == len(risky.actions)  # no longer: the other way is as short


def test_a_negative_pass_risk_is_refused_by_name() -> None:
    with pytest.raises(ConfigError) as exc:
        HS.with_(sample_pass_risk=-0.5)
    assert exc.value.field == "sample_pass_risk" and "must be >= 0, got -0.5" in str(exc.value)
