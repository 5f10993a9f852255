"""`mars eval`'s bookkeeping by hand: the maps file refused line by line, the means and their 95% intervals, a
result row from hand-made episodes, the game's setup, the pairing of maps by (seed, episode), the tasks handed
to a runner and the episodes it hands back, and one tiny real round against its own log."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import zlib
from collections.abc import Sequence

import numpy as np
import pytest
from pyproj import Geod

from mission.area import AreaSpec, SearchArea
from mission.events import Event, GuidancePlanned, LegAssigned, MissionCreated, PersonActed, PersonMoved
from mission.grid import GridSpec
from mission.metrics import compute_metrics
from mission.scenario import default_starts
from mission.sensor import SensorModel
from mission.state import apply, initial_state
from planner.baselines import random_leg
from planner.config import PlannerConfig
from planner.errors import ConfigError
from planner.evaluate import (
    Episode,
    EpisodeTask,
    EvalSetup,
    MapSpec,
    ResultRow,
    _mean_ci,
    episode_noise_seed,
    evaluate,
    parse_maps,
    person_rng,
    play,
    run_episode,
)
from planner.humans import SimulatedPerson
from planner.oracle import oracle_moves
from planner.step import Plan
from planner.turns import PlanKind, plan

Cell = tuple[int, int]
GRID = GridSpec(rows=3, cols=4, cell_size_m=4.0, origin_lat_deg=47.0, origin_lon_deg=8.0)


def test_a_maps_file_gives_one_map_a_line_blank_lines_skipped() -> None:
    lines = ['{"targets": [[0, 1], [2, 3]]}', "", "   ",
             '{"targets": [[1, 1]], "person_start": [2, 0], "drone_starts": [[0, 3], [2, 3]]}',
             '{"targets": [[1, 2]], "person_start": null}']
    assert parse_maps(lines, GRID) == (
        MapSpec(targets=((0, 1), (2, 3))),
        MapSpec(targets=((1, 1),), person_start=(2, 0), drone_starts=((0, 3), (2, 3))),
        MapSpec(targets=((1, 2),)),
    )


@pytest.mark.parametrize(("line", "message"), [
    ("[[0, 1]]", 'line 2: expected an object with "targets"'),
    ('{"person_start": [0, 0]}', 'line 2: expected an object with "targets"'),
    ('{"targets": [[0, 1]], "seed": 3, "extra": 1}', "line 2: unknown keys ['extra', 'seed']"),
    ('{"targets": []}', "line 2: a map needs at least one target"),
    ('{"targets": [[0]]}', "line 2: expected a [row, col] pair of integers, got [0]"),
    ('{"targets": [[0, 1, 2]]}', "line 2: expected a [row, col] pair of integers, got [0, 1, 2]"),
    ('{"targets": [[true, 1]]}', "line 2: expected a [row, col] pair of integers, got [True, 1]"),
    ('{"targets": [[0, 1.5]]}', "line 2: expected a [row, col] pair of integers, got [0, 1.5]"),
    ('{"targets": ["0,1"]}', "line 2: expected a [row, col] pair of integers, got '0,1'"),
    ('{"targets": [[0, 1]], "person_start": [1]}', "line 2: expected a [row, col] pair of integers, got [1]"),
    ('{"targets": [[0, 1]], "drone_starts": [[1, 1], 5]}', "line 2: expected a [row, col] pair of integers, got 5"),
    ('{"targets": 5}', "line 2: 'int' object is not iterable"),
])
def test_a_bad_map_is_refused_naming_its_line(line: str, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_maps(['{"targets": [[0, 1]]}', line, "not even read"], GRID, where="--maps")
    assert err.value.field == "--maps" and str(err.value) == f"--maps: {message}"


def test_a_map_off_the_grid_or_not_json_is_refused_with_the_readers_words() -> None:
    for line, message in (('{"targets": [[3, 0]]}', "targets: cell (3, 0) is outside the 3x4 grid"),
                          ('{"targets": [[0, 1]], "person_start": [5, 5]}',
                           "person_start: cell (5, 5) is outside the 3x4 grid"),
                          ('{"targets": [[0, 1]]', "Expecting ',' delimiter: line 1 column 21 (char 20)")):
        with pytest.raises(ConfigError) as err:
            parse_maps(["", line], GRID)
        assert err.value.field == "maps" and str(err.value) == f"maps: line 2: {message}"


@pytest.mark.parametrize("lines", [[], ["", "  "]], ids=["empty", "blank"])
def test_a_maps_file_without_maps_is_refused(lines: list[str]) -> None:
    with pytest.raises(ConfigError) as err:
        parse_maps(lines, GRID)
    assert err.value.field == "maps" and str(err.value) == "maps: no maps in the file"


def test_the_mean_and_its_95_percent_half_width_leave_out_what_is_missing_or_not_finite() -> None:
    mean, half = _mean_ci([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5 and half == pytest.approx(1.96 * math.sqrt(5 / 3) / 2, rel=1e-12)
    assert _mean_ci([1.0, None, float("nan"), 4.0, float("inf")]) == pytest.approx(  # type: ignore[list-item]
        (2.5, 1.96 * math.sqrt(4.5) / math.sqrt(2)), rel=1e-12)
    assert _mean_ci([7.0]) == (7.0, 0.0)
    assert all(math.isnan(x) for x in _mean_ci([]))
    assert all(math.isnan(x) for x in _mean_ci([float("nan")]))


def episode(total: int, oracle: int, det: int, false: int, comp: float | None, dic: float | None, sb: int,
            finished: bool = True) -> Episode:
    return Episode(total_moves=total, oracle_moves=oracle, detonations=det, false_acts=false, compliance=comp,
                   defuse_independent_compliance=dic, switchbacks=sb, finished=finished)


def test_a_result_row_reports_every_measure_of_its_episodes() -> None:
    row = ResultRow("lawnmower", "mars", "compliant:0.5", [
        episode(10, 5, 1, 0, 0.5, None, 2),
        episode(20, 10, 0, 2, None, 0.25, 0, finished=False),
        episode(30, 0, 2, 1, 1.0, 0.75, 1),
    ])
    d = row.to_dict()
    assert (d.pop("drone_planner"), d.pop("guidance"), d.pop("human")) == ("lawnmower", "mars", "compliant:0.5")
    sd = math.sqrt  # sample standard deviations by hand
    assert d == pytest.approx({
        "episodes": 3,
        "mean_total_moves": 20.0, "total_moves_ci95": 1.96 * 10.0 / sd(3),
        "mean_oracle_moves": 5.0,
        "mean_moves_over_oracle": 2.0, "moves_over_oracle_ci95": 0.0,  # 10/5 and 20/10; no ratio for oracle 0
        "detonations_per_round": 1.0, "detonations_ci95": 1.96 * 1.0 / sd(3),
        "false_acts_per_round": 1.0, "false_acts_ci95": 1.96 * 1.0 / sd(3),
        "compliance": 0.75, "compliance_ci95": 1.96 * sd(0.125) / sd(2),
        "defuse_independent_compliance": 0.5, "defuse_independent_compliance_ci95": 1.96 * sd(0.125) / sd(2),
        "switchbacks_per_round": 1.0, "switchbacks_ci95": 1.96 * 1.0 / sd(3),
        "unfinished": 1,
    }, rel=1e-12)


def test_a_result_row_without_episodes_reports_no_numbers() -> None:
    d = ResultRow("none", "mars", "random").to_dict()
    assert d["episodes"] == 0 and d["unfinished"] == 0
    assert math.isnan(d["mean_oracle_moves"]) and math.isnan(d["mean_total_moves"])


def test_the_setup_describes_its_game() -> None:
    setup = EvalSetup()
    assert setup.to_dict() == {"grid": "9x5", "targets": 4, "drones": 1, "fp": 0.10, "fn": 0.01, "episodes": 200,
                               "seed": 0, "cells_per_leg": 3, "maps": None}
    assert setup.grid == GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=47.397742, origin_lon_deg=8.545594)
    maps = (MapSpec(targets=((0, 1),)), MapSpec(targets=((2, 2),)))
    given = EvalSetup(cols=4, rows=3, episodes=50, maps=maps)
    assert given.n_episodes == 2 and given.to_dict()["episodes"] == 2 and given.to_dict()["maps"] == 2
    assert given.to_dict()["grid"] == "4x3"


def test_map_i_is_placed_and_seeded_from_seed_and_i_only() -> None:
    setup = EvalSetup(cols=4, rows=3, targets=2, drones=2, fp=0.2, fn=0.05, seed=11)
    for i in (0, 3):
        s = setup.scenario(i)
        rng = np.random.default_rng([11, i])
        flat = rng.choice(12, size=2, replace=False)
        assert s.targets == tuple(sorted((int(f) // 4, int(f) % 4) for f in flat))
        assert s.sensor == SensorModel(0.2, 0.05)
        assert s.person_start == (0, 0) and s.drone_starts == ((2, 3), (0, 3))
        assert s.noise_seed == episode_noise_seed(11, i)
        assert s.grid == setup.grid
    assert setup.scenario(0).targets != setup.scenario(1).targets or setup.scenario(0).noise_seed != \
        setup.scenario(1).noise_seed


def test_a_given_map_keeps_its_starts_or_takes_the_default_corners() -> None:
    maps = (MapSpec(targets=((1, 1), (0, 2))), MapSpec(targets=((2, 1),), person_start=(1, 0), drone_starts=((0, 0),)))
    setup = EvalSetup(cols=4, rows=3, drones=2, fp=0.3, fn=0.0, seed=4, maps=maps)
    first, second = setup.scenario(0), setup.scenario(1)
    assert first.targets == ((0, 2), (1, 1)) and first.person_start == (0, 0)
    assert first.drone_starts == ((2, 3), (0, 3)) and first.sensor == SensorModel(0.3, 0.0)
    assert first.noise_seed == episode_noise_seed(4, 0)
    assert second.targets == ((2, 1),) and second.person_start == (1, 0) and second.drone_starts == ((0, 0),)
    assert second.noise_seed == episode_noise_seed(4, 1)


def test_maps_are_paired_by_seed_and_episode_with_numbers_that_do_not_change() -> None:
    # the noise seeds and the person's generator of published runs: changing them changes every `mars eval` table
    assert episode_noise_seed(0, 0) == int(np.random.SeedSequence([0, 0, 2]).generate_state(1, np.uint64)[0])
    assert len({episode_noise_seed(s, i) for s in range(3) for i in range(3)}) == 9
    assert person_rng(5, 2).random() == np.random.default_rng([5, 2, 1]).random()
    assert person_rng(5, 2).random() != person_rng(2, 5).random()
    assert episode_noise_seed(3, 1) != int(np.random.SeedSequence([3, 1, 1]).generate_state(1, np.uint64)[0])


def fake_runner(order: str, calls: list[EpisodeTask], skip: int | None = None):  # type: ignore[no-untyped-def]
    """A runner that hands back, for task k, an episode whose total is k, in the given order."""
    def run(tasks: Sequence[EpisodeTask]):  # type: ignore[no-untyped-def]
        calls.extend(tasks)
        index = list(range(len(tasks)))
        for k in (reversed(index) if order == "reversed" else index):
            if k != skip:
                yield k, episode(k + 1, 1, 0, 0, None, None, 0)
    return run


def test_evaluate_hands_every_pair_its_episodes_and_configuration_whatever_order_they_come_back() -> None:
    setup = EvalSetup(cols=4, rows=3, targets=2, episodes=3, seed=9, cells_per_leg=2)
    people = [SimulatedPerson("compliant", 0.5), SimulatedPerson("random")]
    base = PlannerConfig(samples=17)
    for order in ("forward", "reversed"):
        calls: list[EpisodeTask] = []
        progress: list[tuple[int, int]] = []
        def record(done: int, total: int, seen: list[tuple[int, int]] = progress) -> None:
            seen.append((done, total))

        rows = evaluate(setup, ["lawnmower", "none"], people, guidance="mars-paper", base=base,
                        progress=record, runner=fake_runner(order, calls))
        assert progress == [(k, 12) for k in range(1, 13)]
        assert [(t[2].label, t[3]) for t in calls] == [(h.label, i) for _ in range(2) for h in people for i in range(3)]
        for t, dp in zip(calls, ["lawnmower"] * 6 + ["none"] * 6, strict=True):
            assert t[0] is setup
            assert t[1] == base.with_(variant="mars-paper", drone_planner=dp, cells_per_leg=2, seed=9)
        assert [(r["drone_planner"], r["guidance"], r["human"], r["episodes"]) for r in rows] == [
            ("lawnmower", "mars-paper", "compliant:0.5", 3), ("lawnmower", "mars-paper", "random", 3),
            ("none", "mars-paper", "compliant:0.5", 3), ("none", "mars-paper", "random", 3)]
        assert [r["mean_total_moves"] for r in rows] == [2.0, 5.0, 8.0, 11.0]  # tasks 1-3, 4-6, ... in each row


def test_evaluate_without_a_base_plans_with_the_default_configuration() -> None:
    calls: list[EpisodeTask] = []
    evaluate(EvalSetup(episodes=1), ["greedy"], [SimulatedPerson("greedy")], runner=fake_runner("forward", calls))
    assert calls[0][1] == PlannerConfig(drone_planner="greedy")


def test_an_episode_the_runner_never_hands_back_is_an_error() -> None:
    setup = EvalSetup(episodes=2)
    with pytest.raises(RuntimeError, match=r"^episode task 2 was never played$"):
        evaluate(setup, ["none", "random"], [SimulatedPerson("random")], runner=fake_runner("forward", [], skip=2))


def test_one_tiny_round_reports_what_its_log_says() -> None:
    setup = EvalSetup(cols=3, rows=2, targets=1, episodes=1, seed=1, fp=0.0, fn=0.0)
    scenario = setup.scenario(0)
    log: list = []  # type: ignore[type-arg]
    ep = run_episode(scenario, PlannerConfig(), SimulatedPerson("compliant"), person_rng(1, 0), log=log)
    m = compute_metrics(log)
    assert ep == Episode(total_moves=m.total_moves, oracle_moves=oracle_moves(scenario.person_start, scenario.targets),
                         detonations=m.detonations, false_acts=m.false_acts, compliance=m.compliance_rate,
                         defuse_independent_compliance=m.defuse_independent_compliance_rate,
                         switchbacks=ep.switchbacks, finished=True)
    assert type(log[0]).__name__ == "MissionCreated" and log[0].config.guidance == "mars"
    assert log[0].config.drone_planner == "mars" and log[0].config.cells_per_leg == 3
    assert ep.total_moves >= ep.oracle_moves >= 2
    assert play((setup, PlannerConfig(), SimulatedPerson("compliant"), 0)) == ep  # play seeds it the same way


def test_a_round_cut_short_is_unfinished() -> None:
    setup = EvalSetup(cols=3, rows=2, targets=2, episodes=1, seed=1)
    ep = run_episode(setup.scenario(0), PlannerConfig(), SimulatedPerson("random"), person_rng(1, 0), max_turns=1)
    assert not ep.finished and ep.total_moves == 1


def test_evaluate_without_a_runner_plays_every_task_here_in_order() -> None:
    setup = EvalSetup(cols=3, rows=2, targets=1, episodes=2, seed=3, fp=0.0, fn=0.0)
    people = [SimulatedPerson("random")]
    progress: list[tuple[int, int]] = []
    rows = evaluate(setup, ["none"], people, progress=lambda done, total: progress.append((done, total)))
    cfg = PlannerConfig().with_(variant="mars", drone_planner="none", cells_per_leg=3, seed=3)
    expected = ResultRow("none", "mars", "random", [play((setup, cfg, people[0], i)) for i in range(2)])
    assert json.dumps(rows, sort_keys=True) == json.dumps([expected.to_dict()], sort_keys=True)
    assert progress == [(1, 2), (2, 2)]


def walled_area() -> SearchArea:
    """The 3 x 4 grid with (0, 3) outside the area and a no-go strip at (0, 1) and (1, 1): open below it."""
    spec = AreaSpec.parse({"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]})
    inside, blocked = np.ones(GRID.shape, bool), np.zeros(GRID.shape, bool)
    inside[0, 3] = False
    blocked[0:2, 1] = True
    return SearchArea(spec, GRID, inside, blocked)


def test_a_setup_on_an_area_describes_the_areas_grid_its_open_cells_and_its_size() -> None:
    area = walled_area()
    setup = EvalSetup(targets=2, area=area, episodes=3)
    lons, lats = [8.0, 8.1, 8.1, 8.0], [47.0, 47.0, 47.1, 47.0]
    size = abs(Geod(ellps="WGS84").polygon_area_perimeter(lons, lats)[0])
    assert setup.to_dict() == {"grid": "4x3", "targets": 2, "drones": 1, "fp": 0.10, "fn": 0.01, "episodes": 3,
                               "seed": 0, "cells_per_leg": 3, "maps": None, "open_cells": 9,
                               "area_m2": round(size, 1)}
    assert setup.grid is area.grid
    for i in range(4):  # the targets and the starts on open cells
        s = setup.scenario(i)
        assert s.area is area and all(area.walkable[t] for t in s.targets)
        assert area.walkable[s.person_start] and all(area.walkable[d] for d in s.drone_starts)


def test_a_round_on_an_area_walks_the_person_and_the_oracle_around_its_walls() -> None:
    area = walled_area()
    setup = EvalSetup(fp=0.0, fn=0.0, seed=2, area=area, maps=(MapSpec(targets=((0, 2),), person_start=(0, 0)),))
    scenario = setup.scenario(0)
    assert scenario.area is area and scenario.person_start == (0, 0)
    log: list = []  # type: ignore[type-arg]
    ep = run_episode(scenario, PlannerConfig(drone_planner="none"), SimulatedPerson("greedy"), person_rng(2, 0),
                     log=log)
    # around the strip: (1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), and one act (3 without the walls)
    assert ep.oracle_moves == 6 + 1
    moves = [(e.row, e.col) for e in log if type(e).__name__ == "PersonMoved"]
    assert moves and not any(area.walls[m] for m in moves)
    assert ep.finished and ep.total_moves >= 7


@pytest.mark.parametrize(("rows", "cols"), [(1, 4), (4, 1)])
def test_a_maps_file_for_a_one_row_or_one_column_grid_is_read(rows: int, cols: int) -> None:
    grid = GridSpec(rows=rows, cols=cols, cell_size_m=4.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
    last = [rows - 1, cols - 1]
    assert parse_maps([json.dumps({"targets": [last]})], grid) == (MapSpec(targets=((rows - 1, cols - 1),)),)


def person_steps(log: Sequence[Event]) -> list[PersonMoved | PersonActed]:
    return [e for e in log if isinstance(e, (PersonMoved, PersonActed))]


def test_a_rounds_log_is_timed_by_turn_and_a_compliant_person_does_what_it_is_shown() -> None:
    setup = EvalSetup(cols=4, rows=3, targets=2, seed=6, fp=0.05, fn=0.0)
    log: list[Event] = []
    ep = run_episode(setup.scenario(0), PlannerConfig(cells_per_leg=2), SimulatedPerson("compliant"),
                     person_rng(6, 0), log=log)
    created = log[0]
    assert isinstance(created, MissionCreated) and created.t_s == 0.0
    assert created.config.mission_id == "eval" and created.config.cells_per_leg == 2
    # the first drone turn at t = 1, the k-th person action at t = k + 1 and the drone turn after it at that time
    steps = person_steps(log)
    assert [e.t_s for e in steps] == [k + 1.0 for k in range(1, len(steps) + 1)]
    t = 1.0
    for e in log[1:]:
        if isinstance(e, (PersonMoved, PersonActed)):
            t += 1.0
        assert e.t_s == t
    assert ep.finished and ep.total_moves == len(steps)
    # each action the one shown, recorded with it; so the person complied every time
    assert all(e.recommended == (e.direction if isinstance(e, PersonMoved) else "act") for e in steps)
    assert all(e.recommended is not None for e in steps) and ep.compliance == 1.0


def test_random_drones_draw_each_turns_legs_from_the_seed_and_the_turns_count() -> None:
    # every plan counts a turn (the drones' and the person's): drone turn k draws from [seed, 2k, drones]
    setup = EvalSetup(cols=4, rows=3, targets=2, drones=2, seed=8, fp=0.0, fn=0.0)
    scenario = setup.scenario(0)
    log: list[Event] = []
    run_episode(scenario, PlannerConfig(drone_planner="random", seed=8, cells_per_leg=2), SimulatedPerson("compliant"),
                person_rng(8, 0), log=log)
    where = dict(enumerate(scenario.drone_starts, start=1))
    turns = [[e for e in log[i:i + 2]] for i, e in enumerate(log) if isinstance(e, LegAssigned) and e.system_id == 1]
    assert len(turns) >= 2
    for k, legs in enumerate(turns):
        rng = np.random.default_rng([8, 2 * k, 2])
        for leg in legs:
            assert isinstance(leg, LegAssigned)
            assert leg.cells == random_leg((3, 4), where[leg.system_id], 2, rng)
            where[leg.system_id] = leg.cells[-1]


class Pacing:
    """A stand-in person who steps east and west for ever (never acts): the round runs to its cap."""

    label = "pacing"

    def choose(self, pmf: object, resolved: object, here: tuple[int, int], recommended: str | None,
               rng: np.random.Generator, *, walls: object = None) -> str:
        return "E" if here[1] == 0 else "W"


@pytest.mark.parametrize("max_turns", [None, 0])
def test_a_round_that_never_ends_stops_after_20_person_actions_a_cell(max_turns: int | None) -> None:
    setup = EvalSetup(cols=3, rows=2, targets=1, seed=1)
    ep = run_episode(setup.scenario(0), PlannerConfig(drone_planner="none"), Pacing(),  # type: ignore[arg-type]
                     person_rng(1, 0), max_turns=max_turns)
    assert ep.total_moves == 20 * 6 and not ep.finished


def test_play_cuts_the_round_at_the_setups_turns() -> None:
    setup = EvalSetup(cols=3, rows=2, targets=2, episodes=1, seed=1, max_turns=2)
    ep = play((setup, PlannerConfig(drone_planner="none"), SimulatedPerson("random"), 0))
    assert ep.total_moves == 2 and not ep.finished


def test_given_maps_on_an_area_start_on_its_open_cells() -> None:
    area = walled_area()
    setup = EvalSetup(drones=2, area=area, maps=(MapSpec(targets=((2, 2),)),))
    s = setup.scenario(0)
    assert (s.person_start, s.drone_starts) == default_starts(area.grid, 2, area)
    assert area.walkable[s.person_start] and all(area.walkable[d] for d in s.drone_starts)
    assert default_starts(area.grid, 2, None)[1] != s.drone_starts  # the grid's corners: (0, 3) is outside


def replay(log: Sequence[Event], config: PlannerConfig) -> tuple[Plan, list[tuple[Cell, ...]]]:
    """Re-plan the round from its log as a restart does: a plan at each marker (a group of ``LegAssigned``, a
    ``GuidancePlanned``) on the state so far, with the memory of the plan before and the events since it."""
    created = log[0]
    assert isinstance(created, MissionCreated)
    state, memory, pending = initial_state(created), None, list[Event]()
    last: Plan | None = None
    legs: list[tuple[Cell, ...]] = []
    for before, event in itertools.pairwise(log):
        kind: PlanKind | None = "guidance" if isinstance(event, GuidancePlanned) else \
            "legs" if isinstance(event, LegAssigned) and not isinstance(before, LegAssigned) else None
        if kind is not None:
            last = plan(kind, state, memory, config, tuple(pending))
            memory, pending = last.memory, []
            legs += [tuple(last.robot_legs.get(sid, ())) for sid in sorted(state.drones)] if kind == "legs" else []
        state = apply(state, event)
        if not isinstance(event, (LegAssigned, GuidancePlanned)):
            pending.append(event)
    assert last is not None
    return last, legs


def test_a_rounds_switchbacks_are_the_last_guidances_as_a_replay_of_its_log_counts_them() -> None:
    setup = EvalSetup(cols=5, rows=4, targets=3, seed=5)
    cfg = PlannerConfig()
    log: list[Event] = []
    ep = run_episode(setup.scenario(0), cfg, SimulatedPerson("compliant"), person_rng(5, 0), log=log)
    last, legs = replay(log, cfg)
    assert legs == [e.cells for e in log if isinstance(e, LegAssigned)]
    assert ep.switchbacks == last.guidance.switchbacks == 1


def test_a_scenario_without_a_noise_seed_reads_as_a_mission_named_eval() -> None:
    # Environment.of_mission: no noise_seed -> the seed of the mission id, crc32 of its name (what `mars serve`
    # gives a simulated mission named "eval" on the same scenario)
    scenario = dataclasses.replace(EvalSetup(cols=4, rows=3, targets=2, seed=3, fp=0.3, fn=0.2).scenario(0),
                                   noise_seed=None)
    logs = []
    for s in (scenario, dataclasses.replace(scenario, noise_seed=zlib.crc32(b"eval")),
              dataclasses.replace(scenario, noise_seed=zlib.crc32(b"other"))):
        log: list[Event] = []
        run_episode(s, PlannerConfig(), SimulatedPerson("compliant"), person_rng(3, 0), log=log, max_turns=6)
        logs.append([e for e in log if not isinstance(e, MissionCreated)])
    assert logs[0] == logs[1]
    assert logs[0] != logs[2]  # the seed decides the readings of this round


def test_a_greedy_person_on_an_area_walks_around_the_strip_to_the_target_the_drone_read() -> None:
    area = walled_area()
    setup = EvalSetup(fp=0.0, fn=0.0, seed=2, area=area, maps=(MapSpec(targets=((0, 2),), person_start=(0, 0)),))
    log: list[Event] = []
    ep = run_episode(setup.scenario(0), PlannerConfig(), SimulatedPerson("greedy"), person_rng(2, 0), log=log)
    # it acts on its own cell (the best p * 0.9^d of a uniform prior), then walks to (0, 2), the likeliest cell
    # once the drone has read the cells below and then (0, 2) itself: the only shortest way is round the strip,
    # south first (east is the strip at (0, 1), which the rules refuse)
    steps = [("act", e.row, e.col) if isinstance(e, PersonActed) else (e.direction, e.row, e.col)
             for e in person_steps(log)]
    assert steps == [("act", 0, 0), ("S", 1, 0), ("S", 2, 0), ("E", 2, 1), ("E", 2, 2), ("N", 1, 2), ("N", 0, 2),
                     ("act", 0, 2)]
    assert ep == Episode(total_moves=8, oracle_moves=7, detonations=0, false_acts=1, compliance=ep.compliance,
                         defuse_independent_compliance=ep.defuse_independent_compliance, switchbacks=ep.switchbacks,
                         finished=True)


def test_a_random_person_on_an_area_only_steps_on_its_open_cells() -> None:
    area = walled_area()
    setup = EvalSetup(targets=2, seed=4, area=area)
    log: list[Event] = []
    ep = run_episode(setup.scenario(0), PlannerConfig(drone_planner="none"), SimulatedPerson("random"),
                     person_rng(4, 0), log=log, max_turns=40)
    moves = [(e.row, e.col) for e in log if isinstance(e, PersonMoved)]
    assert len(moves) >= 10 and all(area.walkable[m] for m in moves)
    assert ep.total_moves == len(person_steps(log))
