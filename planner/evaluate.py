"""Monte Carlo evaluation of drone planners and person models in the study's turn pacing (paper 5.3).

Each round is played by the one turn of :mod:`planner.turns` (Algorithm 1) and the action rules of
:mod:`mission.rules`, the same functions the service plays; the measures come from
:func:`mission.compute_metrics` on the round's log.

Maps are paired: episode ``i`` uses the same targets and the same sensor noise for every configuration (seeded
by ``(seed, i)``), or the ``i``-th of the given maps.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mission.area import SearchArea
from mission.config import MissionConfig
from mission.environment import Environment
from mission.errors import SpecError
from mission.events import Event, MissionCreated
from mission.grid import GridSpec
from mission.metrics import compute_metrics
from mission.rules import person_action
from mission.scenario import Scenario, default_starts
from mission.sensor import SensorModel
from mission.state import initial_state
from planner.config import PlannerConfig
from planner.errors import ConfigError
from planner.humans import SimulatedPerson
from planner.oracle import oracle_moves
from planner.turns import drone_turn, fold

Cell = tuple[int, int]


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


def run_episode(scenario: Scenario, config: PlannerConfig, human: SimulatedPerson, rng: np.random.Generator, *,
                max_turns: int | None = None, log: list[Event] | None = None) -> Episode:
    """One round on ``scenario``, played by the turn of :mod:`planner.turns` and the rules of :mod:`mission.rules`.

    The sensor noise comes from the scenario's environment (its ``noise_seed``), ``rng`` drives the person's
    random choices. ``log``, when given, receives every event of the round in order (as a store would).
    """
    mc = MissionConfig.for_scenario("eval", scenario, cells_per_leg=config.cells_per_leg, guidance=config.variant,
                                    drone_planner=config.drones)  # the log names the planners that played it
    environment = Environment.of_mission(mc.mission_id, scenario)
    walls = mc.walls if mc.area is not None else None
    created = MissionCreated(t_s=0.0, config=mc)
    events: list[Event] = [created] if log is None else log
    if log is not None:
        log.append(created)
    t = 1.0
    turn = drone_turn(initial_state(created), None, config, environment, t_s=t)
    events.extend(turn.events)
    state = turn.state
    for _ in range(max_turns or 20 * scenario.grid.n_cells):
        actions = turn.guidance.guidance.actions
        recommended = actions[0] if actions else None
        assert state.person is not None
        action = human.choose(state.belief.pmf(), state.belief.resolved, state.person, recommended, rng,
                              walls=walls)
        t += 1.0
        acted = person_action(state, action, t_s=t, recommended=recommended, environment=environment)
        state = fold(state, acted)
        events.extend(acted)
        if state.ended:
            break
        turn = drone_turn(state, turn.guidance.memory, config, environment, new_events=acted, t_s=t)
        events.extend(turn.events)
        state = turn.state
    m = compute_metrics(events)
    return Episode(
        total_moves=m.total_moves,
        oracle_moves=environment.score(lambda start, targets: oracle_moves(start, targets, walls=walls)),
        detonations=m.detonations, false_acts=m.false_acts, compliance=m.compliance_rate,
        defuse_independent_compliance=m.defuse_independent_compliance_rate,
        switchbacks=turn.guidance.guidance.switchbacks, finished=state.ended,
    )


def episode_noise_seed(seed: int, episode: int) -> int:
    """The sensor-noise seed of map ``episode`` of an evaluation seeded ``seed``."""
    return int(np.random.SeedSequence([seed, episode, 2]).generate_state(1, np.uint64)[0])


def person_rng(seed: int, episode: int) -> np.random.Generator:
    """The generator of the simulated person's random choices on map ``episode``."""
    return np.random.default_rng([seed, episode, 1])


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
    maps: tuple[MapSpec, ...] = ()  # given maps (``mars eval --maps``): then ``episodes`` is their number

    def to_dict(self) -> dict[str, Any]:
        out = {"grid": f"{self.cols}x{self.rows}", "targets": self.targets, "drones": self.drones, "fp": self.fp,
               "fn": self.fn, "episodes": self.n_episodes, "seed": self.seed, "cells_per_leg": self.cells_per_leg,
               "maps": len(self.maps) or None}
        if self.area is not None:
            g = self.area.grid
            out["grid"] = f"{g.cols}x{g.rows}"
            out["open_cells"] = int(self.area.walkable.sum())
            out["area_m2"] = round(self.area.spec.area_m2, 1)
        return out

    @property
    def n_episodes(self) -> int:
        return len(self.maps) if self.maps else self.episodes

    @property
    def grid(self) -> GridSpec:
        if self.area is not None:
            return self.area.grid
        return GridSpec(rows=self.rows, cols=self.cols, cell_size_m=4.0, origin_lat_deg=47.397742,
                        origin_lon_deg=8.545594)

    def scenario(self, i: int) -> Scenario:
        """Map ``i``: the ``i``-th given map, else targets placed at random from ``(seed, i)``."""
        sensor = SensorModel(self.fp, self.fn)
        noise = episode_noise_seed(self.seed, i)
        if self.maps:
            spec = self.maps[i]
            person, drones = default_starts(self.grid, self.drones, self.area)
            return Scenario(grid=self.grid, targets=spec.targets, sensor=sensor,
                            person_start=spec.person_start or person, drone_starts=spec.drone_starts or drones,
                            area=self.area, noise_seed=noise)
        scenario = Scenario.random(self.grid, self.targets, np.random.default_rng([self.seed, i]), sensor=sensor,
                                   n_drones=self.drones, area=self.area)
        return dataclasses.replace(scenario, noise_seed=noise)


