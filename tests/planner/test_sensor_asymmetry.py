"""The drones read where a reading is worth most for *this* sensor: an asymmetric one (false positives 0.3, false
negatives 0.01) learns more from a cell at p = 0.7 than at p = 0.3, and a sensor with the rates the other way round
learns more at 0.3. A planner handed the two rates the wrong way round flies to the wrong side."""

from __future__ import annotations

import numpy as np
import pytest

from mission import MissionConfig, MissionCreated, initial_state
from mission.grid import GridSpec
from mission.sensor import SensorModel
from planner import PlannerConfig, plan_arrays, plan_step
from planner.robot import information_gain

ROWS, COLS = 3, 7
DRONE = (1, 3)
# West of the drone p = 0.7, east p = 0.3; the drone's own column is nearly empty (worth little either way).
PRIOR = np.where(np.arange(COLS)[None, :] < 3, 0.7, 0.3) * np.ones((ROWS, 1))
PRIOR[:, 3] = 0.02
WEST, EAST = PRIOR[0, 0], PRIOR[0, 6]


def test_the_information_gain_of_an_asymmetric_sensor_ranks_the_two_sides_the_opposite_ways() -> None:
    """The premise of the tests below, from the formula: IG(p; fp, fn) = IG(1 - p; fn, fp)."""
    west, east = information_gain(np.array([WEST, EAST]), 0.3, 0.01)
    assert west > east
    swapped_west, swapped_east = information_gain(np.array([WEST, EAST]), 0.01, 0.3)
    assert swapped_west < swapped_east
    assert swapped_west == pytest.approx(east) and swapped_east == pytest.approx(west)


def _side(leg: tuple[tuple[int, int], ...]) -> str:
    cols = {c for _, c in leg}
    assert len(leg) == 3 and 3 not in cols, leg
    return "west" if max(cols) < 3 else "east" if min(cols) > 3 else "both"


@pytest.mark.parametrize(("fp", "fn", "side"), [(0.3, 0.01, "west"), (0.01, 0.3, "east")])
def test_plan_arrays_flies_to_the_side_the_information_gain_prefers(fp: float, fn: float, side: str) -> None:
    plan = plan_arrays(PRIOR, np.zeros((ROWS, COLS), dtype=bool), person=None, drones={1: DRONE}, goals_left=3.0,
                       fp_rate=fp, fn_rate=fn, memory=None, config=PlannerConfig())
    assert _side(plan.robot_legs[1]) == side


@pytest.mark.parametrize(("fp", "fn", "side"), [(0.3, 0.01, "west"), (0.01, 0.3, "east")])
def test_plan_step_hands_the_missions_sensor_to_the_planner_the_right_way_round(fp: float, fn: float,
                                                                                side: str) -> None:
    grid = GridSpec(rows=ROWS, cols=COLS, cell_size_m=4.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
    config = MissionConfig(mission_id="asym", grid=grid, sensor=SensorModel(fp, fn), targets_known=False,
                           prior=tuple(tuple(float(p) for p in row) for row in PRIOR), drone_starts=(DRONE,),
                           person_start=(0, 3))
    plan = plan_step(initial_state(MissionCreated(t_s=0.0, config=config)), None, PlannerConfig())
    assert _side(plan.robot_legs[1]) == side
