"""The belief's numbers and refusals, exactly: the closed-form posterior (both readings, both edges), how the
uniform and explicit priors are built and refused, and what an update, a resolve and a comparison do."""

from __future__ import annotations

import numpy as np
import pytest

from mission import SensorModel
from mission.belief import Belief, binary_entropy_bits, posterior
from mission.errors import OutsideGridError, SpecError

S = SensorModel(0.2, 0.1)  # P(present | empty) = 0.2, P(absent | target) = 0.1


# -- the closed form of one reading ---------------------------------------------------------------------------
def test_one_reading_by_hand() -> None:
    # present: 0.5 * 0.9 / (0.5 * 0.9 + 0.5 * 0.2) = 0.45 / 0.55; absent: 0.5 * 0.1 / (0.05 + 0.5 * 0.8) = 0.05 / 0.45
    out = posterior([0.5, 0.5, 0.25], [True, False, True], S)
    assert out.tolist() == pytest.approx([0.45 / 0.55, 0.05 / 0.45, 0.225 / (0.225 + 0.15)], abs=1e-15)
    assert out.dtype == np.float64
    assert posterior(0.5, True, S).shape == () and float(posterior(0.5, False, S)) == pytest.approx(1 / 9)


def test_a_reading_that_cannot_happen_leaves_the_probability_as_it_was() -> None:
    perfect = SensorModel(0.0, 0.0)
    # an empty-for-sure cell read present, a target-for-sure cell read absent: both likelihoods are 0
    out = posterior([0.0, 1.0, 0.0, 1.0, 0.3, 0.3], [True, False, False, True, True, False], perfect)
    assert out.tolist() == [0.0, 1.0, 0.0, 1.0, 1.0, 0.0]
    assert np.all(np.isfinite(out)) and out.dtype == np.float64
    # an integer prior is read as float64, not truncated
    assert posterior(np.array([0, 1]), [True, True], S).tolist() == [0.0, 1.0]


def test_the_entropy_of_a_fair_cell_is_one_bit_and_of_a_sure_one_zero() -> None:
    assert binary_entropy_bits([0.5, 0.0, 1.0, 0.25]).tolist() == pytest.approx(
        [1.0, 0.0, 0.0, -(0.25 * np.log2(0.25) + 0.75 * np.log2(0.75))], abs=1e-15
    )
    assert binary_entropy_bits(np.array([1, 0])).tolist() == [0.0, 0.0]


# -- construction ---------------------------------------------------------------------------------------------
def test_a_uniform_belief_spreads_the_expected_targets_over_the_open_cells() -> None:
    b = Belief.uniform((2, 3), 1.5, S)
    assert b.shape == (2, 3) and isinstance(b.shape[0], int) and np.allclose(b.pmf(), 0.25)
    walls = np.array([[True, False, False], [False, False, True]])
    w = Belief.uniform((2, 3), 1.0, S, walls=walls)
    assert np.allclose(w.pmf(), [[0.0, 0.25, 0.25], [0.25, 0.25, 0.0]], rtol=0, atol=1e-15)
    assert w.resolved.tolist() == walls.tolist() and w.expected_targets() == pytest.approx(1.0)
    assert Belief.uniform((1, 4), 3.99, S).pmf()[0, 0] == pytest.approx(3.99 / 4)
    assert Belief.uniform((1, 4), 0.01, S).pmf()[0, 0] == pytest.approx(0.01 / 4)


@pytest.mark.parametrize("expected", [0.0, 4.0, -1.0, 5.0, float("nan"), float("inf")])
def test_a_uniform_belief_needs_between_zero_and_the_open_cells_targets(expected: float) -> None:
    with pytest.raises(SpecError) as err:
        Belief.uniform((2, 2), expected, S)
    assert err.value.field == "expected_targets"
    assert (
        str(err.value)
        == f"expected_targets: must be in (0, 4) for 4 open cells of a 2x2 grid, got {expected!r}"
    )
    with pytest.raises(SpecError, match=r"must be in \(0, 3\) for 3 open cells of a 2x2 grid, got 3.0"):
        Belief.uniform((2, 2), 3.0, S, walls=np.array([[True, False], [False, False]]))


