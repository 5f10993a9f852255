"""The layouts the ``hindsight`` planner samples: exact-k sets with P(S) proportional to the product of the
odds, checked against brute-force enumeration on small grids."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import sampling
from planner.count import condition_on_count
from planner.errors import PlanningError
from planner.sampling import sample_any_count, sample_exact, suffix_esp

probs = st.lists(st.floats(0.02, 0.95), min_size=3, max_size=7)


def _brute_sets(p: list[float], k: int) -> dict[tuple[int, ...], float]:
    w = [x / (1 - x) for x in p]
    weights = {s: math.prod(w[i] for i in s) for s in itertools.combinations(range(len(p)), k)}
    total = sum(weights.values())
    return {s: v / total for s, v in weights.items()}


@settings(max_examples=30, deadline=None)
@given(w=st.lists(st.floats(0.0, 3.0), min_size=0, max_size=9), k=st.integers(0, 5))
def test_suffix_polynomials_equal_brute_force(w: list[float], k: int) -> None:
    table = suffix_esp(np.array(w, dtype=np.float64), k)
    for i in range(len(w) + 1):
        for j in range(k + 1):
            expect = sum(math.prod(c) for c in itertools.combinations(w[i:], j))
            assert table[i, j] == pytest.approx(expect, rel=1e-9, abs=1e-12)


def test_newton_path_equals_the_recursion(monkeypatch: pytest.MonkeyPatch) -> None:
    w = np.random.default_rng(3).random(300)
    exact = suffix_esp(w, 6)
    monkeypatch.setattr(sampling, "RECURSION_CELLS", 0)
    newton = suffix_esp(w, 6)
    np.testing.assert_allclose(newton, exact, rtol=1e-6, atol=1e-9)


@settings(max_examples=12, deadline=None)
@given(p=probs, k=st.integers(1, 3), seed=st.integers(0, 2**31))
def test_exact_k_sets_have_the_brute_force_probabilities(p: list[float], k: int, seed: int) -> None:
    if k >= len(p):
        k = len(p) - 1
    n = 20000
    got = sample_exact(np.array(p), k, n, np.random.default_rng(seed))
    assert got.shape == (n, k)
    assert np.all(np.diff(got, axis=1) > 0)  # distinct cells, ascending
    counts: dict[tuple[int, ...], int] = {}
    for row in map(tuple, got.tolist()):
        counts[row] = counts.get(row, 0) + 1
    for s, prob in _brute_sets(p, k).items():
        sd = math.sqrt(prob * (1 - prob) / n)
        assert abs(counts.get(s, 0) / n - prob) < 5 * sd + 1e-3, (s, prob)


def test_marginals_of_the_sets_are_the_count_conditioned_pmf() -> None:
    rng = np.random.default_rng(7)
    pmf = rng.uniform(0.01, 0.6, size=(5, 9))
    pmf[2, 3] = 0.0  # resolved: never holds a target
    got = sample_exact(pmf, 4, 40000, rng)
    freq = np.bincount(got.ravel(), minlength=45).reshape(5, 9) / 40000
    np.testing.assert_allclose(freq, condition_on_count(pmf, 4), atol=0.012)
    assert freq[2, 3] == 0.0


def test_certain_cells_are_always_in_and_errors_are_clear() -> None:
    p = np.array([1.0, 0.3, 0.0, 0.5])
    got = sample_exact(p, 2, 100, np.random.default_rng(0))
    assert np.all(got[:, 0] == 0) and set(got[:, 1].tolist()) <= {1, 3}
    with pytest.raises(PlanningError, match="cannot place 3 targets"):
        sample_exact(np.array([0.5, 0.0, 0.2]), 3, 5, np.random.default_rng(0))
    with pytest.raises(PlanningError, match="more than the 1 left"):
        sample_exact(np.array([1.0, 1.0, 0.2]), 1, 5, np.random.default_rng(0))


def test_same_seed_same_layouts() -> None:
    p = np.linspace(0.05, 0.5, 45)
    a = sample_exact(p, 4, 64, np.random.default_rng([1, 2, 3]))
    b = sample_exact(p, 4, 64, np.random.default_rng([1, 2, 3]))
    c = sample_exact(p, 4, 64, np.random.default_rng([1, 2, 4]))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@settings(max_examples=8, deadline=None)
@given(p=probs, seed=st.integers(0, 2**31))
def test_unknown_count_layouts_are_independent_cells(p: list[float], seed: int) -> None:
    n = 20000
    by_count = sample_any_count(np.array(p), n, np.random.default_rng(seed))
    assert sum(v.shape[0] for v in by_count.values()) == n
    # the count: Poisson-binomial, by brute force
    for k in range(len(p) + 1):
        expect = sum(math.prod(p[i] if i in s else 1 - p[i] for i in range(len(p)))
                     for s in itertools.combinations(range(len(p)), k))
        got = by_count.get(k, np.zeros((0, k))).shape[0] / n
        assert abs(got - expect) < 5 * math.sqrt(expect * (1 - expect) / n) + 1e-3
    # each cell's frequency is its probability
    freq = np.zeros(len(p))
    for cells in by_count.values():
        freq += np.bincount(cells.ravel(), minlength=len(p))
    np.testing.assert_allclose(freq / n, p, atol=0.02)
