from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission import Belief, OutsideGridError, SensorModel, SpecError, binary_entropy_bits, posterior

STUDY = SensorModel(fp_rate=0.10, fn_rate=0.01)


def test_positive_reading_on_the_study_prior_gives_0_4913() -> None:
    b = Belief.uniform((5, 9), 4, STUDY).update([2], [3], [True])
    assert b.pmf()[2, 3] == pytest.approx(0.4913, abs=5e-5)
    p = 4 / 45
    assert b.pmf()[2, 3] == pytest.approx(p * 0.99 / (p * 0.99 + (1 - p) * 0.10), rel=1e-12)
    assert b.pmf()[0, 0] == pytest.approx(p, rel=1e-12)


def test_negative_reading_closed_form() -> None:
    p = 0.3
    b = Belief.from_prior(np.full((1, 1), p), STUDY).update([0], [0], [False])
    assert b.pmf()[0, 0] == pytest.approx(p * 0.01 / (p * 0.01 + (1 - p) * 0.9), rel=1e-12)
    assert float(posterior(p, False, STUDY)) == pytest.approx(b.pmf()[0, 0], rel=1e-12)


def test_a_hundred_thousand_readings_stay_finite_and_exact() -> None:
    b = Belief.uniform((5, 9), 4, STUDY)
    up = b.update(np.zeros(100_000, int), np.zeros(100_000, int), np.ones(100_000, bool))
    down = b.update(np.zeros(100_000, int), np.ones(100_000, int), np.zeros(100_000, bool))
    assert up.pmf()[0, 0] == 1.0 and down.pmf()[0, 1] == 0.0
    assert np.isfinite(up.logodds()[0, 0]) and np.isfinite(down.logodds()[0, 1])
    assert int(up.n_present[0, 0]) == 100_000
    # equal numbers of present and absent readings cancel exactly as the likelihood ratios do
    mixed = b.update([1] * 2000, [1] * 2000, [True, False] * 1000)
    expected = np.log(4 / 41) + 1000 * (np.log(0.99 / 0.1) + np.log(0.01 / 0.9))
    assert mixed.logodds()[1, 1] == pytest.approx(expected, rel=1e-12)


def test_resolving_a_cell_sets_it_to_zero_and_lowers_expected_targets() -> None:
    b = Belief.uniform((5, 9), 4, STUDY).update([1], [1], [True])
    before = b.expected_targets()
    r = b.resolve(1, 1)
    assert r.pmf()[1, 1] == 0.0
    assert r.expected_targets() == pytest.approx(before - b.pmf()[1, 1])
    assert r.update([1], [1], [True]).pmf()[1, 1] == 0.0  # readings never revive a resolved cell


def test_entropy_in_bits() -> None:
    assert float(binary_entropy_bits(0.5)) == 1.0
    assert float(binary_entropy_bits(0.0)) == 0.0 and float(binary_entropy_bits(1.0)) == 0.0
    b = Belief.from_prior(np.full((2, 2), 0.5), STUDY)
    assert b.entropy_bits() == pytest.approx(4.0)


def test_invalid_inputs_raise_clear_errors() -> None:
    with pytest.raises(SpecError, match="fp_rate"):
        SensorModel(fp_rate=0.5)
    with pytest.raises(SpecError, match="fn_rate"):
        SensorModel(fn_rate=-0.1)
    with pytest.raises(SpecError, match="fn_rate"):
        SensorModel(fn_rate=float("nan"))
    with pytest.raises(SpecError, match="expected_targets"):
        Belief.uniform((5, 9), 0, STUDY)
    with pytest.raises(SpecError, match="prior"):
        Belief.from_prior(np.array([[0.2, 1.0]]), STUDY)
    with pytest.raises(OutsideGridError):
        Belief.uniform((5, 9), 4, STUDY).update([5], [0], [True])


def test_perfect_sensor_is_allowed_and_decisive() -> None:
    perfect = SensorModel(0.0, 0.0)
    b = Belief.uniform((3, 3), 1, perfect).update([0, 1], [0, 1], [True, False])
    assert b.pmf()[0, 0] == 1.0 and b.pmf()[1, 1] < 1e-300


