"""Monte Carlo evaluation of drone planners and person models in the study's turn pacing (paper 5.3).

Each turn follows Algorithm 1: the drones fly their legs (reading every cell they enter), the person's guidance
is re-planned on the new PMF, the person takes one action. Leaving an unresolved cell that holds a target
detonates it. A round ends when every target was acted on or detonated. Every episode runs on the real mission
core (events folded by :func:`mission.apply`); the measures come from :func:`mission.compute_metrics`.

Maps are paired: episode ``i`` uses the same targets for every configuration (seeded by ``(seed, i)``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mission.area import SearchArea
from mission.config import MissionConfig
from mission.events import Detonation, DroneMoved, Event, MissionCreated, PersonActed, PersonMoved, Reading
from mission.grid import GridSpec
from mission.metrics import compute_metrics
from mission.scenario import Scenario
from mission.sensor import SensorModel
from mission.state import MissionState, apply, initial_state
from planner.baselines import walk_to
from planner.config import PlannerConfig
from planner.errors import ConfigError
from planner.guidance import GuidanceMemory
from planner.oracle import oracle_moves
from planner.reach import reachable
from planner.step import Plan, plan_step

Cell = tuple[int, int]
_DELTA = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}


@dataclass(frozen=True, slots=True)
class HumanModel:
    """``kind`` "compliant" (follows the recommendation with probability ``compliance``, else a random action),
    "greedy" (ignores the arrows, walks to the best cell of the PMF) or "random"."""

    kind: str
    compliance: float = 1.0

    @classmethod
    def parse(cls, text: str) -> HumanModel:
        name, _, arg = text.partition(":")
        if name == "compliant":
            c = float(arg) if arg else 1.0
            if not 0.0 <= c <= 1.0:
                raise ConfigError("human", f"compliance must be in [0, 1], got {arg}")
            return cls("compliant", c)
        if name in ("greedy", "random") and not arg:
            return cls(name)
        raise ConfigError("human", f"expected compliant[:C], greedy or random, got {text!r}")

    @property
    def label(self) -> str:
        return f"compliant:{self.compliance:g}" if self.kind == "compliant" else self.kind


def _valid_actions(state: MissionState) -> list[str]:
    assert state.person is not None
    r, c = state.person
    rows, cols = state.grid.shape
    walls = state.config.walls
    out = [d for d, (dr, dc) in _DELTA.items()
           if 0 <= r + dr < rows and 0 <= c + dc < cols and not walls[r + dr, c + dc]]
    if not state.belief.resolved[r, c]:
        out.append("act")
    return out


def _greedy_action(state: MissionState) -> str:
    """Walk to the unresolved cell with the best ``p * 0.9^distance`` (the own cell included) and act there."""
    assert state.person is not None
    pmf = state.belief.pmf()
    here = state.person
    rr, cc = np.indices(pmf.shape)
    dist = np.abs(rr - here[0]) + np.abs(cc - here[1])
    walls = state.config.walls if state.config.area is not None else None
    score = np.where(state.belief.resolved, -1.0, pmf * 0.9 ** dist)
    if walls is not None:
        score = np.where(reachable(walls, here), score, -2.0)
    flat = int(np.argmax(score))
    goal = (flat // pmf.shape[1], flat % pmf.shape[1])
    if goal == here or score[goal] < 0:
        if not state.belief.resolved[here]:
            return "act"
        valid = _valid_actions(state)
        return "S" if "S" in valid else valid[0]
    nxt = walk_to(here, goal, walls)[0]
    return {v: k for k, v in _DELTA.items()}[(nxt[0] - here[0], nxt[1] - here[1])]


def choose_action(human: HumanModel, state: MissionState, recommended: str | None, rng: np.random.Generator) -> str:
    """The person's next action ("N", "S", "E", "W" or "act")."""
    valid = _valid_actions(state)
    if human.kind == "compliant":
        if recommended in valid and rng.random() < human.compliance:
            return recommended
        return valid[int(rng.integers(len(valid)))]
    if human.kind == "greedy":
        return _greedy_action(state)
    return valid[int(rng.integers(len(valid)))]


@dataclass(frozen=True, slots=True)
class Episode:
    total_moves: int
    oracle_moves: int
    detonations: int
    false_acts: int
    compliance: float | None
    defuse_independent_compliance: float | None
    switchbacks: int
    finished: bool