@dataclass(frozen=True, slots=True)
class MapSpec:
    """One given map: target cells, and optionally the person's and the drones' starts."""

    targets: tuple[Cell, ...]
    person_start: Cell | None = None
    drone_starts: tuple[Cell, ...] | None = None


def parse_maps(lines: Sequence[str], grid: GridSpec, *, area: SearchArea | None = None,
               where: str = "maps") -> tuple[MapSpec, ...]:
    """JSON Lines maps, one a line: ``{"targets": [[row, col], ...]}`` with optional ``person_start``
    ``[row, col]`` and ``drone_starts`` ``[[row, col], ...]``, on ``grid`` (and on ``area``'s open cells, every
    target reachable from the person's start). Blank lines are skipped; raises :class:`ConfigError` naming the
    line of the first bad map."""
    out: list[MapSpec] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            data = json.loads(line)
            if not isinstance(data, dict) or "targets" not in data:
                raise ValueError('expected an object with "targets"')
            unknown = set(data) - {"targets", "person_start", "drone_starts"}
            if unknown:
                raise ValueError(f"unknown keys {sorted(unknown)}")
            drones = data.get("drone_starts")
            spec = MapSpec(targets=tuple(_pair(t) for t in data["targets"]),
                           person_start=_pair(data["person_start"]) if data.get("person_start") is not None else None,
                           drone_starts=tuple(_pair(d) for d in drones) if drones is not None else None)
            if not spec.targets:
                raise ValueError("a map needs at least one target")
            person, starts = default_starts(grid, len(spec.drone_starts or ()) or 1, area)
            Scenario(grid=grid, targets=spec.targets, person_start=spec.person_start or person,
                     drone_starts=spec.drone_starts or starts, area=area).check_reachable()  # the cells, the area
        except (ValueError, TypeError, SpecError) as exc:
            raise ConfigError(where, f"line {number}: {exc}") from None
        out.append(spec)
    if not out:
        raise ConfigError(where, "no maps in the file")
    return tuple(out)


def _pair(value: Any) -> Cell:
    if not isinstance(value, list | tuple) or len(value) != 2 or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in value):
        raise ValueError(f"expected a [row, col] pair of integers, got {value!r}")
    return (int(value[0]), int(value[1]))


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
EpisodeTask = tuple[EvalSetup, PlannerConfig, SimulatedPerson, int]
#: Plays tasks and yields ``(index into the task list, Episode)`` as each finishes, in any order (a process
#: pool or a Dask cluster: ``mars eval --workers``); ``None`` plays them here, one after the other.
Runner = Callable[[Sequence[EpisodeTask]], Iterable[tuple[int, Episode]]]


def play(task: EpisodeTask) -> Episode:
    """One task: map ``i`` of ``setup``, its noise and its person seeded by ``(setup.seed, i)`` only, so an episode's result
    does not depend on where, when or beside what it runs."""
    setup, cfg, human, i = task
    return run_episode(setup.scenario(i), cfg, human, person_rng(setup.seed, i),
                       max_turns=setup.max_turns)


def evaluate(setup: EvalSetup, drone_planners: Sequence[str], humans: Sequence[SimulatedPerson], *,
             guidance: str = "mars", base: PlannerConfig | None = None,
             progress: Callable[[int, int], None] | None = None, runner: Runner | None = None) -> list[dict[str, Any]]:
    """Run every (drone planner, person) pair on the same ``setup.n_episodes`` maps; one result dict per pair.
    ``runner`` plays the episodes elsewhere (see :data:`Runner`); the results are the same for any runner."""
    rows: list[ResultRow] = []
    tasks: list[EpisodeTask] = []
    for dp in drone_planners:
        cfg = (base or PlannerConfig()).with_(variant=guidance, drone_planner=dp, cells_per_leg=setup.cells_per_leg,
                                              seed=setup.seed)
        for human in humans:
            rows.append(ResultRow(dp, guidance, human.label))
            tasks += [(setup, cfg, human, i) for i in range(setup.n_episodes)]
    played = runner(tasks) if runner is not None else ((k, play(t)) for k, t in enumerate(tasks))
    episodes: list[Episode | None] = [None] * len(tasks)
    for done, (k, episode) in enumerate(played, start=1):
        episodes[k] = episode
        if progress is not None:
            progress(done, len(tasks))
    for k, result in enumerate(episodes):
        if result is None:
            raise RuntimeError(f"episode task {k} was never played")
        rows[k // setup.n_episodes].episodes.append(result)
    return [r.to_dict() for r in rows]