readings = st.lists(st.tuples(st.integers(0, 3), st.integers(0, 4), st.booleans()), max_size=60)
rates = st.tuples(st.floats(0.0, 0.49), st.floats(0.0, 0.49))


@settings(max_examples=80, deadline=None)
@given(readings=readings, rates=rates, prior=st.floats(0.001, 0.999))
def test_probabilities_stay_in_the_unit_interval(readings: list[tuple[int, int, bool]],
                                                   rates: tuple[float, float], prior: float) -> None:
    b = Belief.from_prior(np.full((4, 5), prior), SensorModel(*rates))
    for r, c, hit in readings:
        b = b.update([r], [c], [hit])
    p = b.pmf()
    assert np.all((p >= 0) & (p <= 1)) and not np.isnan(p).any()


@settings(max_examples=80, deadline=None)
@given(readings=readings, seed=st.integers(0, 2**32 - 1))
def test_the_order_of_readings_does_not_matter(readings: list[tuple[int, int, bool]], seed: int) -> None:
    b = Belief.uniform((4, 5), 2, STUDY)
    shuffled = list(readings)
    np.random.default_rng(seed).shuffle(shuffled)  # type: ignore[arg-type]
    one, other = b, b
    for r, c, hit in readings:
        one = one.update([r], [c], [hit])
    for r, c, hit in shuffled:
        other = other.update([r], [c], [hit])
    assert one.same_as(other)
    assert np.array_equal(one.pmf(), other.pmf())
    if readings:
        rr, cc, hh = zip(*readings)
        assert b.update(rr, cc, hh).same_as(one)  # one vectorized batch == one by one


@settings(max_examples=60, deadline=None)
@given(prior=st.floats(0.001, 0.999), hits=st.lists(st.booleans(), min_size=1, max_size=12))
def test_sequential_closed_form_agrees_with_log_odds(prior: float, hits: list[bool]) -> None:
    p = prior
    for h in hits:
        p = float(posterior(p, h, STUDY))
    b = Belief.from_prior(np.full((1, 1), prior), STUDY).update([0] * len(hits), [0] * len(hits), hits)
    assert b.pmf()[0, 0] == pytest.approx(p, rel=1e-9, abs=1e-12)


def test_entropy_is_float64_and_zero_just_outside_the_unit_interval() -> None:
    h = binary_entropy_bits(np.array([-1e-12, 0.5, 1 + 1e-12, 1.5], dtype=np.float32))
    assert h.dtype == np.float64 and list(h) == [0.0, 1.0, 0.0, 0.0]  # float noise past 0 or 1 is no uncertainty
    assert binary_entropy_bits([0, 1]).dtype == np.float64
    p = float(np.float32(0.1))  # computed in float64 even from float32 input
    exact = -(p * math.log2(p) + (1 - p) * math.log2(1 - p))
    assert float(binary_entropy_bits(np.float32(0.1))) == pytest.approx(exact, abs=1e-15)


def test_only_a_perfect_sensor_contradicts_itself_and_only_on_an_open_cell() -> None:
    perfect = Belief.uniform((2, 3), 1, SensorModel(0.0, 0.0))
    seen = perfect.update([0, 1], [0, 1], [True, False])  # (0, 0) read present, (1, 1) read absent
    assert seen.contradicts(0, 0, False) and not seen.contradicts(0, 0, True)
    assert seen.contradicts(1, 1, True) and not seen.contradicts(1, 1, False)
    assert not seen.contradicts(0, 2, True) and not seen.contradicts(0, 2, False)  # never read
    assert not seen.resolve(0, 0).contradicts(0, 0, False)  # acted on: no reading matters any more
    for row, col in ((2, 0), (0, 3), (-1, 0), (0, -1), (0.0, 0)):
        assert not seen.contradicts(row, col, False)  # type: ignore[arg-type]  # not a cell: not for this check
    for sensor in (SensorModel(0.01, 0.0), SensorModel(0.0, 0.01)):  # a noisy sensor never proves anything
        noisy = Belief.uniform((2, 3), 1, sensor).update([0, 1], [0, 1], [True, False])
        assert not noisy.contradicts(0, 0, False) and not noisy.contradicts(1, 1, True)
