"""The belief-sampling rows of ``mars bench planner``: timed beside the MDP step on the same states."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bench.planner import _SameStates, _state
from bench.report import validate_result
from mars.cli import main
from planner import PlannerConfig


def test_sampling_rows_time_both_planners_on_the_same_cases(tmp_path: Path) -> None:
    out = tmp_path / "planner.json"
    assert main(["bench", "planner", "--quick", "--sampling-only", "--sampling-repeats", "3",
                 "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    validate_result(result)
    cases = result["extra"]["sampling_cases"]
    # --quick: the study grid only, with one drone and with four (count known and unknown, and an unknown count
    # from the study's flat prior: a service's load)
    assert [(c["grid"], c["drones"], c["targets_known"], c["opening"]) for c in cases] == [
        ("9x5", 1, True, False), ("9x5, 4 drones", 4, True, False), ("9x5, 4 drones, count unknown", 4, False, False),
        ("9x5, 4 drones, count unknown, opening", 4, False, True)]
    for case in cases:
        assert 0 < case["median_ms"] <= case["max_ms"] and case["mdp_median_ms"] > 0
        assert case["cpu_median_ms"] > 0 and case["mdp_cpu_median_ms"] > 0
        assert case["p99_ms"] is None and case["cpu_p99_ms"] is None  # 3 steps: a p99 would be the slowest one
    assert not any("p99" in r["figure"] for r in result["rows"])
    medians = [r for r in result["rows"] if r["figure"].endswith("median")]
    assert [r["figure"].endswith("CPU median") for r in medians] == [False, False, True, False, True, False, True]
    assert medians[0]["goal"] == "<= 10 ms" and medians[0]["met"] in (True, False)
    assert all(r["goal"] is None for r in medians[1:])  # the goal is the issue's, for the study game


def test_both_planners_are_timed_on_the_same_states() -> None:
    """Every configuration of a step plans on the same state: the MDP step sees the belief-sampling step's PMF, and
    two copies of one configuration plan alike at every step (same state, same new events, each its own memory)."""
    state = _state(5, 9, 4, np.random.default_rng(1), targets=4.0, known=False)
    cfg = PlannerConfig(variant="hindsight")
    run = _SameStates(state, [cfg, cfg, PlannerConfig(variant="mars")], seed=2)
    pmfs = []
    for _ in range(4):
        before = run.state
        run.step()
        assert run.state is not before  # the drones flew the first configuration's legs
        first, copy, mdp = run.memories
        assert first.route == copy.route
        assert np.array_equal(first.pmf, copy.pmf) and np.array_equal(first.pmf, mdp.pmf)
        pmfs.append(first.pmf)
    assert not np.array_equal(pmfs[0], pmfs[-1])  # the readings moved the belief between steps
    assert [len(t) for t in run.cpu] == [4, 4, 4] and [len(t) for t in run.wall] == [4, 4, 4]


def test_an_opening_case_starts_over_from_the_first_state() -> None:
    state = _state(5, 9, 4, np.random.default_rng(1), targets=4.0, known=False)
    run = _SameStates(state, [PlannerConfig(variant="hindsight")], seed=2, restart_every=2)
    read = []
    for _ in range(5):
        run.step()
        b = run.state.belief
        read.append(int(b.n_present.sum() + b.n_absent.sum()))
    # each step flies one leg per drone (3 cells each); steps 3 and 5 start a new mission from the first state
    assert read[1] > read[0] and read[2] < read[1] and read[3] > read[2] and read[4] < read[3]
    assert read[2] == read[0] and read[4] == read[0]
