"""The layouts the ``hindsight`` planner draws, exactly: with the random numbers laid out on an even grid
(a stand-in generator), the share of draws that give each set is its brute-force probability to within the
grid's step; the count's distribution handed to the multinomial is the Poisson-binomial one; the certain and
impossible cells, the refusals word for word and where the two ways of computing the polynomials meet."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planner import sampling
from planner.errors import PlanningError
from planner.sampling import MAX_SAMPLED_COUNT, RECURSION_CELLS, sample_any_count, sample_exact, suffix_esp


class Grid:
    """A stand-in for ``np.random.Generator``: ``random`` hands out the next prepared array, ``multinomial``
    records its probabilities and splits the samples as told."""

    def __init__(self, uniforms: list[np.ndarray], counts: list[int] | None = None) -> None:
        self.uniforms = list(uniforms)
        self.counts = counts
        self.pvals: np.ndarray | None = None

    def random(self, n: int) -> np.ndarray:
        out = self.uniforms.pop(0)
        assert out.shape == (n,)
        return out

    def multinomial(self, n: int, pvals: np.ndarray) -> np.ndarray:
        self.pvals = np.asarray(pvals, dtype=np.float64)
        assert self.counts is not None and sum(self.counts) == n
        return np.array(self.counts)


def _even(n: int) -> np.ndarray:
    """``n`` points spread evenly over [0, 1): the midpoints of n equal steps."""
    return (np.arange(n) + 0.5) / n


def _brute(p: list[float], k: int) -> dict[tuple[int, ...], float]:
    """P(S) for every set of k cells, S drawn from independent cells given exactly k of them hold a target."""
    weight = {
        s: math.prod(p[i] if i in s else 1 - p[i] for i in range(len(p)))
        for s in itertools.combinations(range(len(p)), k)
    }
    total = sum(weight.values())
    return {s: v / total for s, v in weight.items()}


def _shares(rows: np.ndarray) -> dict[tuple[int, ...], float]:
    out: dict[tuple[int, ...], float] = {}
    for row in map(tuple, rows.tolist()):
        out[row] = out.get(row, 0.0) + 1.0 / rows.shape[0]
    return out


@pytest.mark.parametrize(
    "p", [[0.2, 0.5, 0.7, 0.1], [0.9, 0.05, 0.3, 0.6, 0.4], [0.5, 0.5, 0.5], [0.01, 0.98, 0.3, 0.3, 0.3, 0.7]]
)
def test_one_target_lands_on_each_cell_with_its_exact_probability(p: list[float]) -> None:
    n = 20_000
    got = sample_exact(np.array(p), 1, n, Grid([_even(n)]))  # type: ignore[arg-type]
    shares = _shares(got)
    for s, prob in _brute(p, 1).items():
        assert abs(shares.get(s, 0.0) - prob) <= 2.0 / n, (s, prob)
    # the inverse CDF, read from the last cell back: ascending random numbers give descending cells
    assert np.all(np.diff(got[:, 0]) <= 0)


@pytest.mark.parametrize(
    "p", [[0.2, 0.5, 0.7, 0.1], [0.9, 0.05, 0.3, 0.6, 0.4], [0.3, 0.8, 0.25, 0.6, 0.1, 0.45]]
)
@pytest.mark.parametrize("k", [2, 3])
def test_exact_k_sets_have_their_brute_force_probabilities(p: list[float], k: int) -> None:
    # every combination of k random numbers on an even grid: the share of each set differs from its probability
    # by at most the grid's step per target placed
    side = {2: 300, 3: 60}[k]
    axes = np.meshgrid(*[_even(side)] * k, indexing="ij")
    uniforms = [a.ravel() for a in axes]
    n = side**k
    got = sample_exact(np.array(p), k, n, Grid(uniforms))  # type: ignore[arg-type]
    assert got.shape == (n, k) and np.all(np.diff(got, axis=1) > 0)
    shares = _shares(got)
    assert set(shares) <= set(_brute(p, k))
    for s, prob in _brute(p, k).items():
        assert abs(shares.get(s, 0.0) - prob) <= 2.0 * k / side, (s, prob)


def test_certain_and_impossible_cells() -> None:
    n = 1000
    p = np.array([0.0, 1.0, 0.4, 1.0 - 1e-10, 0.6, 1e-12])
    got = sample_exact(p, 3, n, Grid([_even(n)]))  # type: ignore[arg-type]
    # cells 1 and 3 (within 1e-9 of 1) are in every layout; the third target is 2, 4 or the tiny 5, never 0
    assert all({1, 3} <= set(row) for row in got.tolist())
    share = _shares(np.array([[c for c in row if c not in (1, 3)] for row in got.tolist()]))
    assert share[(2,)] == pytest.approx(0.4 / 0.6 / (0.4 / 0.6 + 0.6 / 0.4 + 1e-12), abs=2 / n)
    assert set(share) <= {(2,), (4,), (5,)} and (0,) not in share
    # a cell a little further from 1 is not certain
    near = sample_exact(np.array([1.0 - 1e-8, 1.0 - 1e-8]), 1, n, Grid([_even(n)]))  # type: ignore[arg-type]
    assert np.count_nonzero(near[:, 0] == 0) == n // 2
    with pytest.raises(PlanningError, match="2 cells are certain"):
        sample_exact(np.array([1.0 - 1e-10, 1.0 - 1e-10]), 1, n, Grid([_even(n)]))  # type: ignore[arg-type]
    # exactly the certain cells: no random number needed
    only = sample_exact(np.array([0.2, 1.0, 1.0]), 2, 4, Grid([]))  # type: ignore[arg-type]
    assert only.tolist() == [[1, 2]] * 4 and only.dtype == np.int64


def test_refusals_word_for_word() -> None:
    rng = np.random.default_rng(0)
    cases = [
        (np.array([0.5, 0.2]), -1, 5, "need k >= 0 and n_samples >= 0, got -1 and 5"),
        (np.array([0.5, 0.2]), 1, -2, "need k >= 0 and n_samples >= 0, got 1 and -2"),
        (np.array([1.0, 1.0, 0.2]), 1, 5, "2 cells are certain to hold a target, more than the 1 left"),
        (np.array([0.5, 0.0, 0.2]), 3, 5, "cannot place 3 targets: only 2 cells can hold one"),
        (np.array([1.0, 0.0, 0.2]), 3, 5, "cannot place 3 targets: only 2 cells can hold one"),
    ]
    for p, k, n, words in cases:
        with pytest.raises(PlanningError) as err:
            sample_exact(p, k, n, rng)
        assert str(err.value) == words
    # the edges accepted: no samples, no targets, every open cell a target
    assert sample_exact(np.array([0.5, 0.2]), 1, 0, rng).shape == (0, 1)
    assert sample_exact(np.array([0.5, 0.2]), 0, 3, rng).shape == (3, 0)
    assert sample_exact(np.array([0.5, 0.0, 0.2]), 2, 3, rng).tolist() == [[0, 2]] * 3


def test_the_count_is_drawn_from_its_poisson_binomial_distribution() -> None:
    p = [0.2, 0.5, 0.7, 1.0, 0.0, 0.35]
    live = [0.2, 0.5, 0.7, 0.35]
    grid = Grid([_even(1), _even(2), _even(2), *[_even(1)] * 4], counts=[0, 1, 2, 0, 1])
    out = sample_any_count(np.array(p), 4, grid)  # type: ignore[arg-type]
    assert grid.pvals is not None
    expect = [
        sum(
            math.prod(q if i in s else 1 - q for i, q in enumerate(live))
            for s in itertools.combinations(range(4), m)
        )
        for m in range(5)
    ]
    np.testing.assert_allclose(grid.pvals, expect, rtol=1e-12)
    # one layout of 2 targets (the certain one and one more), two of 3, one of 5; the certain cell in each
    assert sorted(out) == [2, 3, 5]
    assert [out[c].shape for c in (2, 3, 5)] == [(1, 2), (2, 3), (1, 5)]
    assert all(3 in row for rows in out.values() for row in rows.tolist())
    assert out[5].tolist() == [[0, 1, 2, 3, 5]]
    assert all(4 not in row for rows in out.values() for row in rows.tolist())


def test_large_odds_do_not_overflow_the_counts_distribution() -> None:
    p = np.array([1 - 1e-8, 1 - 2e-8, 0.5, 1e-6])
    grid = Grid([_even(1)] * 5, counts=[0, 0, 0, 1, 0])
    sample_any_count(p, 1, grid)  # type: ignore[arg-type]
    assert grid.pvals is not None and np.all(np.isfinite(grid.pvals))
    live = [1 - 1e-8, 1 - 2e-8, 0.5, 1e-6]
    expect = [
        sum(
            math.prod(q if i in s else 1 - q for i, q in enumerate(live))
            for s in itertools.combinations(range(4), m)
        )
        for m in range(5)
    ]
    np.testing.assert_allclose(grid.pvals, expect, rtol=1e-6, atol=1e-15)


def test_without_a_count_layouts_hold_at_most_the_cap_of_targets() -> None:
    assert MAX_SAMPLED_COUNT == 24
    p = np.full(30, 0.9)
    p[:3] = 1.0
    grid = Grid([], counts=[0] * 22)
    assert sample_any_count(p, 0, grid) == {}  # type: ignore[arg-type]
    assert grid.pvals is not None and grid.pvals.shape == (22,)  # 0..21 more targets besides the 3 certain
    assert grid.pvals.sum() == pytest.approx(1.0)
    # every cell certain, or the cap taken by certain cells: the certain cells only, in every layout
    for q in (np.array([1.0, 0.0, 1.0]), np.r_[np.ones(24), 0.5]):
        out = sample_any_count(q, 3, Grid([]))  # type: ignore[arg-type]
        sure = np.flatnonzero(q >= 1.0).tolist()
        assert list(out) == [len(sure)] and out[len(sure)].tolist() == [sure] * 3
    empty = sample_any_count(np.zeros(4), 2, Grid([]))  # type: ignore[arg-type]
    assert list(empty) == [0] and empty[0].shape == (2, 0)


def test_the_recursion_serves_up_to_its_cell_limit_and_newtons_identities_beyond() -> None:
    assert RECURSION_CELLS == 2048
    rng = np.random.default_rng(9)
    for n, forced in ((RECURSION_CELLS, 10**9), (RECURSION_CELLS + 1, 0)):
        w = rng.uniform(0.001, 0.01, n)
        got = suffix_esp(w, 4)
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(sampling, "RECURSION_CELLS", forced)
            same = suffix_esp(w, 4)
            mp.setattr(sampling, "RECURSION_CELLS", 10**9 if forced == 0 else 0)
            other = suffix_esp(w, 4)
        assert np.array_equal(got, same)
        assert not np.array_equal(got, other)  # the two ways round differently
        np.testing.assert_allclose(got, other, rtol=1e-6)


def test_the_recursion_on_python_floats_gives_the_numpy_steps_table_bit_for_bit() -> None:
    assert sampling.SCALAR_RECURSION == 4096
    rng = np.random.default_rng(4)
    for n, k in ((45, 4), (45, 24), (170, 24), (1, 1), (2048, 2), (1000, 4), (0, 3), (5, 0)):
        w = rng.random(n) ** 3
        table = sampling._suffix_table(w, k)
        assert table.tolist() == suffix_esp(w, k).tolist()
        assert table.shape == (n + 1, k + 1) and table[n].tolist() == [1.0] + [0.0] * k
    w = rng.random(3000)  # beyond the recursion's cells: Newton's identities, as suffix_esp
    assert sampling._suffix_table(w, 2).tolist() == suffix_esp(w, 2).tolist()


def test_newtons_identities_against_brute_force_and_kept_monotone() -> None:
    w = np.array([0.9, 0.1, 0.5, 0.3, 0.7, 0.2])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sampling, "RECURSION_CELLS", 0)
        table = suffix_esp(w, 3)
        assert table.shape == (7, 4)
        for i in range(7):
            for j in range(4):
                expect = sum(math.prod(c) for c in itertools.combinations(w[i:].tolist(), j))
                assert table[i, j] == pytest.approx(expect, rel=1e-12, abs=1e-15)
        # cancellation can make a shorter suffix's polynomial come out above a longer one's: never kept
        big = np.r_[np.full(4000, 1e-3), [50.0, 40.0]]
        newton = suffix_esp(big, 3)
        assert np.all(np.diff(newton[:, 1:], axis=0) <= 0) and np.all(newton >= 0)
    assert suffix_esp(np.zeros(0), 2).tolist() == [[1.0, 0.0, 0.0]]
    assert suffix_esp(w, 0).tolist() == [[1.0]] * 7


def test_one_uncertain_cell_beside_a_certain_one_draws_its_count() -> None:
    grid = Grid([_even(2)], counts=[1, 2])
    out = sample_any_count(np.array([0.25, 1.0]), 3, grid)  # type: ignore[arg-type]
    assert grid.pvals is not None
    np.testing.assert_allclose(grid.pvals, [0.75, 0.25], rtol=1e-12)
    assert out[1].tolist() == [[1]] and out[2].tolist() == [[0, 1]] * 2


def test_vanishing_odds_give_a_count_of_probability_zero_without_a_warning() -> None:
    # e_3 of the odds (1, 1e-200, 1e-200) underflows to 0: log(0) is -inf, quietly (warnings are errors here)
    grid = Grid([_even(1)], counts=[0, 1, 0, 0])
    sample_any_count(np.array([0.5, 1e-200, 1e-200]), 1, grid)  # type: ignore[arg-type]
    assert grid.pvals is not None and grid.pvals[3] == 0.0
    assert grid.pvals[2] == pytest.approx(1e-200, rel=1e-6)  # 0.5 x 1e-200, twice
    np.testing.assert_allclose(grid.pvals[:2], [0.5, 0.5], rtol=1e-12)


def test_huge_odds_do_not_overflow_the_counts_weights() -> None:
    # 30 cells at 1 - 2e-9 (odds 5e8 each, not certain): the count is the cap, 24, almost surely
    grid = Grid([_even(1)] * 24, counts=[0] * 24 + [1])
    out = sample_any_count(np.full(30, 1.0 - 2e-9), 1, grid)  # type: ignore[arg-type]
    assert grid.pvals is not None and np.all(np.isfinite(grid.pvals)) and grid.pvals[-1] == pytest.approx(1.0)
    assert list(out) == [24]


def test_exactly_one_billionth_below_one_is_certain() -> None:
    edge = 1.0 - 1e-9
    with pytest.raises(PlanningError) as err:
        sample_exact(np.array([edge, edge]), 1, 4, Grid([]))  # type: ignore[arg-type]
    assert str(err.value) == "2 cells are certain to hold a target, more than the 1 left"
    got = sample_exact(np.array([edge, 0.5]), 2, 4, Grid([_even(4)]))  # type: ignore[arg-type]
    assert got.tolist() == [[0, 1]] * 4  # certain once, not also drawn


def test_huge_odds_are_scaled_before_the_polynomials() -> None:
    # 50 cells at odds 5e8 each, 40 targets: unscaled, e_40 would be about 1e360 (overflow)
    n = 8
    got = sample_exact(np.full(50, 1.0 - 2e-9), 40, n, Grid([_even(n)] * 40))  # type: ignore[arg-type]
    assert got.shape == (n, 40) and np.all(np.diff(got, axis=1) > 0) and got.max() < 50


def test_a_random_number_of_exactly_zero_still_places_every_target() -> None:
    got = sample_exact(np.array([0.3, 0.6, 0.2, 0.5]), 2, 1, Grid([np.zeros(1), np.zeros(1)]))  # type: ignore[arg-type]
    assert got.tolist() == [[2, 3]]  # the last cells that can still hold the targets left


def test_near_certain_cells_are_drawn_alike_where_their_odds_would_overflow() -> None:
    """60 cells at p = 1 - 1e-8 (odds 1e8, just short of certain) with 40 targets: e_40 of the raw odds is about
    1e320, beyond float64, so the odds are scaled by the largest before the polynomials; every cell is then in
    2/3 of the layouts (by symmetry), not the same 40 in all."""
    rng = np.random.default_rng(0)
    layouts = sample_exact(np.full(60, 1 - 1e-8), 40, 2000, rng)
    assert all(len(set(row)) == 40 for row in layouts.tolist())
    counts = np.bincount(layouts.ravel(), minlength=60)
    assert counts.min() > 2000 * 2 / 3 - 150 and counts.max() < 2000 * 2 / 3 + 150  # sd about 21
