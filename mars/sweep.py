"""Sweeps (``mars sweep FILE``): a spec of the game, the planners, the people and the parameters to vary; every
combination as a configuration with a stable hash; the tidy table of results (CSV and Parquet).

A spec (YAML or JSON)::

    game: {grid: 9x5, targets: 4, drones: 1, fp: 0.1, fn: 0.01, cells_per_leg: 3, episodes: 20, seed: 0}
    planners: [mars, lawnmower]           # drone planners (planner.config.DRONE_PLANNERS)
    guidance: [mars]                      # the person's recommendation models (planner.config.VARIANTS)
    humans: [compliant, compliant:0.8, greedy]
    vary: {fp: [0.05, 0.1, 0.2], targets: [2, 4]}

One configuration is one game (the ``game`` values with one value of each varied parameter), one drone planner,
one guidance and one person model; its hash is the sha256 of its canonical JSON, and a table row is kept by it.
Every configuration plays the same ``episodes`` maps of the same ``seed`` (paired maps).
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mars.files import read_text
from planner.config import DRONE_PLANNERS, VARIANTS
from planner.errors import PlannerError
from planner.evaluate import EvalSetup
from planner.humans import SimulatedPerson


class SweepError(Exception):
    """A bad spec or an unreadable table: one line for the user."""


#: The game's parameters, their types and defaults (those of ``mars eval``).
GAME_DEFAULTS: dict[str, Any] = {"grid": "9x5", "targets": 4, "drones": 1, "fp": 0.10, "fn": 0.01,
                                 "cells_per_leg": 3, "episodes": 20, "seed": 0, "max_turns": None}
_INT_KEYS = ("targets", "drones", "cells_per_leg", "episodes", "seed", "max_turns")
_FLOAT_KEYS = ("fp", "fn")
#: Varying these would break the pairing of the maps (or is a list at the top level already).
_NOT_VARIED = {"episodes": "every configuration plays the same maps", "seed": "every configuration plays the same maps"}
_TOP_KEYS = ("game", "planners", "guidance", "humans", "vary")
#: The result columns taken from planner.evaluate's result dicts, in table order (episodes is a game column).
RESULT_COLUMNS = ("mean_moves_over_oracle", "moves_over_oracle_ci95", "mean_total_moves",
                  "total_moves_ci95", "mean_oracle_moves", "detonations_per_round", "detonations_ci95",
                  "false_acts_per_round", "false_acts_ci95", "switchbacks_per_round", "switchbacks_ci95",
                  "compliance", "compliance_ci95", "defuse_independent_compliance",
                  "defuse_independent_compliance_ci95", "unfinished")
GAME_COLUMNS = tuple(GAME_DEFAULTS)
COLUMNS = ("config_hash", *GAME_COLUMNS, "drone_planner", "guidance", "human", *RESULT_COLUMNS,
           "wall_s", "played_at")
_STR_COLUMNS = {"config_hash", "grid", "drone_planner", "guidance", "human", "played_at"}
_INT_COLUMNS = {"targets", "drones", "cells_per_leg", "episodes", "seed", "max_turns", "unfinished"}


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _game_value(key: str, value: Any, where: str) -> Any:
    """One game parameter, type-checked and range-checked on its own; returned in canonical form."""
    if key == "grid":
        try:
            cols, rows = (int(v) for v in str(value).lower().split("x"))
        except ValueError:
            raise SweepError(f"{where}: grid must be COLSxROWS, e.g. 9x5, got {value!r}") from None
        if cols < 1 or rows < 1 or cols * rows < 2:
            raise SweepError(f"{where}: grid must have at least 2 cells, got {value!r}")
        return f"{cols}x{rows}"
    if key == "max_turns" and value is None:
        return None
    if key in _INT_KEYS:
        if not _is_int(value):
            raise SweepError(f"{where}: {key} must be an integer, got {value!r}")
        low = {"seed": 0}.get(key, 1)
        if value < low:
            raise SweepError(f"{where}: {key} must be >= {low}, got {value}")
        if key == "drones" and value > 64:
            raise SweepError(f"{where}: drones must be in [1, 64], got {value}")
        if key == "targets" and value > 16:
            raise SweepError(f"{where}: targets must be <= 16 (the exact oracle's limit), got {value}")
        return int(value)
    if not (_is_int(value) or isinstance(value, float)) or not 0.0 <= float(value) < 0.5:
        raise SweepError(f"{where}: {key} must be a number in [0, 0.5), got {value!r}")
    return float(value)


def _listed(spec: Mapping[str, Any], key: str, default: Sequence[str]) -> list[str]:
    value = spec.get(key, list(default))
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise SweepError(f"{key} must be a non-empty list of names, got {value!r}")
    if len(set(value)) != len(value):
        raise SweepError(f"{key}: a value is listed twice in {value!r}")
    return list(value)


@dataclass(frozen=True)
class Config:
    """One configuration: a whole game, a drone planner, a guidance and a person model."""

    game: Mapping[str, Any]
    drone_planner: str
    guidance: str
    human: str

    def canonical(self) -> dict[str, Any]:
        return {"game": dict(sorted(self.game.items())), "drone_planner": self.drone_planner,
                "guidance": self.guidance, "human": self.human}

    @property
    def hash(self) -> str:
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def setup(self) -> EvalSetup:
        cols, rows = (int(v) for v in self.game["grid"].split("x"))
        g = self.game
        return EvalSetup(cols=cols, rows=rows, targets=g["targets"], drones=g["drones"], fp=g["fp"], fn=g["fn"],
                         episodes=g["episodes"], seed=g["seed"], cells_per_leg=g["cells_per_leg"],
                         max_turns=g["max_turns"])


@dataclass(frozen=True)
class Spec:
    """A parsed, validated sweep spec."""

    game: Mapping[str, Any]
    planners: tuple[str, ...]
    guidance: tuple[str, ...]
    humans: tuple[str, ...]
    #: parameter -> its values, in the spec's order
    vary: Mapping[str, tuple[Any, ...]]

    def games(self) -> Iterator[dict[str, Any]]:
        """Every game of the sweep: the base game with one value of each varied parameter."""
        keys = list(self.vary)
        for values in itertools.product(*(self.vary[k] for k in keys)):
            yield {**self.game, **dict(zip(keys, values))}

    def configs(self) -> list[Config]:
        """Every configuration, by game, then guidance, drone planner and person."""
        return [Config(game, dp, g, h) for game in self.games() for g in self.guidance
                for dp in self.planners for h in self.humans]


def _check_game(game: Mapping[str, Any], where: str) -> None:
    """The checks across parameters (targets must fit on the grid)."""
    cols, rows = (int(v) for v in game["grid"].split("x"))
    if not 1 <= game["targets"] < cols * rows:
        raise SweepError(f"{where}: targets must be in [1, {cols * rows - 1}] on a {game['grid']} grid, "
                         f"got {game['targets']}")


def parse_spec(data: Any) -> Spec:
    """Validate a loaded spec (a mapping from YAML or JSON); :class:`SweepError` names the first fault."""
    if not isinstance(data, dict):
        raise SweepError(f"a sweep spec is a mapping of {', '.join(_TOP_KEYS)}, got {type(data).__name__}")
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise SweepError(f"unknown key {unknown[0]!r}; expected one of {', '.join(_TOP_KEYS)}")
    raw_game = data.get("game", {})
    if not isinstance(raw_game, dict):
        raise SweepError(f"game must be a mapping of {', '.join(GAME_DEFAULTS)}, got {raw_game!r}")
    for key in raw_game:
        if key not in GAME_DEFAULTS:
            raise SweepError(f"game: unknown key {key!r}; expected one of {', '.join(GAME_DEFAULTS)}")
    game = {k: _game_value(k, raw_game.get(k, d), "game") for k, d in GAME_DEFAULTS.items()}
    planners = _listed(data, "planners", DRONE_PLANNERS)
    for name in planners:
        if name not in DRONE_PLANNERS:
            raise SweepError(f"planners: unknown {name!r}; expected one of {', '.join(DRONE_PLANNERS)}")
    guidance = _listed(data, "guidance", ("mars",))
    for name in guidance:
        if name not in VARIANTS:
            raise SweepError(f"guidance: unknown {name!r}; expected one of {', '.join(VARIANTS)}")
    humans: list[str] = []
    for text in _listed(data, "humans", ("compliant", "greedy", "random")):
        try:
            label = SimulatedPerson.parse(text).label
        except (PlannerError, ValueError):
            raise SweepError(f"humans: expected compliant[:C] with C in [0, 1], greedy or random, got {text!r}") \
                from None
        if label in humans:
            raise SweepError(f"humans: {text!r} is the same person model as another one listed")
        humans.append(label)
    raw_vary = data.get("vary", {})
    if not isinstance(raw_vary, dict):
        raise SweepError(f"vary must be a mapping of parameter to a list of values, got {raw_vary!r}")
    vary: dict[str, tuple[Any, ...]] = {}
    for key, values in raw_vary.items():
        if key in ("planners", "guidance", "humans"):
            raise SweepError(f"vary: {key} is a list at the top level of the spec, not under vary")
        if key in _NOT_VARIED:
            raise SweepError(f"vary: {key} cannot vary ({_NOT_VARIED[key]}); set it under game")
        if key not in GAME_DEFAULTS:
            raise SweepError(f"vary: unknown parameter {key!r}; expected one of "
                             f"{', '.join(k for k in GAME_DEFAULTS if k not in _NOT_VARIED)}")
        if not isinstance(values, list) or not values:
            raise SweepError(f"vary: {key} must be a non-empty list of values, got {values!r}")
        canonical = [_game_value(key, v, f"vary.{key}") for v in values]
        if len(set(canonical)) != len(canonical):
            raise SweepError(f"vary: {key} lists a value twice in {values!r}")
        vary[key] = tuple(canonical)
    spec = Spec(game=game, planners=tuple(planners), guidance=tuple(guidance), humans=tuple(humans), vary=vary)
    for g in spec.games():
        _check_game(g, "game" if not vary else "vary")
    return spec


def load_spec(path: Path) -> Spec:
    """Read and validate a spec file: JSON if it ends in ``.json``, YAML otherwise."""
    import yaml

    text = read_text(path, SweepError)
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except json.JSONDecodeError as exc:
        raise SweepError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise SweepError(f"{path}: not valid YAML{at}") from None
    return parse_spec(data)


def make_row(config: Config, result: Mapping[str, Any], *, wall_s: float, played_at: str) -> dict[str, Any]:
    """One table row: the configuration's hash and values, the results, the time it took."""
    row: dict[str, Any] = {"config_hash": config.hash, **config.game, "drone_planner": config.drone_planner,
                           "guidance": config.guidance, "human": config.human}
    row.update({k: result[k] for k in RESULT_COLUMNS})
    row.update(wall_s=round(wall_s, 4), played_at=played_at)
    return row


