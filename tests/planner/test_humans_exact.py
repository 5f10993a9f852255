"""The simulated people of `mars eval`: each kind's choice against a twin random generator or a brute-force
search of the grid, and the command line's person names refused word for word."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import ConfigError
from planner.humans import GREEDY_DISCOUNT, SimulatedPerson, greedy_action


@pytest.mark.parametrize(("text", "kind", "compliance", "label"), [
    ("compliant", "compliant", 1.0, "compliant:1"),
    ("compliant:", "compliant", 1.0, "compliant:1"),
    ("compliant:0.25", "compliant", 0.25, "compliant:0.25"),
    ("compliant:0", "compliant", 0.0, "compliant:0"),
    ("compliant:1", "compliant", 1.0, "compliant:1"),
    ("greedy", "greedy", 1.0, "greedy"),
    ("random", "random", 1.0, "random"),
])
def test_person_names_parse_to_their_kind_and_label(text: str, kind: str, compliance: float, label: str) -> None:
    person = SimulatedPerson.parse(text)
    assert (person.kind, person.compliance, person.label) == (kind, compliance, label)


@pytest.mark.parametrize(("text", "message"), [
    ("compliant:x", "human: compliance must be a number in [0, 1], got 'x'"),
    ("compliant:1.5", "human: compliance must be in [0, 1], got 1.5"),
    ("compliant:-0.1", "human: compliance must be in [0, 1], got -0.1"),
    ("greedy:1", "human: expected compliant[:C], greedy or random, got 'greedy:1'"),
    ("random:0.5", "human: expected compliant[:C], greedy or random, got 'random:0.5'"),
    ("lazy", "human: expected compliant[:C], greedy or random, got 'lazy'"),
    ("", "human: expected compliant[:C], greedy or random, got ''"),
])
def test_bad_person_names_are_refused_word_for_word(text: str, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        SimulatedPerson.parse(text)
    assert err.value.field == "human" and str(err.value) == message


RESOLVED = np.array([[False, False, True], [False, True, False]])
PMF = np.array([[0.2, 0.1, 0.0], [0.3, 0.0, 0.6]])


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("compliance", [0.0, 0.4, 1.0])
def test_a_compliant_person_follows_with_its_probability_else_takes_a_random_legal_action(
        seed: int, compliance: float) -> None:
    person = SimulatedPerson("compliant", compliance)
    here = (0, 1)  # N off the grid; S, E, W legal; resolved? no: (0, 1) is open, so "act" too
    legal = ["S", "E", "W", "act"]
    for recommended in ("E", "N", None):
        rng, twin = np.random.default_rng(seed), np.random.default_rng(seed)
        got = [person.choose(PMF, RESOLVED, here, recommended, rng) for _ in range(20)]
        expected = []
        for _ in range(20):
            if recommended in legal and twin.random() < compliance:
                expected.append(recommended)
            else:
                expected.append(legal[int(twin.integers(len(legal)))])
        assert got == expected


def test_a_random_person_ignores_the_recommendation_and_the_walls_bar_its_moves() -> None:
    walls = np.array([[False, False, False], [False, False, True]])
    person = SimulatedPerson("random")
    rng, twin = np.random.default_rng(7), np.random.default_rng(7)
    got = [person.choose(PMF, RESOLVED, (1, 1), "E", rng, walls=walls) for _ in range(30)]
    legal = ["N", "W"]  # (1, 1) is resolved (no act), S is off the grid, E is a wall
    assert got == [legal[int(twin.integers(2))] for _ in range(30)]


def greedy_by_hand(pmf: np.ndarray, resolved: np.ndarray, here: tuple[int, int]) -> tuple[int, int]:
    """The first cell, in reading order, of the best p * 0.9^distance among the unresolved cells."""
    best, goal = -1.0, here
    for r in range(pmf.shape[0]):
        for c in range(pmf.shape[1]):
            if not resolved[r, c]:
                score = pmf[r, c] * GREEDY_DISCOUNT ** (abs(r - here[0]) + abs(c - here[1]))
                if score > best:
                    best, goal = score, (r, c)
    return goal


@pytest.mark.parametrize("seed", range(8))
def test_a_greedy_person_walks_rows_first_to_the_best_discounted_cell_and_acts_there(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pmf = rng.uniform(0.0, 1.0, size=(4, 5)).round(2)
    resolved = rng.uniform(size=(4, 5)) < 0.3
    here = (int(rng.integers(4)), int(rng.integers(5)))
    goal = greedy_by_hand(pmf, resolved, here)
    got = greedy_action(pmf, resolved, here)
    if goal == here:
        assert got == "act"
    elif goal[0] != here[0]:
        assert got == ("S" if goal[0] > here[0] else "N")
    else:
        assert got == ("E" if goal[1] > here[1] else "W")
    person = SimulatedPerson("greedy")
    assert person.choose(pmf.tolist(), resolved.tolist(), here, "act", np.random.default_rng(0)) == got


def test_a_greedy_person_weighs_distance_by_0_9_a_step() -> None:
    # 0.5 two steps away (0.405) beats 0.44 one step away (0.396); three steps away (0.3645) it loses to 0.44 here
    assert greedy_action(np.array([[0.0, 0.44, 0.5]]), np.zeros((1, 3), bool), (0, 0)) == "E"
    assert greedy_action(np.array([[0.44, 0.0, 0.0, 0.5]]), np.zeros((1, 4), bool), (0, 0)) == "act"
    assert greedy_action(np.array([[0.0, 0.0, 0.0, 0.5]]), np.zeros((1, 4), bool), (0, 3)) == "act"


def test_a_greedy_person_walks_around_walls_to_what_it_can_reach() -> None:
    walls = np.array([[False, True, False], [False, False, False]])
    pmf = np.array([[0.1, 0.0, 0.9], [0.0, 0.0, 0.0]])
    # the 0.9 is reached by the south: S, E, E, N
    assert greedy_action(pmf, np.zeros((2, 3), bool), (0, 0), walls=walls) == "S"
    cut = np.array([[False, True, False], [False, True, False]])  # now it cannot be reached: act on the 0.1
    assert greedy_action(pmf, np.zeros((2, 3), bool), (0, 0), walls=cut) == "act"
    person = SimulatedPerson("greedy")
    assert person.choose(pmf, np.zeros((2, 3), bool), (0, 0), None, np.random.default_rng(0),
                         walls=walls.astype(int)) == "S"


def test_a_greedy_person_with_nothing_left_acts_here_or_steps_south_or_the_first_legal_way() -> None:
    everything = np.ones((2, 3), bool)
    zero = np.zeros((2, 3))
    assert greedy_action(zero, everything, (0, 1)) == "S"
    assert greedy_action(zero, everything, (1, 1)) == "N"  # S off the grid: the first legal move (N, S, E, W)
    assert greedy_action(zero, everything, (1, 0)) == "N"
    walls = np.array([[True, False, True], [False, False, False]])
    assert greedy_action(zero, everything, (1, 0), walls=walls) == "E"  # N is a wall, S off the grid
    only_here = everything.copy()
    only_here[1, 2] = False
    assert greedy_action(zero, only_here, (1, 2)) == "act"  # its own cell, p = 0: still the best it has


def test_a_greedy_person_with_nothing_left_steps_south_before_the_first_legal_way() -> None:
    everything = np.ones((3, 3), bool)
    assert greedy_action(np.zeros((3, 3)), everything, (1, 1)) == "S"  # N, S, E and W all legal
    walls = np.zeros((3, 3), bool)
    walls[2, 1] = True
    assert greedy_action(np.zeros((3, 3)), everything, (1, 1), walls=walls) == "N"  # S a wall: N, the first


def test_a_greedy_person_on_a_resolved_cell_walks_to_an_open_cell_even_at_p_0() -> None:
    resolved = np.ones((2, 3), bool)
    resolved[0, 0] = False
    assert greedy_action(np.zeros((2, 3)), resolved, (0, 1)) == "W"  # not "S", its move with nothing left
    assert greedy_action(np.zeros((2, 3)), resolved, (0, 0)) == "act"


class EdgeRng:
    """A stand-in generator whose uniform draws are exactly 0 (the edge of [0, 1)) and integer draws 0."""

    def random(self) -> float:
        return 0.0

    def integers(self, n: int) -> int:
        return 0


def test_a_person_of_compliance_0_never_follows_even_on_a_draw_of_exactly_0() -> None:
    here = (0, 1)  # S, E, W and act legal
    never = SimulatedPerson("compliant", 0.0)
    assert never.choose(PMF, RESOLVED, here, "E", EdgeRng()) == "S"  # type: ignore[arg-type]
    some = SimulatedPerson("compliant", 1e-9)
    assert some.choose(PMF, RESOLVED, here, "E", EdgeRng()) == "E"  # type: ignore[arg-type]
