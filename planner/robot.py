"""The robots' MDP (paper eq. 1): decentralized per-drone MDPs, the exact joint MDP, and the drones' legs.

Eq. 1: ``R(s, a, s') = alpha * (0.5 - |0.5 - pmf(s')|) + beta * sum_n d(s', x_n) - 1`` where ``x_n`` are the other
agents (drones and the person) and ``d`` is the Manhattan distance in cells. The reward depends on ``s'`` only, so
the MDPs here are built from a per-cell reward map ``(rows, cols)``.

- *Decentralized* (scales to many drones and large grids): each drone solves an MDP over its own cell, with the
  other drones at the end of their planned legs (drones planned earlier this turn) or at their current cell.
- *Joint* (exact, small cases): the state is the tuple of all drones' cells (the distance features are functions of
  it), the actions the ``4^m`` joint moves, the reward the sum of each drone's eq. 1.

The ``"mars"`` leg search keeps the robot MDP as the long-term value and chooses the next ``k`` cells exactly by
enumerating the ``4^k`` move sequences, counting each cell's reading once (the paper's reward does not change when a
cell is read, so one solve makes a drone hover on a cell; see docs/planner.md).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from planner.mdp import MOVE_DELTAS, GridMDP, Solution, move_table, policy_iteration, value_iteration

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
BoolArray = npt.NDArray[np.bool_]


def uncertainty(pmf: FloatArray) -> FloatArray:
    """``0.5 - |0.5 - pmf|``, eq. 1's first term without alpha; same shape as ``pmf``."""
    out: FloatArray = 0.5 - np.abs(0.5 - np.asarray(pmf, dtype=np.float64))
    return out


def manhattan_sum(shape: tuple[int, int], cells: Sequence[Cell]) -> FloatArray:
    """``(rows, cols)``: the sum over ``cells`` of the Manhattan distance from each grid cell to that cell."""
    rows, cols = shape
    r = np.arange(rows, dtype=np.float64)[:, None]
    c = np.arange(cols, dtype=np.float64)[None, :]
    out = np.zeros(shape, dtype=np.float64)
    for (cr, cc) in cells:
        out += np.abs(r - cr) + np.abs(c - cc)
    return out


