"""Every person model plays `mars eval` to a pinned outcome on a fixed seed.

The map, the sensor noise and the person's random choices all come from ``--seed``, so one episode per model is
a fixed game: these are its exact outcomes (measured once with this command, and asserted so that a change in
the rules, e.g. the detonation rule, or in a person model shows up as a changed game, not a type check).
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest

from mars.cli import main

ARGS = ["eval", "--episodes", "1", "--seed", "3", "--guidance", "mars", "--drone-planner", "mars", "--no-progress"]
# person -> (total moves, oracle moves, detonations, false acts, switchbacks, compliance, defuse-indep. compliance)
EXPECTED = {
    "compliant:0.5": (29, 16, 1, 2, 1, Fraction(21, 29), Fraction(3, 4)),
    "greedy": (17, 16, 1, 0, 0, Fraction(11, 17), Fraction(11, 17)),
    "random": (369, 16, 4, 35, 0, Fraction(10, 41), Fraction(45, 167)),
}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, float]]:
    out: Path = tmp_path_factory.mktemp("eval") / "eval.json"
    assert main([*ARGS, "--human", ",".join(EXPECTED), "--json", str(out)]) == 0
    return {r["human"]: r for r in json.loads(out.read_text())["results"]}


@pytest.mark.parametrize("human", list(EXPECTED))
def test_each_person_model_plays_its_pinned_game(results: dict[str, dict[str, float]], human: str) -> None:
    moves, oracle, detonations, false_acts, switchbacks, compliance, defuse_independent = EXPECTED[human]
    r = results[human]
    assert r["episodes"] == 1 and r["unfinished"] == 0
    got = (r["mean_total_moves"], r["mean_oracle_moves"], r["detonations_per_round"], r["false_acts_per_round"],
           r["switchbacks_per_round"])
    assert got == (moves, oracle, detonations, false_acts, switchbacks)
    assert r["mean_moves_over_oracle"] == pytest.approx(moves / oracle)
    assert r["compliance"] == pytest.approx(float(compliance))
    assert r["defuse_independent_compliance"] == pytest.approx(float(defuse_independent))


def test_the_models_differ_as_their_definitions_say(results: dict[str, dict[str, float]]) -> None:
    """Greedy acts only where the PMF is best (no more false acts than a half-compliant person); the random walker
    wanders and sets targets off."""
    assert results["greedy"]["false_acts_per_round"] <= results["compliant:0.5"]["false_acts_per_round"]
    assert results["random"]["detonations_per_round"] > results["compliant:0.5"]["detonations_per_round"] > 0
    assert results["random"]["mean_total_moves"] > 4 * results["greedy"]["mean_total_moves"]
