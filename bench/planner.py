"""Planner: one full MARS step (drones' legs and the person's guidance) per grid size, timed in the same run as

* a cold float64 value-iteration baseline on the same windows (like for like: both solve the same local
  windows on large grids);
* the fastest configuration we have, float32 value iteration warm-started from the previous turn, with the share
  of steps where it gives the same plans as the default beside it;
* on 512x512 only, cold value iteration on the whole grid, labelled as such (not like for like: the default
  solves windows), with the plan agreement beside it;

and the peak memory of the largest case."""

from __future__ import annotations

import argparse
import dataclasses
import gc
import statistics
import time
import tracemalloc
from typing import Any

import numpy as np

from bench.report import MIN_P99_SAMPLES
from mission import (
    Belief,
    DroneMoved,
    GridSpec,
    MissionConfig,
    MissionCreated,
    Reading,
    SensorModel,
    apply,
    initial_state,
)
from mission.state import MissionState
from planner import GuidanceMemory, Plan, PlannerConfig, plan_step
from planner.robot import joint_legs, joint_value_of, paper_legs

#: (label, rows, cols, drones, goal for one step in ms)
CASES: tuple[tuple[str, int, int, int, float], ...] = (
    ("9x5", 5, 9, 1, 5.0),
    ("128x128", 128, 128, 2, 50.0),
    ("512x512", 512, 512, 4, 250.0),
)
QUICK_CASES = CASES[:2]
MEMORY_GOAL_MB = 300.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=7, help="timed steps per case (median reported)")
    parser.add_argument("--variant", default="mars", choices=("mars", "mars-paper"))
    parser.add_argument("--sampling-repeats", type=int, default=MIN_P99_SAMPLES,
                        help="timed steps of the belief-sampling planner per case up to 32x32, a tenth of it beyond "
                             f"(median; p99 only from {MIN_P99_SAMPLES} steps or more; --quick: at most {QUICK_SAMPLING_REPEATS})")
    parser.add_argument("--sampling-only", action="store_true",
                        help="only the belief-sampling rows (hindsight + lookahead beside the mars MDP step)")