def _schema() -> Any:
    import pyarrow as pa

    def kind(name: str) -> Any:
        if name in _STR_COLUMNS:
            return pa.string()
        return pa.int64() if name in _INT_COLUMNS else pa.float64()

    return pa.schema([(name, kind(name)) for name in COLUMNS])


def write_table(rows: Sequence[Mapping[str, Any]], out: Path) -> tuple[Path, Path]:
    """Write ``out/sweep.parquet`` and ``out/sweep.csv`` (the same rows and columns; floats round-trip)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out.mkdir(parents=True, exist_ok=True)
    parquet, csv_path = out / "sweep.parquet", out / "sweep.csv"
    table = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows], schema=_schema())
    pq.write_table(table, parquet)
    with csv_path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        for r in rows:
            writer.writerow(["" if r.get(c) is None else repr(r[c]) if isinstance(r[c], float) else r[c]
                             for c in COLUMNS])
    return parquet, csv_path


def read_table(out: Path) -> list[dict[str, Any]]:
    """The rows of an earlier run in ``out`` (none if there is no table yet)."""
    path = out / "sweep.parquet"
    if not path.exists():
        return []
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise SweepError(f"cannot read the earlier table {path}: {exc}") from None
    if rows and "config_hash" not in rows[0]:
        raise SweepError(f"{path} is not a mars sweep table (no config_hash column)")
    return rows


def read_csv(path: Path) -> list[dict[str, Any]]:
    """The CSV table back with the Parquet table's types (for checking that both agree)."""
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))

    def value(name: str, text: str) -> Any:
        if text == "":
            return None
        if name in _STR_COLUMNS:
            return text
        return int(text) if name in _INT_COLUMNS else float(text)

    return [{k: value(k, v) for k, v in r.items()} for r in rows]


def finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)