def paper_cell_reward(pmf: FloatArray, others: Sequence[Cell], *, alpha: float, beta: float) -> FloatArray:
    """Eq. 1 as a function of ``s'``: ``(rows, cols)``."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    out = alpha * uncertainty(np.asarray(pmf, dtype=np.float64)) - 1.0
    if beta != 0.0 and others:
        out = out + beta * manhattan_sum(shape, others)
    return out


def cell_reward_mdp(cell_reward: FloatArray, *, gamma: float, dtype: str = "float32",
                    walls: BoolArray | None = None) -> GridMDP:
    """A move-only MDP whose reward for entering ``s'`` is ``cell_reward[s']`` (``(rows, cols)``); ``walls``
    ``(rows, cols)`` are never entered (see :func:`planner.mdp.move_table`)."""
    shape = (int(cell_reward.shape[0]), int(cell_reward.shape[1]))
    nxt, ok = move_table(shape, walls)
    flat = np.asarray(cell_reward, dtype=dtype).ravel()
    return GridMDP(next_state=nxt, reward=flat[nxt], allowed=ok, terminal=(False,) * 4, gamma=gamma,
                   grid_shape=shape)


def solve(mdp: GridMDP, *, solver: str = "policy", warm: Solution | None = None, tol: float = 1e-6,
          policy_stop: int = 0) -> Solution:
    """Solve ``mdp`` by policy iteration (warm-started from ``warm.policy``) or value iteration (from
    ``warm.values``; ``policy_stop``: see :func:`planner.mdp.value_iteration`)."""
    if solver == "value":
        return value_iteration(mdp, values=None if warm is None else warm.values, tol=tol, policy_stop=policy_stop)
    return policy_iteration(mdp, policy=None if warm is None else warm.policy, tol=tol)


def follow(shape: tuple[int, int], policy: npt.NDArray[np.int64], start: Cell, steps: int) -> tuple[Cell, ...]:
    """The ``steps`` cells a drone flies following ``policy`` from ``start`` (``start`` not included)."""
    cols = shape[1]
    r, c = start
    out: list[Cell] = []
    for _ in range(steps):
        dr, dc = MOVE_DELTAS[int(policy[r * cols + c])]
        r, c = r + dr, c + dc
        out.append((r, c))
    return tuple(out)


def paper_legs(pmf: FloatArray, drones: dict[int, Cell], person: Cell | None, *, alpha: float, beta: float,
               gamma: float, steps: int, dtype: str = "float32", solver: str = "policy", tol: float = 1e-6,
               warm: dict[int, Solution] | None = None,
               walls: BoolArray | None = None) -> tuple[dict[int, tuple[Cell, ...]], dict[int, Solution]]:
    """Literal eq. 1, decentralized: each drone (in id order) solves its MDP and follows its policy ``steps`` cells
    (never into ``walls``)."""
    shape = (int(pmf.shape[0]), int(pmf.shape[1]))
    legs: dict[int, tuple[Cell, ...]] = {}
    sols: dict[int, Solution] = {}
    for sid in sorted(drones):
        others = [legs[o][-1] if o in legs else drones[o] for o in sorted(drones) if o != sid]
        if person is not None:
            others.append(person)
        reward = paper_cell_reward(pmf, others, alpha=alpha, beta=beta)
        mdp = cell_reward_mdp(reward, gamma=gamma, dtype=dtype, walls=walls)
        sol = solve(mdp, solver=solver, warm=(warm or {}).get(sid), tol=tol)
        sols[sid] = sol
        legs[sid] = follow(shape, sol.policy, drones[sid], steps)
    return legs, sols


# -- the exact joint MDP (small cases) --------------------------------------------------------------------------
def joint_mdp(pmf: FloatArray, n_drones: int, person: Cell | None, *, alpha: float, beta: float, gamma: float,
              dtype: str = "float64") -> GridMDP:
    """The joint robot MDP: states ``n^m`` (drone cells, drone 0 most significant), actions ``4^m`` joint moves.

    The reward of a joint move is the sum over drones of eq. 1 at each drone's new cell, with the distances to the
    other drones' new cells and to the person.
    """
    rows, cols = int(pmf.shape[0]), int(pmf.shape[1])
    n = rows * cols
    nxt1, ok1 = move_table((rows, cols))
    base = alpha * uncertainty(np.asarray(pmf, dtype=np.float64)).ravel() - 1.0
    if person is not None and beta != 0.0:
        base = base + beta * manhattan_sum((rows, cols), [person]).ravel()
    r_idx, c_idx = np.divmod(np.arange(n), cols)
    states = np.indices((n,) * n_drones).reshape(n_drones, -1)  # (m, n^m), drone cells per joint state
    n_joint = states.shape[1]
    actions = list(itertools.product(range(4), repeat=n_drones))
    nxt = np.empty((len(actions), n_joint), dtype=np.int64)
    ok = np.empty((len(actions), n_joint), dtype=np.bool_)
    rew = np.empty((len(actions), n_joint), dtype=np.float64)
    for j, joint in enumerate(actions):  # 4^m joint actions; each row is vectorized over the joint states
        cells = np.stack([nxt1[a, states[i]] for i, a in enumerate(joint)])
        ok[j] = np.all(np.stack([ok1[a, states[i]] for i, a in enumerate(joint)]), axis=0)
        idx = np.zeros(n_joint, dtype=np.int64)
        for i in range(n_drones):
            idx = idx * n + cells[i]
        nxt[j] = idx
        total = np.zeros(n_joint)
        for i in range(n_drones):
            total += base[cells[i]]
            for k in range(n_drones):
                if k != i:
                    total += beta * (np.abs(r_idx[cells[i]] - r_idx[cells[k]]) + np.abs(c_idx[cells[i]] - c_idx[cells[k]]))
        rew[j] = total
    return GridMDP(next_state=nxt, reward=rew.astype(dtype), allowed=ok, terminal=(False,) * len(actions), gamma=gamma)


def joint_state(cells: Sequence[Cell], cols: int, n: int) -> int:
    idx = 0
    for (r, c) in cells:
        idx = idx * n + r * cols + c
    return idx


def joint_legs(pmf: FloatArray, drones: dict[int, Cell], person: Cell | None, *, alpha: float, beta: float,
               gamma: float, steps: int) -> dict[int, tuple[Cell, ...]]:
    """Each drone's next ``steps`` cells following the exact joint policy."""
    rows, cols = int(pmf.shape[0]), int(pmf.shape[1])
    n = rows * cols
    ids = sorted(drones)
    mdp = joint_mdp(pmf, len(ids), person, alpha=alpha, beta=beta, gamma=gamma)
    sol = policy_iteration(mdp)
    actions = list(itertools.product(range(4), repeat=len(ids)))
    cells = [drones[i] for i in ids]
    legs: dict[int, list[Cell]] = {i: [] for i in ids}
    for _ in range(steps):
        joint = actions[int(sol.policy[joint_state(cells, cols, n)])]
        cells = [(r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]) for (r, c), a in zip(cells, joint)]
        for i, cell in zip(ids, cells):
            legs[i].append(cell)
    return {i: tuple(v) for i, v in legs.items()}


