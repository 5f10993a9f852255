"""Target layouts drawn from the belief (the ``hindsight`` person planner's samples).

With a known number ``K`` of targets left, a layout is a set ``S`` of exactly ``K`` cells with
``P(S) proportional to prod_{i in S} w_i``, ``w_i = p_i / (1 - p_i)`` the odds of the belief's independent cells
(the same count-conditioned posterior :mod:`planner.count` takes marginals of). The sets are drawn exactly with
the suffix elementary symmetric polynomials ``E[i, j] = e_j(w_i, ..., w_{n-1})``: from position ``i`` with ``j``
targets still to place, the first target is at ``l >= i`` with probability ``w_l E[l + 1, j - 1] / E[i, j]``,
so ``P(first >= l) = E[l, j] / E[i, j]``: one inverse-CDF lookup per target, vectorized over the samples.

Without a known count, the count is drawn too (its distribution is proportional to ``e_k`` of the odds).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planner.errors import PlanningError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
#: Up to this many cells the suffix polynomials come from the exact recursion; beyond, from Newton's identities
#: on suffix power sums (vectorized over the cells).
RECURSION_CELLS = 2048
#: Up to this many cells x targets the recursion runs on Python floats (numpy's per-step overhead dominates).
SCALAR_RECURSION = 4096


def _split(p: FloatArray) -> tuple[IntArray, IntArray, FloatArray, float]:
    """``(sure, live, w, scale)``: cells at 1, cells strictly between 0 and 1 and their odds divided by
    ``scale`` (the largest odds, so the polynomials stay in range)."""
    sure = np.flatnonzero(p >= 1.0 - 1e-9)
    live = np.flatnonzero((p > 0) & (p < 1.0 - 1e-9))
    q = p[live]
    w = q / (1.0 - q)
    top = float(w.max()) if w.size else 1.0
    return sure, live, w / top, top


def suffix_esp(w: FloatArray, k: int) -> FloatArray:
    """``E`` ``(n + 1, k + 1)``: ``E[i, j] = e_j(w[i:])`` (``E[n] = (1, 0, ..., 0)``)."""
    n = int(w.shape[0])
    out = np.zeros((n + 1, k + 1), dtype=np.float64)
    out[:, 0] = 1.0
    if k == 0 or n == 0:
        return out
    if n <= RECURSION_CELLS:
        for i in range(n - 1, -1, -1):
            out[i, 1:] = out[i + 1, 1:] + w[i] * out[i + 1, :-1]
        return out
    # suffix power sums, then e_j = (1/j) sum_t (-1)^(t-1) e_{j-t} P_t per suffix
    power = np.zeros((n + 1, k + 1), dtype=np.float64)
    for t in range(1, k + 1):
        power[:n, t] = np.cumsum((w ** t)[::-1])[::-1]
    for j in range(1, k + 1):
        acc = np.zeros(n + 1, dtype=np.float64)
        for t in range(1, j + 1):
            acc += (-1.0) ** (t - 1) * out[:, j - t] * power[:, t]
        out[:, j] = np.maximum(acc / j, 0.0)
    # the polynomials of a suffix never grow as it shrinks: keep the table monotone (rounding)
    out[:, 1:] = np.minimum.accumulate(out[:, 1:], axis=0)
    return out


def _suffix_table(w: FloatArray, k: int) -> FloatArray:
    """:func:`suffix_esp`, on Python floats while the table is small (:data:`SCALAR_RECURSION`)."""
    if 0 < w.shape[0] <= RECURSION_CELLS and w.shape[0] * k <= SCALAR_RECURSION:
        return _suffix_esp_scalar(w, k)
    return suffix_esp(w, k)


def _suffix_esp_scalar(w: FloatArray, k: int) -> FloatArray:
    """:func:`suffix_esp`'s recursion on Python floats (the same products and sums in the same order: the same
    table), quicker than a numpy step per cell while the table is small."""
    row = [1.0] + [0.0] * k
    rows = [row]
    for wi in reversed(w.tolist()):
        row = [1.0] + [row[j] + wi * row[j - 1] for j in range(1, k + 1)]
        rows.append(row)
    return np.array(rows[::-1], dtype=np.float64)


def _draw(table: FloatArray, need: int, n_samples: int, rng: np.random.Generator) -> IntArray:
    """``(n_samples, need)`` positions into the live cells, from the suffix table (columns ``0..>= need``)."""
    n = int(table.shape[0]) - 1
    pos = np.zeros(n_samples, dtype=np.int64)
    picks = np.zeros((n_samples, need), dtype=np.int64)
    for slot in range(need):
        j = need - slot
        col = table[:, j]  # non-increasing in the position
        threshold = rng.random(n_samples) * col[pos]
        # the first target is the largest l >= pos with E[l, j] >= threshold (E[l, j] > 0 only while n - l >= j):
        # the first index of the reversed, non-decreasing column that reaches the threshold
        idx = np.searchsorted(col[::-1], threshold, side="left")
        first = np.clip(n - idx, pos, n - j)
        picks[:, slot] = first
        pos = first + 1
    return picks


def _with_sure(sure: IntArray, live: IntArray, picks: IntArray) -> IntArray:
    out = np.concatenate([np.broadcast_to(sure, (picks.shape[0], sure.size)), live[picks]], axis=1)
    return np.sort(out, axis=1).astype(np.int64)


def sample_exact(pmf: npt.ArrayLike, k: int, n_samples: int, rng: np.random.Generator) -> IntArray:
    """``(n_samples, k)`` flat cell indices (ascending per row) of ``k``-target layouts from ``pmf``.

    Cells at 0 never hold a target; cells at 1 always do. Raises :class:`PlanningError` when fewer than ``k``
    cells can hold a target, or more than ``k`` are certain.
    """
    p = np.asarray(pmf, dtype=np.float64).ravel()
    if k < 0 or n_samples < 0:
        raise PlanningError(f"need k >= 0 and n_samples >= 0, got {k} and {n_samples}")
    sure, live, w, _ = _split(p)
    need = k - int(sure.size)
    if need < 0:
        raise PlanningError(f"{sure.size} cells are certain to hold a target, more than the {k} left")
    if live.size < need:
        raise PlanningError(f"cannot place {k} targets: only {live.size + sure.size} cells can hold one")
    return _with_sure(sure, live, _draw(_suffix_table(w, need), need, n_samples, rng))


#: Without a known count, layouts hold at most this many targets (the count's tail beyond is dropped).
MAX_SAMPLED_COUNT = 24


def sample_any_count(pmf: npt.ArrayLike, n_samples: int, rng: np.random.Generator) -> dict[int, IntArray]:
    """Layouts of the belief's independent cells, the count sampled too: ``{count: (samples, count) cells}``.

    ``P(S) = prod_{i in S} p_i prod_{i not in S} (1 - p_i)``, so ``P(|S| = k)`` is proportional to
    ``e_k(odds)``, and given its count a layout is drawn as in :func:`sample_exact`. Counts above
    :data:`MAX_SAMPLED_COUNT` are not drawn (their share is renormalised away).
    """
    p = np.asarray(pmf, dtype=np.float64).ravel()
    sure, live, w, scale = _split(p)
    kmax = min(int(live.size), MAX_SAMPLED_COUNT - int(sure.size))
    if kmax <= 0:
        return {int(sure.size): _with_sure(sure, live, np.zeros((n_samples, 0), dtype=np.int64))}
    table = _suffix_table(w, kmax)
    with np.errstate(divide="ignore"):
        logp = np.log(table[0]) + np.arange(kmax + 1) * np.log(scale)
    weights = np.exp(logp - logp.max())
    counts = rng.multinomial(n_samples, weights / weights.sum())
    out: dict[int, IntArray] = {}
    for need, m in enumerate(counts):
        if m:
            out[int(sure.size) + need] = _with_sure(sure, live, _draw(table, need, int(m), rng))
    return out


__all__ = ["MAX_SAMPLED_COUNT", "sample_any_count", "sample_exact", "suffix_esp"]
