"""The Monte Carlo evaluator, `mars eval` and `mars bench planner` on small runs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from mars.cli import main
from planner import PlannerConfig
from planner.errors import ConfigError
from planner.evaluate import EvalSetup, evaluate, run_episode
from planner.humans import SimulatedPerson


def test_human_model_parsing() -> None:
    assert SimulatedPerson.parse("compliant") == SimulatedPerson("compliant", 1.0)
    assert SimulatedPerson.parse("compliant:0.7").compliance == 0.7
    assert SimulatedPerson.parse("greedy").kind == "greedy"
    for bad in ("compliant:2", "lazy", "random:1"):
        with pytest.raises(ConfigError):
            SimulatedPerson.parse(bad)


def test_an_episode_ends_with_every_target_resolved_and_counts_add_up() -> None:
    setup = EvalSetup(episodes=1)
    scenario = setup.scenario(0)
    ep = run_episode(scenario, PlannerConfig(), SimulatedPerson("compliant"), np.random.default_rng(0))
    assert ep.finished
    assert ep.total_moves >= ep.oracle_moves  # nobody beats the oracle
    assert ep.compliance == 1.0


def test_a_person_who_ignores_the_drone_is_slower_than_one_who_follows() -> None:
    setup = EvalSetup(episodes=6, seed=5)
    res = evaluate(setup, ["mars", "none"], [SimulatedPerson("compliant")])
    by = {r["drone_planner"]: r for r in res}
    assert by["mars"]["mean_total_moves"] < by["none"]["mean_total_moves"]
    assert by["mars"]["false_acts_per_round"] < by["none"]["false_acts_per_round"]
    for r in res:
        assert r["episodes"] == 6 and r["unfinished"] == 0
        assert r["mean_moves_over_oracle"] >= 1.0


def test_mars_eval_cli_writes_the_json_of_the_issue(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "eval.json"
    code = main(["eval", "--episodes", "2", "--guidance", "mars", "--drone-planner", "mars,lawnmower", "--human",
                 "compliant:0.9", "--seed", "3", "--json", str(out)])
    assert code == 0
    printed = capsys.readouterr()
    assert "moves/oracle" in printed.out and "lawnmower" in printed.out
    assert "episodes" in printed.err  # the progress bar
    data = json.loads(out.read_text())
    assert data["config"]["grid"] == "9x5" and data["config"]["episodes"] == 2
    assert [r["drone_planner"] for r in data["results"]] == ["mars", "lawnmower"]
    for r in data["results"]:
        assert r["guidance"] == "mars" and r["human"] == "compliant:0.9" and r["episodes"] == 2
        for key in ("mean_total_moves", "mean_moves_over_oracle", "detonations_per_round", "switchbacks_per_round"):
            assert isinstance(r[key], float)


def test_mars_eval_rejects_bad_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "--grid", "9by5"]) == 2
    assert main(["eval", "--drone-planner", "teleport"]) == 2
    assert main(["eval", "--human", "lazy"]) == 2
    err = capsys.readouterr().err
    assert "--grid" in err and "teleport" in err and "lazy" in err


def test_bench_planner_quick_reports_cases_beside_the_baseline() -> None:
    import bench.planner as bp

    result = bp.run(argparse.Namespace(quick=True, repeats=3, variant="mars"))
    assert result["name"] == "planner"
    grids = [c["grid"] for c in result["cases"]]
    assert grids == ["9x5", "128x128"]
    for case in result["cases"]:
        assert case["median_ms"] > 0 and case["baseline_median_ms"] > 0
    for row in result["rows"]:
        assert {"figure", "value", "unit", "baseline", "baseline_value", "ratio", "goal", "met"} <= set(row)


def test_two_drones_and_a_larger_grid_play_to_the_end() -> None:
    setup = EvalSetup(cols=7, rows=6, targets=3, drones=2, episodes=2, seed=2)
    res = evaluate(setup, ["mars", "lawnmower"], [SimulatedPerson("compliant", 0.9)])
    for r in res:
        assert r["unfinished"] == 0 and r["mean_total_moves"] >= r["mean_oracle_moves"]
