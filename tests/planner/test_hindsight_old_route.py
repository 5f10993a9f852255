"""An old route handed to the hindsight planner that does not fit the grid is dropped, never looked up."""

from __future__ import annotations

import numpy as np
import pytest

from planner.config import PlannerConfig
from planner.hindsight import choose
from planner.human import Route


@pytest.mark.parametrize("act_cell", [(0, 9), (-1, 2)], ids=["past-the-edge", "negative-wraps-in-numpy"])
def test_an_old_route_acting_off_the_grid_is_dropped_for_a_new_one(act_cell: tuple[int, int]) -> None:
    pmf = np.full((3, 4), 0.2)
    pmf[2, 3] = 0.9
    old = Route(start=(0, 0), actions=("E", "act"), path=((0, 0), act_cell))
    config = PlannerConfig(variant="hindsight")
    fresh = choose(pmf, np.zeros((3, 4), bool), (0, 0), count=1, old=None, config=config,
                   rng=np.random.default_rng(4))
    got = choose(pmf, np.zeros((3, 4), bool), (0, 0), count=1, old=old, config=config, rng=np.random.default_rng(4))
    assert not got.kept and got.route == fresh.route
    assert all(0 <= r < 3 and 0 <= c < 4 for r, c in got.route.path)