def run_episode(scenario: Scenario, config: PlannerConfig, human: HumanModel, rng: np.random.Generator, *,
                max_turns: int | None = None) -> Episode:
    """One round on ``scenario``; ``rng`` drives the sensor noise and the person's random choices."""
    mc = MissionConfig.for_scenario("eval", scenario, cells_per_leg=config.cells_per_leg)
    created = MissionCreated(t_s=0.0, config=mc)
    state = initial_state(created)
    log: list[Event] = [created]
    memory: GuidanceMemory | None = None
    cap = max_turns or 20 * scenario.grid.n_cells
    t = 0.0
    pending: list[Event] = []
    plan: Plan | None = None

    def fold(event: Event) -> None:
        nonlocal state
        state = apply(state, event)
        log.append(event)
        pending.append(event)

    for _ in range(cap):
        plan = plan_step(state, memory, config, new_events=pending)
        pending = []
        for sid, leg in plan.robot_legs.items():  # Algorithm 1 lines 3-6: the drones fly and read
            for cell in leg:
                t += 1.0
                fold(DroneMoved(t_s=t, system_id=sid, row=cell[0], col=cell[1]))
                fold(Reading(t_s=t, row=cell[0], col=cell[1], present=scenario.read(*cell, rng), source="sim",
                             system_id=sid))
        plan = plan_step(state, plan.memory, config, new_events=pending, robots=False)  # lines 7-9
        pending = []
        memory = plan.memory
        actions = plan.guidance.actions
        recommended = actions[0] if actions else None
        action = choose_action(human, state, recommended, rng)
        assert state.person is not None
        here = state.person
        t += 1.0
        if action == "act":
            found = scenario.has_target(*here)
            fold(PersonActed(t_s=t, row=here[0], col=here[1], outcome="target" if found else "empty",
                             recommended=recommended))
        else:
            dr, dc = _DELTA[action]
            fold(PersonMoved(t_s=t, direction=action, row=here[0] + dr, col=here[1] + dc,  # type: ignore[arg-type]
                             recommended=recommended))
            if scenario.has_target(*here) and not state.belief.resolved[here]:
                fold(Detonation(t_s=t, row=here[0], col=here[1]))
        if state.ended:
            break
    m = compute_metrics(log)
    return Episode(
        total_moves=m.total_moves,
        oracle_moves=oracle_moves(scenario.person_start, scenario.targets,
                                  walls=None if scenario.area is None else scenario.area.walls),
        detonations=m.detonations, false_acts=m.false_acts, compliance=m.compliance_rate,
        defuse_independent_compliance=m.defuse_independent_compliance_rate,
        switchbacks=plan.guidance.switchbacks if plan is not None else 0, finished=state.ended,
    )


@dataclass(frozen=True)
class EvalSetup:
    """The game: grid ``cols x rows``, targets, drones, sensor, leg length; ``episodes`` maps from ``seed``."""

    cols: int = 9
    rows: int = 5
    targets: int = 4
    drones: int = 1
    fp: float = 0.10
    fn: float = 0.01
    episodes: int = 200
    seed: int = 0
    cells_per_leg: int = 3
    max_turns: int | None = None
    #: a masked map (``mars eval --area``): its grid replaces ``cols x rows``; targets on its open cells
    area: SearchArea | None = None

    def to_dict(self) -> dict[str, Any]:
        out = {"grid": f"{self.cols}x{self.rows}", "targets": self.targets, "drones": self.drones, "fp": self.fp,
               "fn": self.fn, "episodes": self.episodes, "seed": self.seed, "cells_per_leg": self.cells_per_leg}
        if self.area is not None:
            g = self.area.grid
            out["grid"] = f"{g.cols}x{g.rows}"
            out["open_cells"] = int(self.area.walkable.sum())
            out["area_m2"] = round(self.area.spec.area_m2, 1)
        return out

    def scenario(self, i: int) -> Scenario:
        grid = GridSpec(rows=self.rows, cols=self.cols, cell_size_m=4.0, origin_lat_deg=47.397742,
                        origin_lon_deg=8.545594) if self.area is None else self.area.grid
        return Scenario.random(grid, self.targets, np.random.default_rng([self.seed, i]),
                               sensor=SensorModel(self.fp, self.fn), n_drones=self.drones, area=self.area)