def joint_value_of(pmf: FloatArray, drones: dict[int, Cell], person: Cell | None, policy_legs: dict[int, Sequence[Cell]],
                   *, alpha: float, beta: float, gamma: float) -> tuple[float, float]:
    """``(optimal joint value, discounted reward of the given legs + optimal value after them)`` from ``drones``.

    The gap between the two is how far a (decentralized) plan is from the exact joint solution.
    """
    rows, cols = int(pmf.shape[0]), int(pmf.shape[1])
    n = rows * cols
    ids = sorted(drones)
    mdp = joint_mdp(pmf, len(ids), person, alpha=alpha, beta=beta, gamma=gamma)
    sol = policy_iteration(mdp)
    best = float(sol.values[joint_state([drones[i] for i in ids], cols, n)])
    steps = min(len(policy_legs[i]) for i in ids)
    cells = [drones[i] for i in ids]
    total, g = 0.0, 1.0
    acts = {a: j for j, a in enumerate(itertools.product(range(4), repeat=len(ids)))}
    for t in range(steps):
        new = [tuple(policy_legs[i][t]) for i in ids]
        joint = tuple(MOVE_DELTAS.index((nr - r, nc - c)) for (r, c), (nr, nc) in zip(cells, new))
        s = joint_state(cells, cols, n)
        total += g * float(mdp.reward[acts[joint], s])
        g *= gamma
        cells = [(int(r), int(c)) for r, c in new]
    total += g * float(sol.values[joint_state(cells, cols, n)])
    return best, total


# -- the "mars" leg search --------------------------------------------------------------------------------------
def information_gain(pmf: FloatArray, fp_rate: float, fn_rate: float) -> FloatArray:
    """Expected entropy reduction (bits) of one reading of each cell; same shape as ``pmf``."""
    p = np.clip(np.asarray(pmf, dtype=np.float64), 0.0, 1.0)
    pos = (1.0 - fn_rate) * p + fp_rate * (1.0 - p)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_pos = np.where(pos > 0, (1.0 - fn_rate) * p / pos, 0.0)
        p_neg = np.where(pos < 1, fn_rate * p / (1.0 - pos), 0.0)
    return np.maximum(_h(p) - pos * _h(p_pos) - (1.0 - pos) * _h(p_neg), 0.0)


def _h(p: FloatArray) -> FloatArray:
    q = np.clip(p, 1e-12, 1 - 1e-12)
    out: FloatArray = -(q * np.log2(q) + (1 - q) * np.log2(1 - q))
    return np.where((p <= 0) | (p >= 1), 0.0, out)


