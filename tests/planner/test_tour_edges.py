"""The tour table's edge: no targets left, with the heuristic forced as with the exact table."""

from __future__ import annotations

import numpy as np
import pytest

from planner.tour import TourTable


@pytest.mark.parametrize("exact", [True, False])
def test_no_targets_left_walk_nothing(exact: bool) -> None:
    table = TourTable(np.zeros((3, 0, 2), dtype=np.int64), start=(1, 1), exact=exact)
    assert table.full == 0
    assert table.walk(np.array([2, 2]), np.zeros(3, dtype=np.int64)).tolist() == [0.0, 0.0, 0.0]
