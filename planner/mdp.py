"""Deterministic grid MDPs and their solvers (policy iteration and value iteration), fully vectorized.

A :class:`GridMDP` has ``n = rows * cols`` states, the cells in row-major order (state ``r * cols + c``), and
``A`` actions. Arrays, all with axes ``(action, state)``:

- ``next_state``: int64 ``(A, n)``, the cell reached; a *terminal* action (the person's "act") ends the episode,
  its ``next_state`` is ignored;
- ``reward``: float ``(A, n)``, the immediate (expected) reward;
- ``allowed``: bool ``(A, n)``, False where an action is unavailable (a move off the grid, acting on a cleared cell).

Every state must have at least one allowed action. Values are ``V[s] = max_a reward[a, s] + gamma * V[next]``
(no continuation after a terminal action).

Policy evaluation of a deterministic policy is exact and loop-free over states: the policy maps each state to one
successor, so ``V = sum_t gamma^t r(pi^t(s))`` is computed by pointer doubling (each doubling step sums twice the
horizon with two gathers), ``ceil(log2(H))`` steps for a horizon ``H`` with ``gamma^H`` below the tolerance.
Policy iteration stops when the greedy policy stops changing (an action is replaced only when another is better by
more than ``tie_tol``, so equal actions never make it cycle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.errors import ConfigError, PlanningError

#: The move actions in the order of every ``(A, n)`` array: N = row - 1, S = row + 1, E = col + 1, W = col - 1.
MOVES: tuple[str, ...] = ("N", "S", "E", "W")
#: Row and column offsets of :data:`MOVES`.
MOVE_DELTAS: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, 1), (0, -1))
ACT = "act"

FloatArray = npt.NDArray[np.floating]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def move_table(shape: tuple[int, int], walls: BoolArray | None = None) -> tuple[IntArray, BoolArray]:
    """``(next_state, allowed)`` for the four moves on a grid of ``shape = (rows, cols)``: arrays ``(4, n)``.

    A move off the grid is not allowed (its ``next_state`` is the cell itself). ``walls`` ``(rows, cols)`` (cells
    outside the search area or in a no-go zone) may not be entered from an open cell. A wall cell, and an open
    cell with no open neighbour, keep their on-grid moves (every state needs an allowed action; no open cell
    leads to them, so they never change an open cell's value).
    """
    rows, cols = shape
    r, c = np.divmod(np.arange(rows * cols, dtype=np.int64), cols)
    nxt = np.empty((4, rows * cols), dtype=np.int64)
    ok = np.empty((4, rows * cols), dtype=np.bool_)
    for i, (dr, dc) in enumerate(MOVE_DELTAS):
        rr, cc = r + dr, c + dc
        inside = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        ok[i] = inside
        nxt[i] = np.where(inside, rr * cols + cc, r * cols + c)
    if walls is not None:
        wall = np.asarray(walls, dtype=np.bool_).ravel()
        if wall.size != rows * cols:
            raise PlanningError(f"walls of {wall.size} cells do not fit the {rows}x{cols} grid")
        open_moves = ok & ~wall[nxt]
        keep = wall | ~open_moves.any(axis=0)  # states that keep their on-grid moves
        ok = np.where(keep[None, :], ok, open_moves)
    return nxt, ok


@dataclass(frozen=True, eq=False)
class GridMDP:
    """A deterministic MDP over grid cells; see the module docstring for the array axes."""

    next_state: IntArray
    reward: FloatArray
    allowed: BoolArray
    terminal: tuple[bool, ...]
    gamma: float
    #: ``(rows, cols)`` when actions 0-3 are exactly :func:`move_table`'s moves: backups then use array shifts.
    grid_shape: tuple[int, int] | None = None
    #: ``(rows, cols)`` cells the moves never enter (outside the search area, no-go), when there are any.
    walls: BoolArray | None = None

    def __post_init__(self) -> None:
        a, n = self.reward.shape
        if self.next_state.shape != (a, n) or self.allowed.shape != (a, n) or len(self.terminal) != a:
            raise PlanningError(f"inconsistent MDP arrays: reward {self.reward.shape}, next {self.next_state.shape}")
        if not 0.0 <= self.gamma < 1.0:
            raise ConfigError("gamma", f"must be in [0, 1), got {self.gamma}")

    @property
    def n_states(self) -> int:
        return int(self.reward.shape[1])

    @property
    def n_actions(self) -> int:
        return int(self.reward.shape[0])


@dataclass(frozen=True, eq=False)
class Solution:
    """``values`` ``(n,)`` and ``policy`` ``(n,)`` (action index per state), with the work it took."""

    values: FloatArray
    policy: IntArray
    iterations: int
    sweeps: int

    def q_values(self, mdp: GridMDP) -> FloatArray:
        """Action values ``(A, n)``; ``-inf`` where an action is not allowed."""
        return q_values(mdp, self.values)


def q_values(mdp: GridMDP, values: FloatArray) -> FloatArray:
    """``Q[a, s] = reward[a, s] + gamma * values[next[a, s]]`` (no continuation for terminal actions)."""
    dtype = mdp.reward.dtype
    q = np.empty(mdp.reward.shape, dtype=dtype)
    gamma = dtype.type(mdp.gamma)
    shifted = _shifted_values(mdp.grid_shape, values) if mdp.grid_shape is not None else None
    for a in range(mdp.n_actions):  # a handful of actions; each row is vectorized over states
        if shifted is not None and a < 4:
            np.multiply(shifted[a], gamma, out=q[a])
            q[a] += mdp.reward[a]
        elif mdp.terminal[a]:
            q[a] = mdp.reward[a]
        else:
            np.multiply(values[mdp.next_state[a]], gamma, out=q[a])
            q[a] += mdp.reward[a]
    q[~mdp.allowed] = -np.inf
    return q


def _shifted_values(shape: tuple[int, int], values: FloatArray) -> FloatArray:
    """``(4, n)``: ``values`` of the cell reached by each move (the cell itself at an edge), by array shifts."""
    rows, cols = shape
    v = values.reshape(rows, cols)
    out = np.empty((4, rows, cols), dtype=values.dtype)
    out[0, 1:], out[0, 0] = v[:-1], v[0]  # N: from row - 1
    out[1, :-1], out[1, -1] = v[1:], v[-1]  # S
    out[2, :, :-1], out[2, :, -1] = v[:, 1:], v[:, -1]  # E
    out[3, :, 1:], out[3, :, 0] = v[:, :-1], v[:, 0]  # W
    return out.reshape(4, rows * cols)


def _horizon_steps(gamma: float, tol: float, scale: float) -> int:
    """Doubling steps so that the discarded tail ``gamma^H * scale / (1 - gamma)`` is below ``tol``."""
    if gamma == 0.0:
        return 0
    scale = max(scale, 1e-12)
    need = math.log(tol * (1.0 - gamma) / scale) / math.log(gamma)
    return max(0, math.ceil(math.log2(max(need, 1.0))))


def evaluate_policy(mdp: GridMDP, policy: IntArray, *, tol: float = 1e-6) -> FloatArray:
    """Exact (to ``tol``) values ``(n,)`` of a deterministic ``policy`` ``(n,)`` by pointer doubling."""
    n = mdp.n_states
    states = np.arange(n)
    dtype = mdp.reward.dtype
    term = np.asarray(mdp.terminal, dtype=np.bool_)[policy]
    succ: IntArray = np.empty(n + 1, dtype=np.int32 if n < 2**31 - 1 else np.int64)
    succ[:n] = np.where(term, n, mdp.next_state[policy, states])  # state n is an absorbing, reward-free sink
    succ[n] = n
    acc = np.zeros(n + 1, dtype=dtype)
    acc[:n] = mdp.reward[policy, states]
    steps = _horizon_steps(mdp.gamma, tol, float(np.max(np.abs(acc))) if n else 0.0)
    g = mdp.gamma
    for _ in range(steps):
        acc += dtype.type(g) * acc[succ]
        succ = succ[succ]
        g *= g
        if g < 1e-300:
            break
    return acc[:n]


def greedy_policy(mdp: GridMDP, values: FloatArray, *, current: IntArray | None = None,
                  tie_tol: float = 1e-9, preference: IntArray | None = None) -> IntArray:
    """The greedy policy on ``values``; keeps ``current`` unless another action is better by more than ``tie_tol``.

    ``preference`` (``(A,)`` action indices, best first) breaks exact ties deliberately instead of by array order.
    """
    q = q_values(mdp, values)
    return _greedy(q, current=current, tie_tol=tie_tol, preference=preference)


def _greedy(q: FloatArray, *, current: IntArray | None, tie_tol: float, preference: IntArray | None) -> IntArray:
    n = q.shape[1]
    states = np.arange(n)
    if preference is not None:
        qp = q[preference]
        best_p = np.argmax(qp >= qp.max(axis=0) - tie_tol, axis=0)
        best: IntArray = np.asarray(preference)[best_p].astype(np.int64)
    else:
        best = np.argmax(q, axis=0).astype(np.int64)
    if current is None:
        return best
    qbest = q[best, states]
    qcur = q[current, states]
    change = ~(qcur >= qbest - tie_tol)  # also replaces actions that became unavailable (-inf)
    out: IntArray = np.where(change, best, current).astype(np.int64)
    return out


def _initial_policy(mdp: GridMDP) -> IntArray:
    """Any allowed action per state (the first allowed one)."""
    if not np.all(mdp.allowed.any(axis=0)):
        raise PlanningError("a state has no allowed action")
    out: IntArray = np.argmax(mdp.allowed, axis=0).astype(np.int64)
    return out


def policy_iteration(mdp: GridMDP, *, policy: IntArray | None = None, tol: float = 1e-6, tie_tol: float = 1e-9,
                     max_iterations: int = 1000, preference: IntArray | None = None) -> Solution:
    """Howard's policy iteration: exact evaluation, greedy improvement, stop when the policy stops changing.

    ``policy`` warm-starts it (the previous turn's policy); actions it names that are no longer allowed are replaced.
    """
    pi = _initial_policy(mdp) if policy is None else np.asarray(policy, dtype=np.int64).copy()
    n = mdp.n_states
    bad = ~mdp.allowed[pi, np.arange(n)]
    if bad.any():
        pi[bad] = _initial_policy(mdp)[bad]
    values = evaluate_policy(mdp, pi, tol=tol)
    for it in range(1, max_iterations + 1):
        new = greedy_policy(mdp, values, current=pi, tie_tol=tie_tol, preference=preference)
        if np.array_equal(new, pi):
            return Solution(values=values, policy=pi, iterations=it, sweeps=it)
        pi = new
        values = evaluate_policy(mdp, pi, tol=tol)
    return Solution(values=values, policy=pi, iterations=max_iterations, sweeps=max_iterations)


def value_iteration(mdp: GridMDP, *, values: FloatArray | None = None, tol: float = 1e-4,
                    max_sweeps: int = 100_000, preference: IntArray | None = None, policy_stop: int = 0,
                    check_every: int = 4) -> Solution:
    """Value iteration from ``values`` (zeros when None) until the largest change is below ``tol``.

    ``policy_stop > 0`` also stops once the greedy policy (checked every ``check_every`` sweeps) came out the
    same ``policy_stop`` checks in a row: the plan needs the policy, and it settles long before the values do
    (their error decays only by ``gamma`` per sweep).
    """
    dtype = mdp.reward.dtype
    v = np.zeros(mdp.n_states, dtype=dtype) if values is None else np.asarray(values, dtype=dtype).copy()
    sweeps = 0
    last: IntArray | None = None
    stable = 0
    for sweeps in range(1, max_sweeps + 1):
        q = q_values(mdp, v)
        new = q.max(axis=0)
        delta = float(np.max(np.abs(new - v))) if v.size else 0.0
        v = new
        if delta < tol:
            break
        if policy_stop and sweeps % check_every == 0:
            pol = _greedy(q, current=last, tie_tol=1e-6 * max(1.0, float(np.max(np.abs(v)))),
                          preference=preference)
            stable = stable + 1 if last is not None and np.array_equal(pol, last) else 0
            last = pol
            if stable >= policy_stop:
                break
    pi = greedy_policy(mdp, v, preference=preference, current=last,
                       tie_tol=1e-6 * max(1.0, float(np.max(np.abs(v)))) if last is not None else 1e-9)
    return Solution(values=v, policy=pi, iterations=sweeps, sweeps=sweeps)


def rollout(mdp: GridMDP, policy: IntArray, start: int, *, max_steps: int) -> tuple[list[int], list[int]]:
    """Follow ``policy`` from ``start``: ``(actions, states)`` up to and including the first terminal action.

    ``states`` has one entry per action: the state the action is taken in. Stops after ``max_steps`` actions.
    """
    actions: list[int] = []
    states: list[int] = []
    s = int(start)
    for _ in range(max_steps):
        a = int(policy[s])
        actions.append(a)
        states.append(s)
        if mdp.terminal[a]:
            break
        s = int(mdp.next_state[a, s])
    return actions, states