def test_an_explicit_prior_is_kept_off_the_walls_and_the_walls_start_resolved() -> None:
    prior = [[0.1, 0.0], [0.7, 1.0]]  # 0 and 1 are allowed on walls only: their value is not used
    walls = np.array([[False, True], [False, True]])
    b = Belief.from_prior(prior, S, walls=walls)
    assert np.allclose(b.pmf(), [[0.1, 0.0], [0.7, 0.0]], rtol=0, atol=1e-15)
    assert b.resolved.tolist() == walls.tolist() and np.isneginf(b.logodds()[0, 1])
    assert b.prior_logodds[0, 1] == 0.0  # the walls' prior is replaced by 0.5 (log-odds 0)
    assert (
        b.n_present.dtype == np.int64 and b.n_absent.dtype == np.int64 and b.prior_logodds.dtype == np.float64
    )
    assert not b.n_present.any() and not b.n_absent.any()
    assert Belief.from_prior(np.array([[0.5]], dtype=np.float32), S).prior_logodds.dtype == np.float64


@pytest.mark.parametrize(
    "prior, walls, message",
    [
        ([0.1, 0.2], None, "prior: must be a non-empty 2-D grid, got shape (2,)"),
        ([[[0.1]]], None, "prior: must be a non-empty 2-D grid, got shape (1, 1, 1)"),
        (np.zeros((0, 3)), None, "prior: must be a non-empty 2-D grid, got shape (0, 3)"),
        (np.zeros((3, 0)), None, "prior: must be a non-empty 2-D grid, got shape (3, 0)"),
        ([[0.1, 0.2]], [[False, False, False]], "prior: walls of shape (1, 3) do not fit the prior's (1, 2)"),
        ([[0.1, 0.0]], None, "prior: every cell must be a probability strictly between 0 and 1"),
        ([[0.1, 1.0]], None, "prior: every cell must be a probability strictly between 0 and 1"),
        ([[0.1, -0.2]], None, "prior: every cell must be a probability strictly between 0 and 1"),
        ([[0.1, 1.5]], None, "prior: every cell must be a probability strictly between 0 and 1"),
        ([[0.1, float("nan")]], None, "prior: every cell must be a probability strictly between 0 and 1"),
        ([[0.0, 0.2]], [[False, True]], "prior: every cell must be a probability strictly between 0 and 1"),
    ],
)
def test_a_prior_that_is_not_a_grid_of_probabilities_is_refused(
    prior: object, walls: object, message: str
) -> None:
    with pytest.raises(SpecError) as err:
        Belief.from_prior(prior, S, walls=None if walls is None else np.array(walls))  # type: ignore[arg-type]
    assert str(err.value) == message and err.value.field == "prior"


def test_the_arrays_are_read_only() -> None:
    b = Belief.uniform((2, 2), 1.0, S).update([0], [1], [True])
    for a in (
        b.prior_logodds,
        b.n_present,
        b.n_absent,
        b.resolved,
        b.pmf(),
        b.logodds(),
        b.resolve(1, 1).resolved,
    ):
        with pytest.raises(ValueError):
            a[0, 0] = 1


# -- updates --------------------------------------------------------------------------------------------------
def test_an_update_counts_each_reading_on_its_cell_and_nothing_else() -> None:
    b = Belief.uniform((2, 3), 1.0, S)
    u = b.update([0, 0, 1, 1, 0], [2, 2, 0, 2, 0], [True, True, False, True, False])
    assert u.n_present.tolist() == [[0, 0, 2], [0, 0, 1]]
    assert u.n_absent.tolist() == [[1, 0, 0], [1, 0, 0]]
    assert b.n_present.sum() == 0 and u.prior_logodds is b.prior_logodds and u.sensor is b.sensor
    lo = b.prior_logodds[0, 2] + 2 * S.log_lr_present
    assert u.logodds()[0, 2] == pytest.approx(lo) and u.pmf()[0, 2] == pytest.approx(1 / (1 + np.exp(-lo)))
    assert u.logodds()[0, 0] == pytest.approx(b.prior_logodds[0, 0] + S.log_lr_absent)
    assert u.logodds()[0, 1] == b.prior_logodds[0, 1]
    # one reading given as scalars; one "present" for many cells
    assert b.update(1, 1, True).n_present.tolist() == [[0, 0, 0], [0, 1, 0]]
    assert b.update([0, 1], [1, 1], False).n_absent.tolist() == [[0, 1, 0], [0, 1, 0]]
    assert b.update([], [], []).same_as(b)


def test_a_resolved_cell_ignores_readings_and_its_probability_is_zero() -> None:
    b = Belief.uniform((2, 2), 1.0, S).resolve(0, 1)
    u = b.update([0, 0], [1, 1], [True, True])
    assert (
        u.pmf()[0, 1] == 0.0
        and np.isneginf(u.logodds()[0, 1])
        and u.resolved.tolist() == [[False, True], [False, False]]
    )
    assert u.expected_targets() == pytest.approx(0.75) and isinstance(u.expected_targets(), float)
    assert Belief.uniform((2, 2), 1.0, S).resolve(1, 0).resolved.tolist() == [[False, False], [True, False]]