@functools.lru_cache(maxsize=8)
def _sequences(steps: int) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """The ``4^steps`` move sequences in ``itertools.product`` order: the cell offsets from the start
    ``(S, steps, 2)``, and ``(S, steps)`` masks of each cell's first visit within its sequence."""
    seqs = np.array(list(itertools.product(range(4), repeat=steps)), dtype=np.int64).reshape(-1, steps)
    offsets = np.cumsum(np.array(MOVE_DELTAS, dtype=np.int64)[seqs], axis=1)
    first = np.ones(seqs.shape, dtype=np.bool_)
    for t in range(1, steps):
        first[:, t] = ~np.all(offsets[:, :t, :] == offsets[:, t:t + 1, :], axis=2).any(axis=1)
    offsets.setflags(write=False)
    first.setflags(write=False)
    return offsets, first


def best_leg(value: FloatArray, tail: FloatArray, start: Cell, steps: int, gamma: float, *,
             walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """The ``steps``-cell leg from ``start`` maximizing ``sum_t gamma^t value(cell_t) + gamma^steps tail(end)``.

    ``value`` and ``tail`` are ``(rows, cols)``; a cell read twice in one leg counts once. Exhaustive over the
    ``4^steps`` move sequences for ``steps <= 5`` (vectorized over the sequences, summed in the same order as
    one sequence at a time; the first sequence better by more than 1e-12 wins), then greedy one cell at a time.
    No leg enters ``walls`` ``(rows, cols)``; from a cell with no open neighbour the leg is empty.
    """
    rows, cols = int(value.shape[0]), int(value.shape[1])
    exhaustive = min(steps, 5)
    offsets, first = _sequences(exhaustive)
    r_all = start[0] + offsets[:, :, 0]
    c_all = start[1] + offsets[:, :, 1]
    on_grid = (r_all >= 0) & (r_all < rows) & (c_all >= 0) & (c_all < cols)
    if walls is not None:
        wall = np.asarray(walls, dtype=np.bool_)
        on_grid &= ~wall[np.clip(r_all, 0, rows - 1), np.clip(c_all, 0, cols - 1)]
    valid = np.all(on_grid, axis=1)
    best: tuple[float, tuple[Cell, ...]] | None = None
    if valid.any():
        rv, cv, fv = r_all[valid], c_all[valid], first[valid]
        val = np.asarray(value, dtype=np.float64)
        score = np.zeros(rv.shape[0], dtype=np.float64)
        g = 1.0
        for t in range(exhaustive):
            score = score + np.where(fv[:, t], g * val[rv[:, t], cv[:, t]], 0.0)
            g *= gamma
        score = score + g * np.asarray(tail, dtype=np.float64)[rv[:, -1], cv[:, -1]]
        pick = int(np.argmax(score))
        top = float(score[pick])
        if int(np.count_nonzero(score >= top - 2e-12)) > 1:  # near-ties: the rule of a loop over the sequences
            pick, top = 0, float(score[0])
            for i in range(1, score.shape[0]):
                s = float(score[i])
                if s > top + 1e-12:
                    pick, top = i, s
        best = (top, tuple((int(r), int(c)) for r, c in zip(rv[pick], cv[pick])))
    if best is None:  # a 1x1 grid, or walled in: nowhere to go
        return ()
    leg = list(best[1])
    visited = {start, *leg}
    while len(leg) < steps:  # long legs: extend greedily on value + tail
        r, c = leg[-1] if leg else start
        options = []
        for a, (dr, dc) in enumerate(MOVE_DELTAS):
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols and (walls is None or not walls[nr, nc]):
                v = (0.0 if (nr, nc) in visited else float(value[nr, nc])) + gamma * float(tail[nr, nc])
                options.append((v, -a, (nr, nc)))
        cell = max(options)[2]
        leg.append(cell)
        visited.add(cell)
    return tuple(leg)
