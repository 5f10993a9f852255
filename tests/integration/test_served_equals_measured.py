"""Served equals measured: a seeded map played by the evaluator and through a running `mars serve` over HTTP,
by the same simulated person, is the same round: actions, drone cells, readings, total moves."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.served import game, play_served, serve, total_moves
from mission import event_to_dict
from planner.config import PlannerConfig
from planner.evaluate import EvalSetup, person_rng, run_episode
from planner.humans import SimulatedPerson


def _parts(events: list[dict[str, Any]]) -> dict[str, list[Any]]:
    return {
        "actions": [e.get("direction", "act") for e in events if e["type"] in ("PersonMoved", "PersonActed")],
        "drone_cells": [(e["system_id"], e["row"], e["col"]) for e in events if e["type"] == "DroneMoved"],
        "readings": [(e["row"], e["col"], e["present"]) for e in events if e["type"] == "Reading"],
        "legs": [(e["system_id"], e["cells"]) for e in events if e["type"] == "LegAssigned"],
    }


def test_a_seeded_map_played_by_the_evaluator_and_over_http_is_the_same_round(tmp_path: Path) -> None:
    setup = EvalSetup(episodes=3, seed=11)
    people = [SimulatedPerson("compliant"), SimulatedPerson("compliant", 0.7), SimulatedPerson("greedy")]
    with serve(tmp_path / "served.db") as http:
        for i, person in enumerate(people):
            scenario = setup.scenario(i)
            log: list[Any] = []
            episode = run_episode(scenario, PlannerConfig(), person, person_rng(setup.seed, i), log=log)
            measured = [event_to_dict(e) for e in log]
            served = play_served(http, f"round-{i}", scenario, person, person_rng(setup.seed, i))
            a, b = _parts(measured), _parts(served)
            assert a["actions"] and a["readings"] and episode.finished
            assert served[-1]["type"] != "LegAssigned"  # the round ended on the person's action, not mid-turn
            for key in a:
                assert a[key] == b[key], f"{person.label}: {key} differ"
            assert total_moves(served) == episode.total_moves
            assert game(measured) == game(served)  # and every other event, in the same order