def _mean_ci(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return (float("nan"), float("nan"))
    half = 1.96 * float(v.std(ddof=1)) / math.sqrt(v.size) if v.size > 1 else 0.0
    return (float(v.mean()), half)


@dataclass
class ResultRow:
    drone_planner: str
    guidance: str
    human: str
    episodes: list[Episode] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        e = self.episodes
        total = _mean_ci([x.total_moves for x in e])
        ratio = _mean_ci([x.total_moves / x.oracle_moves for x in e if x.oracle_moves])
        det = _mean_ci([x.detonations for x in e])
        false = _mean_ci([x.false_acts for x in e])
        comp = _mean_ci([x.compliance for x in e if x.compliance is not None])
        dic = _mean_ci([x.defuse_independent_compliance for x in e if x.defuse_independent_compliance is not None])
        sb = _mean_ci([x.switchbacks for x in e])
        return {
            "drone_planner": self.drone_planner, "guidance": self.guidance, "human": self.human,
            "episodes": len(e),
            "mean_total_moves": total[0], "total_moves_ci95": total[1],
            "mean_oracle_moves": float(np.mean([x.oracle_moves for x in e])) if e else float("nan"),
            "mean_moves_over_oracle": ratio[0], "moves_over_oracle_ci95": ratio[1],
            "detonations_per_round": det[0], "detonations_ci95": det[1],
            "false_acts_per_round": false[0], "false_acts_ci95": false[1],
            "compliance": comp[0], "compliance_ci95": comp[1],
            "defuse_independent_compliance": dic[0], "defuse_independent_compliance_ci95": dic[1],
            "switchbacks_per_round": sb[0], "switchbacks_ci95": sb[1],
            "unfinished": sum(1 for x in e if not x.finished),
        }


#: One episode to play: the game, the planner configuration, the person and the map's index.
EpisodeTask = tuple[EvalSetup, PlannerConfig, HumanModel, int]
#: Plays tasks and yields ``(index into the task list, Episode)`` as each finishes, in any order (a process
#: pool or a Dask cluster: ``mars eval --workers``); ``None`` plays them here, one after the other.
Runner = Callable[[Sequence[EpisodeTask]], Iterable[tuple[int, Episode]]]


def play(task: EpisodeTask) -> Episode:
    """One task: map ``i`` of ``setup``, its noise seeded by ``(setup.seed, i)`` only, so an episode's result
    does not depend on where, when or beside what it runs."""
    setup, cfg, human, i = task
    return run_episode(setup.scenario(i), cfg, human, np.random.default_rng([setup.seed, i, 1]),
                       max_turns=setup.max_turns)


def evaluate(setup: EvalSetup, drone_planners: Sequence[str], humans: Sequence[HumanModel], *,
             guidance: str = "mars", base: PlannerConfig | None = None,
             progress: Callable[[int, int], None] | None = None, runner: Runner | None = None) -> list[dict[str, Any]]:
    """Run every (drone planner, person) pair on the same ``setup.episodes`` maps; one result dict per pair.
    ``runner`` plays the episodes elsewhere (see :data:`Runner`); the results are the same for any runner."""
    rows: list[ResultRow] = []
    tasks: list[EpisodeTask] = []
    for dp in drone_planners:
        cfg = (base or PlannerConfig()).with_(variant=guidance, drone_planner=dp, cells_per_leg=setup.cells_per_leg,
                                              seed=setup.seed)
        for human in humans:
            rows.append(ResultRow(dp, guidance, human.label))
            tasks += [(setup, cfg, human, i) for i in range(setup.episodes)]
    played = runner(tasks) if runner is not None else ((k, play(t)) for k, t in enumerate(tasks))
    episodes: list[Episode | None] = [None] * len(tasks)
    for done, (k, episode) in enumerate(played, start=1):
        episodes[k] = episode
        if progress is not None:
            progress(done, len(tasks))
    for k, result in enumerate(episodes):
        if result is None:
            raise RuntimeError(f"episode task {k} was never played")
        rows[k // setup.episodes].episodes.append(result)
    return [r.to_dict() for r in rows]