def _state(rows: int, cols: int, drones: int, rng: np.random.Generator, *, targets: float | None = None,
           known: bool = True) -> MissionState:
    grid = GridSpec(rows=rows, cols=cols, cell_size_m=4.0, origin_lat_deg=47.397742, origin_lon_deg=8.545594)
    corners = [(rows - 1, cols - 1), (0, cols - 1), (rows - 1, 0), (rows // 2, cols // 2)]
    cfg = MissionConfig(mission_id="bench", grid=grid, sensor=SensorModel(0.1, 0.01),
                        expected_targets=targets or max(4.0, rows * cols / 1000), targets_known=known,
                        drone_ids=tuple(range(1, drones + 1)),
                        drone_starts=tuple(corners[i % 4] for i in range(drones)), person_start=(0, 0))
    state = initial_state(MissionCreated(t_s=0.0, config=cfg))
    # a search-and-rescue style prior: a low background and a few likely areas (Gaussian blobs)
    r, c = np.indices((rows, cols), dtype=np.float64)
    prior = np.full((rows, cols), 2e-3)
    for _ in range(6):
        cr, cc_, s = rng.uniform(0, rows), rng.uniform(0, cols), rng.uniform(0.05, 0.2) * max(rows, cols)
        prior += rng.uniform(0.05, 0.3) * np.exp(-((r - cr) ** 2 + (c - cc_) ** 2) / (2 * s * s))
    belief = Belief.from_prior(np.clip(prior, 1e-4, 0.9), cfg.sensor)
    # some history: scattered readings, a few of them positive
    n = min(rows * cols // 4, 2000)
    rr = rng.integers(0, rows, n)
    cc = rng.integers(0, cols, n)
    present = rng.random(n) < 0.1
    return dataclasses.replace(state, belief=belief.update(rr, cc, present))


def _fly(state: MissionState, plan: Plan, rng: np.random.Generator) -> tuple[MissionState, list[Any]]:
    events: list[Any] = []
    for sid, leg in plan.robot_legs.items():
        for r, c in leg:
            events.append(Reading(t_s=state.t_s + 1, row=r, col=c, present=bool(rng.random() < 0.1),
                                  source="sim", system_id=sid))
            state = apply(state, events[-1])
            events.append(DroneMoved(t_s=state.t_s, system_id=sid, row=r, col=c))
            state = apply(state, events[-1])
    return state, events


class _Run:
    """Consecutive steps of one configuration (the drones fly each leg in between); warm memory unless ``cold``."""

    def __init__(self, state: MissionState, cfg: PlannerConfig, *, cold: bool, seed: int) -> None:
        self.cfg, self.cold = cfg, cold
        self.rng = np.random.default_rng(seed)
        plan = plan_step(state, None, cfg)  # first (cold) turn, not timed
        self.state, self.events = _fly(state, plan, self.rng)
        self.memory = plan.memory
        self.times: list[float] = []
        self.plans: list[Plan] = []

    def step(self) -> None:
        m = self.memory
        mem = GuidanceMemory(route=m.route, pmf=m.pmf, person=m.person) if self.cold else m
        t0 = time.perf_counter()
        plan = plan_step(self.state, mem, self.cfg, new_events=self.events)
        self.times.append(time.perf_counter() - t0)
        self.plans.append(plan)
        self.memory = plan.memory
        self.state, self.events = _fly(self.state, plan, self.rng)


def _time_interleaved(runs: list[_Run], repeats: list[int]) -> None:
    """Step the runs in turn, one step each per round (``repeats[i]`` steps of run ``i``), the order rotating
    every round: a load that comes and goes on a shared machine falls on every configuration alike."""
    for k in range(max(repeats)):
        order = runs[k % len(runs):] + runs[:k % len(runs)]
        for run in order:
            if len(run.times) < repeats[runs.index(run)]:
                run.step()


def _time_steps(state: MissionState, cfg: PlannerConfig, repeats: int, *, cold: bool,
                seed: int) -> tuple[list[float], list[Plan]]:
    """Time ``repeats`` consecutive steps of one configuration."""
    run = _Run(state, cfg, cold=cold, seed=seed)
    for _ in range(repeats):
        run.step()
    return run.times, run.plans


def joint_gap(samples: int, seed: int = 0) -> dict[str, float]:
    """Decentralized eq. 1 legs against the exact joint MDP: 2 drones and the person on the 9x5 study grid.

    For random PMFs and positions: the share of turns where both give the same legs, and the mean and largest
    shortfall of the decentralized legs' value (their rewards, then the optimal joint value after them)
    from the optimal joint value.
    """
    rng = np.random.default_rng(seed)
    cfg = PlannerConfig(variant="mars-paper")
    kw = {"alpha": cfg.robot_alpha, "beta": cfg.robot_beta, "gamma": 0.9}
    same = 0
    gaps: list[float] = []
    bests: list[float] = []
    for _ in range(samples):
        pmf = np.clip(rng.beta(0.5, 3.0, (5, 9)), 0.001, 0.999)
        cells = rng.choice(45, size=3, replace=False)
        d1, d2, person = ((int(i) // 9, int(i) % 9) for i in cells)
        drones = {1: d1, 2: d2}
        joint = joint_legs(pmf, drones, person, steps=3, **kw)
        dec, _ = paper_legs(pmf, drones, person, steps=3, dtype="float64", **kw)
        same += int(joint == dec)
        best, got = joint_value_of(pmf, drones, person, dec, **kw)
        gaps.append(best - got)
        bests.append(abs(best))
    return {"samples": float(samples), "same_legs": same / samples,
            "mean_gap": float(np.mean(gaps) / np.mean(bests)), "max_gap_abs": float(np.max(gaps)),
            "mean_abs_value": float(np.mean(bests))}


#: The belief-sampling planner (hindsight person, lookahead drones) beside the MDP planner:
#: (label, rows, cols, drones, targets (None: the bench's density), targets known, goal ms for median and p99)
SAMPLING_CASES: tuple[tuple[str, int, int, int, float | None, bool, float | None], ...] = (
    ("9x5", 5, 9, 1, 4.0, True, 10.0),
    ("9x5, 4 drones", 5, 9, 4, 4.0, True, None),
    ("9x5, 4 drones, count unknown", 5, 9, 4, 4.0, False, None),
    ("9x5, 4 drones, count unknown, opening", 5, 9, 4, 4.0, False, None),
    ("32x32, 8 targets", 32, 32, 2, 8.0, True, None),
    ("32x32, count unknown", 32, 32, 2, 8.0, False, None),
    ("128x128", 128, 128, 2, None, True, 50.0),
    ("512x512", 512, 512, 4, None, True, 250.0),
)
#: ``--quick``: the study grid's cases, at most this many steps each
QUICK_SAMPLING = SAMPLING_CASES[:4]
QUICK_SAMPLING_REPEATS = 50
#: an "opening" case starts from the study game's flat prior (no readings yet) and starts over every this many
#: steps (about a round of the study game): the first plans of a mission, before the drones have read much, are
#: the dearest with an unknown count (the count's spread is widest)
OPENING_STEPS = 20
#: cases whose CPU time per plan is reported as rows too (a service plans these for every reading it stores)
CPU_ROW_DRONES = 4


class _SameStates:
    """Several planner configurations planned on the same states, each with its own memory (warm starts, routes):
    the drones fly the first configuration's legs, and every plan gets the same new events. Wall and CPU time
    (``time.process_time``: this process, all threads) of every plan; the order of the configurations rotates
    every step, so a load that comes and goes falls on each alike."""

    def __init__(self, state: MissionState, cfgs: list[PlannerConfig], *, seed: int,
                 restart_every: int | None = None) -> None:
        self.cfgs, self.initial, self.restart_every = cfgs, state, restart_every
        self.rng = np.random.default_rng(seed)
        self.wall: list[list[float]] = [[] for _ in cfgs]
        self.cpu: list[list[float]] = [[] for _ in cfgs]
        self._start()

    def _start(self) -> None:
        plans = [plan_step(self.initial, None, cfg) for cfg in self.cfgs]  # first (cold) turn, not timed
        self.memories = [p.memory for p in plans]
        self.state, self.events = _fly(self.initial, plans[0], self.rng)

    def step(self) -> None:
        n = len(self.cfgs)
        done = len(self.wall[0])
        if self.restart_every and done and done % self.restart_every == 0:
            self._start()  # a new mission from the same state (new readings: the generator runs on)
        k = done % n
        plans: list[Plan | None] = [None] * n
        for i in list(range(k, n)) + list(range(k)):
            w0, c0 = time.perf_counter(), time.process_time()
            plan = plan_step(self.state, self.memories[i], self.cfgs[i], new_events=self.events)
            self.cpu[i].append(time.process_time() - c0)
            self.wall[i].append(time.perf_counter() - w0)
            self.memories[i] = plan.memory
            plans[i] = plan
        first = plans[0]
        assert first is not None
        self.state, self.events = _fly(self.state, first, self.rng)


def _ms(times: list[float]) -> tuple[float, float | None]:
    """Median and p99 in ms (the p99 only from ``MIN_P99_SAMPLES`` or more: else one or two steps decide it)."""
    p99 = float(np.percentile(times, 99)) * 1e3 if len(times) >= MIN_P99_SAMPLES else None
    return statistics.median(times) * 1e3, p99


def sampling_rows(repeats: int, quick: bool) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Median and p99 of one step of ``hindsight`` + ``lookahead`` beside the ``mars`` MDP step on the same states
    (wall time; CPU time too, as rows for the 4-drone cases)."""
    rows_out: list[dict[str, Any]] = []
    cases: list[dict[str, Any]] = []
    sampling = PlannerConfig(variant="hindsight")
    mdp = PlannerConfig(variant="mars")
    for label, rows, cols, drones, targets, known, goal in QUICK_SAMPLING if quick else SAMPLING_CASES:
        state = _state(rows, cols, drones, np.random.default_rng(1), targets=targets, known=known)
        opening = label.endswith("opening")
        if opening:  # the study game's prior, nothing read yet
            flat = np.full((rows, cols), (targets or 1.0) / (rows * cols))
            state = dataclasses.replace(state, belief=Belief.from_prior(flat, state.config.sensor))
        n = repeats if rows * cols <= 32 * 32 else max(3, repeats // 10)
        gc.collect()
        run = _SameStates(state, [sampling, mdp], seed=2, restart_every=OPENING_STEPS if opening else None)
        for _ in range(n):
            run.step()
        (med, p99), (med_m, p99_m) = _ms(run.wall[0]), _ms(run.wall[1])
        (cpu, cpu99), (cpu_m, cpu99_m) = _ms(run.cpu[0]), _ms(run.cpu[1])
        cases.append({"grid": label, "drones": drones, "targets_known": known, "opening": opening,
                      "planner": "hindsight+lookahead",
                      "median_ms": med, "p99_ms": p99, "max_ms": max(run.wall[0]) * 1e3, "mdp_median_ms": med_m,
                      "mdp_p99_ms": p99_m, "cpu_median_ms": cpu, "cpu_p99_ms": cpu99, "mdp_cpu_median_ms": cpu_m,
                      "mdp_cpu_p99_ms": cpu99_m, "repeats": n, "same_states": True})
        figures = [("median", med, med_m), ("p99", p99, p99_m)]
        if drones >= CPU_ROW_DRONES and rows * cols <= 32 * 32:
            figures += [("CPU median", cpu, cpu_m), ("CPU p99", cpu99, cpu99_m)]
        for name, value, base in figures:
            if value is None or base is None:
                continue
            cpu_row = name.startswith("CPU")
            rows_out.append({"figure": f"one hindsight+lookahead step {label}, {drones} drone(s), {name}",
                             "value": value, "unit": "ms",
                             "baseline": f"mars MDP step, same states ({name})", "baseline_value": base,
                             "ratio": value / base if base else None,
                             "goal": f"<= {goal:g} ms" if goal and not cpu_row else None,
                             "met": value <= goal if goal and not cpu_row else None})
    return rows_out, cases


def _same(a: list[Plan], b: list[Plan]) -> float:
    same = sum(1 for x, y in zip(a, b) if x.robot_legs == y.robot_legs and x.guidance.actions == y.guidance.actions)
    return same / max(len(a), 1)


def run(args: argparse.Namespace) -> dict[str, Any]:
    s_repeats = max(1, getattr(args, "sampling_repeats", MIN_P99_SAMPLES))
    if args.quick:  # a smoke run: the 9x5 cases, a few steps each (no p99)
        s_repeats = min(s_repeats, QUICK_SAMPLING_REPEATS)
    if getattr(args, "sampling_only", False):
        s_rows, s_cases = sampling_rows(s_repeats, bool(args.quick))
        return {"name": "planner", "rows": s_rows, "cases": s_cases,
                "extra": {"sampling_cases": s_cases, "sampling_only": True}}
    repeats = 3 if args.quick else max(1, args.repeats)
    variant = getattr(args, "variant", "mars")
    fast = PlannerConfig(variant=variant)  # the defaults: float32 policy iteration, warm-started (exact)
    warm_vi = PlannerConfig(variant=variant, solver="value", tol=1e-4)  # float32 value iteration, warm-started
    base = PlannerConfig(variant=variant, dtype="float64", solver="value", tol=1e-4)
    full = base.with_(local_radius=0)  # and without the local windows of large grids
    rows_out: list[dict[str, Any]] = []
    cases: list[dict[str, Any]] = []
    peak_mb: float | None = None
    for label, rows, cols, drones, goal in QUICK_CASES if args.quick else CASES:
        state = _state(rows, cols, drones, np.random.default_rng(1))
        gc.collect()
        big = label == "512x512"
        runs = [_Run(state, fast, cold=False, seed=2), _Run(state, base, cold=True, seed=2),
                 _Run(state, warm_vi, cold=False, seed=2)]
        _time_interleaved(runs, [repeats, max(1, min(repeats, 3)), repeats])
        (t_fast, p_fast), (t_base, p_base), (t_vi, p_vi) = ((r.times, r.plans) for r in runs)
        if big:  # memory in a separate run: tracing allocations slows numpy down
            gc.collect()
            tracemalloc.start()
            _time_steps(state, fast, 2, cold=False, seed=2)
            peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
        med = statistics.median(t_fast) * 1e3
        med_b = statistics.median(t_base) * 1e3
        med_vi = statistics.median(t_vi) * 1e3
        agree = _same(p_fast[: len(p_base)], p_base)
        vi_agree = _same(p_vi, p_fast)  # same seeds, same states while the plans agree
        case = {"grid": label, "drones": drones, "median_ms": med, "baseline_median_ms": med_b,
                "same_plans": agree, "repeats": repeats, "warm_value_iteration_ms": med_vi,
                "warm_value_iteration_same_plans": _same(p_vi[: len(p_base)], p_base),
                "warm_value_iteration_same_plans_as_default": vi_agree}
        rows_out.append({"figure": f"one MARS step {label}, {drones} drone(s)", "value": med, "unit": "ms",
                         "baseline": "cold float64 value iteration, same windows", "baseline_value": med_b,
                         "ratio": med / med_b if med_b else None, "goal": f"<= {goal:g} ms", "met": med <= goal})
        rows_out.append({"figure": f"one MARS step {label}, default against the fastest configuration",
                         "value": med, "unit": "ms", "baseline": "float32 value iteration warm-started, same windows",
                         "baseline_value": med_vi, "ratio": med / med_vi if med_vi else None, "goal": None,
                         "met": None})
        rows_out.append({"figure": f"plans of the fastest configuration equal to the default's, {label}",
                         "value": 100 * vi_agree, "unit": f"% of {len(p_vi)} steps", "baseline": None,
                         "baseline_value": None, "ratio": None, "goal": None, "met": None})
        if big:
            t_full, p_full = _time_steps(state, full, 1, cold=True, seed=2)
            full_agree = _same(p_fast[:1], p_full)
            case["full_grid_baseline_ms"] = t_full[0] * 1e3
            case["same_plans_as_full_grid"] = full_agree
            rows_out.append({"figure": "whole-grid comparison (not like for like): one MARS step 512x512, 4 drones, "
                                       "windowed", "value": med, "unit": "ms",
                             "baseline": "cold float64 value iteration on the whole grid",
                             "baseline_value": t_full[0] * 1e3, "ratio": med / (t_full[0] * 1e3), "goal": None,
                             "met": None})
            rows_out.append({"figure": "plans of the windowed step equal to the whole-grid solve's, 512x512",
                             "value": 100 * full_agree, "unit": f"% of {len(p_full)} step", "baseline": None,
                             "baseline_value": None, "ratio": None, "goal": None, "met": None})
        cases.append(case)
    if peak_mb is not None:
        rows_out.append({"figure": "peak traced memory, 512x512 step", "value": peak_mb, "unit": "MB",
                         "baseline": None, "baseline_value": None, "ratio": None,
                         "goal": f"< {MEMORY_GOAL_MB:g} MB", "met": peak_mb < MEMORY_GOAL_MB})
    s_rows, s_cases = sampling_rows(s_repeats, bool(args.quick))
    rows_out += s_rows
    gap = joint_gap(5 if args.quick else 40)
    rows_out.append({"figure": "decentralized eq. 1 legs equal to the exact joint MDP's (9x5, 2 drones)",
                     "value": 100 * gap["same_legs"], "unit": "% of turns", "baseline": "exact joint MDP",
                     "baseline_value": 100.0, "ratio": gap["same_legs"], "goal": None, "met": None})
    rows_out.append({"figure": "decentralized value shortfall from the joint optimum (mean, % of mean |value|)",
                     "value": 100 * gap["mean_gap"], "unit": "%", "baseline": "exact joint MDP",
                     "baseline_value": 0.0, "ratio": None, "goal": None, "met": None})
    return {"name": "planner", "rows": rows_out, "cases": cases,
            "extra": {"variant": variant, "fast": "float32 policy iteration (exact evaluation by pointer doubling), "
                      "warm-started from the previous turn (windows shifted), stops when the policy stops changing",
                      "baseline": "float64 value iteration from zero to 1e-4, same windows",
                      "peak_memory_mb": peak_mb, "joint_gap": gap, "sampling_cases": s_cases}}
