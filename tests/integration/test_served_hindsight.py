"""The belief-sampling planner as served: a seeded map played by the evaluator and through a running
`mars serve` over HTTP with ``guidance: hindsight`` is the same round (its layouts are seeded by the event count,
not by the mission's name)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.served import game, play_served, serve, total_moves
from mission import event_to_dict
from planner.config import PlannerConfig
from planner.evaluate import EvalSetup, person_rng, run_episode
from planner.humans import SimulatedPerson


def test_hindsight_rounds_served_over_http_equal_the_evaluators(tmp_path: Path) -> None:
    setup = EvalSetup(episodes=2, seed=12)
    person = SimulatedPerson("compliant")
    with serve(tmp_path / "served.db") as http:
        for i in range(2):
            scenario = setup.scenario(i)
            log: list[Any] = []
            episode = run_episode(scenario, PlannerConfig(variant="hindsight"), person, person_rng(setup.seed, i),
                                  log=log)
            measured = [event_to_dict(e) for e in log]
            served = play_served(http, f"hs-{i}", scenario, person, person_rng(setup.seed, i), guidance="hindsight")
            assert episode.finished and total_moves(served) == episode.total_moves
            assert game(measured) == game(served)
