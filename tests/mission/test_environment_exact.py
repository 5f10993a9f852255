"""The environment's noise, exactly: SplitMix64 as published (a replay, the evaluator and the service must draw
the same noise for the same reading on any machine), the seed of a mission, and what the truth answers."""

from __future__ import annotations

import numpy as np
import pytest

from mission import Environment, Scenario, SensorModel
from mission.environment import _splitmix64, mission_seed, uniform
from mission.scenario import STUDY_GRID

GOLDEN = 0x9E3779B97F4A7C15


def test_splitmix64_gives_the_reference_outputs() -> None:
    # Vigna's splitmix64.c seeded with 0: its n-th output is the mix of n * GOLDEN, which is _splitmix64((n-1) * GOLDEN)
    assert [_splitmix64((n * GOLDEN) % 2**64) for n in range(4)] == [
        0xE220A8397B1DCDAF,
        0x6E789E6AA1B965F4,
        0x06C45D188009454F,
        0xF88BB8A8724C81EC,
    ]
    assert _splitmix64(2**64 - GOLDEN) == 0  # the sum wraps at 64 bits


def test_the_uniform_draws_of_a_seed_are_pinned() -> None:
    assert uniform(0, 0) == 0.6524484863740323
    assert uniform(1, 2) == 0.737699252690117
    assert uniform(7, 3) == 0.42056992093657886
    assert (
        uniform(-1, 5) == uniform(2**64 - 1, 5) == 0.20852775745463303
    )  # seeds and indices are taken mod 2**64
    assert uniform(7, -1) == uniform(7, 2**64 - 1) == 0.6627413876392584
    assert uniform(2**64 + 7, 3) == uniform(7, 3) and uniform(7, 2**64 + 3) == uniform(7, 3)
    assert uniform(0, 1) != uniform(1, 0)  # not symmetric in seed and index


def test_a_mission_without_a_noise_seed_gets_the_crc32_of_its_id() -> None:
    assert mission_seed("123456789") == 0xCBF43926  # the CRC-32 check value
    unseeded = Scenario(grid=STUDY_GRID, targets=((0, 1),))
    assert Environment.of_mission("123456789", unseeded).seed == 0xCBF43926
    seeded = Scenario(grid=STUDY_GRID, targets=((0, 1),), noise_seed=0)
    assert Environment.of_mission("123456789", seeded).seed == 0  # a seed of 0 is a seed, not "none"


def test_a_reading_is_the_sensor_applied_to_its_draw() -> None:
    scenario = Scenario(grid=STUDY_GRID, targets=((0, 1),), sensor=SensorModel(0.3, 0.2))
    env = Environment(scenario, seed=7)
    assert env.seed == 7 and type(Environment(scenario, seed=np.int64(7)).seed) is int  # type: ignore[arg-type]
    assert env.sensor == SensorModel(0.3, 0.2)
    # draw 3 of seed 7 is 0.4206: >= fn 0.2, so a target reads present; >= fp 0.3, so an empty cell reads absent
    assert env.read(0, 1, 3) and not env.read(0, 0, 3)
    # draw 5 of seed -1 is 0.2085: a target reads present (>= 0.2), an empty cell too (< 0.3)
    low = Environment(scenario, seed=-1)
    assert low.read(0, 1, 5) and low.read(0, 0, 5)
    assert env.present(0, 1, 0.2) and not env.present(0, 1, 0.19) and env.present(1, 0, 0.29)
    assert not env.present(1, 0, 0.3)


@pytest.mark.parametrize("cell, outcome", [((0, 1), "target"), ((1, 0), "empty"), ((0, 0), "empty")])
def test_the_truth_answers_outcomes_and_detonations(cell: tuple[int, int], outcome: str) -> None:
    env = Environment(Scenario(grid=STUDY_GRID, targets=((4, 8), (0, 1)), person_start=(2, 2)), seed=1)
    assert env.outcome(*cell) == outcome and env.detonates(*cell) == (outcome == "target")
    assert env.score(lambda start, targets: (start, targets)) == ((2, 2), ((0, 1), (4, 8)))
