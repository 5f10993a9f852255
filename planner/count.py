"""Holding the PMF to a known number of targets (PLANNER-NOTES 6).

The belief keeps every cell independent, so its total drifts from the number of targets left. When that number
``K`` is known (the study's rule), the exact marginals given "exactly K targets" are, with odds
``w_i = p_i / (1 - p_i)`` and ``e_k`` the elementary symmetric polynomials of the odds,

    P(i | exactly K) = w_i * e_{K-1}(w without i) / e_K(w),

computed for every cell at once: ``e_0..e_K`` by Newton's identities from the power sums, and the leave-one-out
``e_k(w without i) = e_k(w) - w_i * e_{k-1}(w without i)`` as a ``K``-step vectorized recursion.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
MAX_COUNT = 12  # Newton's identities lose precision beyond a dozen or so


def condition_on_count(pmf: npt.ArrayLike, k: int) -> FloatArray:
    """Marginal target probabilities ``(rows, cols)`` given exactly ``k`` targets among the cells.

    Cells at 0 stay 0; returns ``pmf`` unchanged when ``k`` is out of range (0, above :data:`MAX_COUNT`, or not
    below the number of cells that can hold a target).
    """
    p = np.asarray(pmf, dtype=np.float64)
    live = p > 0
    if k <= 0 or k > MAX_COUNT or int(live.sum()) <= k:
        return p.copy()
    q = np.minimum(p[live], 1 - 1e-9)
    # scale the odds so their largest is 1: e_k then stays in range, and ratios are unchanged
    w = q / (1 - q)
    w = w / w.max()
    power = [float(np.sum(w ** j)) for j in range(k + 1)]
    e = [1.0] + [0.0] * k
    for m in range(1, k + 1):
        e[m] = sum((-1) ** (i - 1) * e[m - i] * power[i] for i in range(1, m + 1)) / m
    if not e[k] > 0:
        return p.copy()
    loo = np.ones_like(w)  # e_0(w without i)
    for m in range(1, k):
        loo = e[m] - w * loo
    out = np.zeros_like(p)
    out[live] = np.clip(w * loo / e[k], 0.0, 1.0)
    return out


#: A cell whose own probability is under this was read absent more often than present (from the study's prior of
#: 4 / 45, one absent reading leaves 0.0011, one present and one absent 0.0106; an unread cell stays at 0.089).
ABSENT_P = 0.02


def missing_mass(pmf: npt.ArrayLike, held: npt.ArrayLike, resolved: npt.ArrayLike, absent_p: float = ABSENT_P) -> float:
    """How many of the targets left the count puts on cells the sensor read absent: ``held`` (``pmf`` held to
    the count, :func:`condition_on_count`) summed over the unresolved cells whose own ``pmf`` is under
    ``absent_p``; all arrays ``(rows, cols)``. Near 0 while the unread and present cells can hold the count; half a
    target or more says a target was read absent (a sensor false negative) and is still to be found."""
    low = ~np.asarray(resolved, dtype=np.bool_) & (np.asarray(pmf) < absent_p)
    return float(np.asarray(held, dtype=np.float64)[low].sum())