@pytest.mark.parametrize(
    "rows, cols", [([2], [0]), ([-1], [0]), ([0], [3]), ([0], [-1]), ([0, 1, 2], [0, 0, 0])]
)
def test_a_reading_outside_the_grid_is_refused(rows: list[int], cols: list[int]) -> None:
    b = Belief.uniform((2, 3), 1.0, S)
    with pytest.raises(OutsideGridError) as err:
        b.update(rows, cols, [True] * len(rows))
    assert str(err.value) == "reading outside the 2x3 grid"
    with pytest.raises(OutsideGridError, match="reading outside the 2x3 grid"):
        b.resolve(rows[-1], cols[-1])


def test_rows_and_cols_of_different_shapes_are_refused() -> None:
    with pytest.raises(SpecError) as err:
        Belief.uniform((2, 3), 1.0, S).update([0, 1], [0], [True, True])
    assert str(err.value) == "cols: rows and cols differ in shape: (2,) vs (1,)"


def test_the_total_entropy_and_expected_targets() -> None:
    b = Belief.from_prior([[0.5, 0.5], [0.25, 0.1]], S)
    h = 2.0 + float(binary_entropy_bits(0.25)) + float(binary_entropy_bits(0.1))
    assert b.entropy_bits() == pytest.approx(h) and isinstance(b.entropy_bits(), float)
    assert b.expected_targets() == pytest.approx(1.35)
    assert b.resolve(0, 0).entropy_bits() == pytest.approx(h - 1.0)


def test_contradiction_needs_a_perfect_sensor_an_open_cell_on_the_grid_and_an_opposite_proof() -> None:
    perfect = Belief.uniform((2, 3), 1.0, SensorModel(0.0, 0.0)).update([0, 1], [1, 2], [True, False])
    assert perfect.contradicts(0, 1, False) and not perfect.contradicts(0, 1, True)
    assert perfect.contradicts(1, 2, True) and not perfect.contradicts(1, 2, False)
    assert not perfect.contradicts(0, 0, True) and not perfect.contradicts(0, 0, False)
    for row, col in ((2, 1), (-1, 1), (0, 3), (0, -1)):
        assert not perfect.contradicts(row, col, False)
    assert not perfect.contradicts(0.0, 1, False) and not perfect.contradicts(0, 1.0, False)  # type: ignore[arg-type]
    assert not perfect.resolve(0, 1).contradicts(0, 1, False)
    for fp, fn in ((0.01, 0.0), (0.0, 0.01)):
        noisy = Belief.uniform((2, 3), 1.0, SensorModel(fp, fn)).update([0], [1], [True])
        assert not noisy.contradicts(0, 1, False)


def test_same_as_compares_every_part() -> None:
    b = Belief.uniform((2, 3), 1.0, S)
    assert b.same_as(Belief.uniform((2, 3), 1.0, S)) and b.same_as(b)
    assert not b.same_as(Belief.uniform((3, 2), 1.0, S))
    assert not b.same_as(Belief.uniform((2, 3), 1.0, SensorModel(0.2, 0.2)))
    assert not b.same_as(Belief.uniform((2, 3), 1.5, S))
    assert not b.same_as(b.update([0], [0], [True])) and not b.same_as(b.update([0], [0], [False]))
    assert not b.same_as(b.resolve(1, 1))


def test_walls_and_readings_given_as_zeros_and_ones_mean_the_same_as_booleans() -> None:
    walls = [[1, 0, 0], [0, 0, 1]]
    b = Belief.uniform((2, 3), 1.0, S, walls=walls)  # type: ignore[arg-type]
    assert b.resolved.tolist() == [[True, False, False], [False, False, True]]
    assert b.pmf()[0, 1] == pytest.approx(0.25)
    u = Belief.uniform((2, 3), 1.0, S).update([0, 0, 1], [1, 1, 2], [1, 0, 1])
    assert u.n_present.tolist() == [[0, 1, 0], [0, 0, 1]] and u.n_absent.tolist() == [[0, 1, 0], [0, 0, 0]]


def test_the_resolved_mask_is_boolean_whatever_the_walls_were_given_as() -> None:
    for walls in (None, [[0, 1]], np.array([[False, True]])):
        b = Belief.from_prior([[0.5, 0.5]], S, walls=walls)  # type: ignore[arg-type]
        assert b.resolved.dtype == np.bool_
        open_cells = ~b.resolved  # what the planners use as the open mask
        assert open_cells.tolist() == ([[True, True]] if walls is None else [[True, False]])
