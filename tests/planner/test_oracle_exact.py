"""The oracle against brute force over every visiting order, with Manhattan and with walking distances around
walls, and its limits word for word."""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
import pytest

from planner.errors import PlanningError
from planner.oracle import MAX_TARGETS, oracle_moves


def walking(walls: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> int:
    """Breadth-first steps from a to b through open cells."""
    rows, cols = walls.shape
    seen = {a: 0}
    queue = deque([a])
    while queue:
        r, c = queue.popleft()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < rows and 0 <= nc < cols and not walls[nr, nc] and (nr, nc) not in seen:
                seen[(nr, nc)] = seen[(r, c)] + 1
                queue.append((nr, nc))
    return seen[b]


def brute(start: tuple[int, int], targets: list[tuple[int, int]], walls: np.ndarray | None) -> int:
    cells = list(dict.fromkeys(targets))
    def d(a: tuple[int, int], b: tuple[int, int]) -> int:
        return abs(a[0] - b[0]) + abs(a[1] - b[1]) if walls is None else walking(walls, a, b)
    best = min(sum(d(x, y) for x, y in zip((start, *order), order, strict=False)) for order in itertools.permutations(cells))
    return best + len(cells)


@pytest.mark.parametrize("seed", range(12))
def test_the_oracle_is_the_shortest_tour_over_every_order_plus_one_act_a_target(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = 5, 6
    walls = rng.uniform(size=(rows, cols)) < 0.2
    walls[0, 0] = False
    from scipy import ndimage  # keep only the cells connected to the start open
    labels, _ = ndimage.label(~walls)
    walls = labels != labels[0, 0]
    open_cells = [(int(r), int(c)) for r, c in zip(*np.nonzero(~walls), strict=True)]
    k = int(rng.integers(1, 6))
    picks = rng.choice(len(open_cells), size=k, replace=False)
    targets = [open_cells[int(i)] for i in picks]
    start = open_cells[int(rng.integers(len(open_cells)))]
    assert oracle_moves(start, targets, walls=walls) == brute(start, targets, walls)
    assert oracle_moves(start, targets) == brute(start, targets, None)
    assert oracle_moves(start, targets + targets[:1]) == brute(start, targets, None)  # a target named twice


def test_walls_make_the_tour_longer_than_the_straight_line() -> None:
    walls = np.zeros((3, 3), bool)
    walls[0:2, 1] = True  # a wall down the middle, open at the bottom
    assert oracle_moves((0, 0), [(0, 2)]) == 2 + 1
    assert oracle_moves((0, 0), [(0, 2)], walls=walls) == 6 + 1
    assert oracle_moves((0, 0), [(0, 2), (2, 1)], walls=walls) == 3 + 3 + 2  # via (2, 1) on the way
    assert oracle_moves((0, 0), [], walls=walls) == 0
    assert oracle_moves((1, 2), [(1, 2)], walls=walls) == 1  # standing on it: one act


def test_a_target_behind_walls_or_too_many_targets_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    walls = np.zeros((3, 3), bool)
    walls[:, 1] = True
    with pytest.raises(PlanningError, match="cannot be reached"):
        oracle_moves((0, 0), [(0, 2)], walls=walls)
    many = [(0, c) for c in range(MAX_TARGETS + 1)]
    with pytest.raises(PlanningError, match=r"^the exact oracle handles at most 16 targets, got 17$"):
        oracle_moves((1, 0), many)
    monkeypatch.setattr("planner.oracle.MAX_TARGETS", 3)  # the limit itself, on a size quick to solve
    assert oracle_moves((1, 0), many[:3] + [many[0]]) == 1 + 2 + 3  # 3 distinct targets: still solved
    with pytest.raises(PlanningError, match=r"^the exact oracle handles at most 3 targets, got 4$"):
        oracle_moves((1, 0), many[:4])
