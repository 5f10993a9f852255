"""The drone's leg search: the vectorized ``best_leg`` chooses what a plain loop over the move sequences does."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.mdp import MOVE_DELTAS
from planner.robot import best_leg


def _loop_best(value: np.ndarray, tail: np.ndarray, start: tuple[int, int], steps: int,
               gamma: float) -> tuple[tuple[int, int], ...] | None:
    rows, cols = value.shape
    best: tuple[float, tuple[tuple[int, int], ...]] | None = None
    for seq in itertools.product(range(4), repeat=steps):
        r, c = start
        seen: set[tuple[int, int]] = set()
        cells: list[tuple[int, int]] = []
        score, g = 0.0, 1.0
        ok = True
        for a in seq:
            r, c = r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]
            if not (0 <= r < rows and 0 <= c < cols):
                ok = False
                break
            if (r, c) not in seen:
                score += g * float(value[r, c])
                seen.add((r, c))
            g *= gamma
            cells.append((r, c))
        if ok:
            score += g * float(tail[r, c])
            if best is None or score > best[0] + 1e-12:
                best = (score, tuple(cells))
    return None if best is None else best[1]


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 6), st.integers(1, 6), st.integers(1, 4), st.sampled_from([0.5, 0.8, 0.95]),
       st.integers(0, 2**31 - 1), st.booleans())
def test_vectorized_leg_equals_the_loop(rows: int, cols: int, steps: int, gamma: float, seed: int,
                                        coarse: bool) -> None:
    rng = np.random.default_rng(seed)
    value = rng.random((rows, cols))
    tail = rng.random((rows, cols)).astype(np.float32)
    if coarse:  # many exact ties: the first sequence in product order must still win
        value, tail = np.round(value, 1), np.round(tail, 1)
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    want = _loop_best(value, tail, start, steps, gamma)
    got = best_leg(value, tail, start, steps, gamma)
    assert got == (() if want is None else want)
