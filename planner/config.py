"""Hyper-parameters of the planner (see docs/planner.md for the measurements that chose the defaults)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

from planner.errors import ConfigError

Variant = Literal["mars", "mars-paper", "hindsight"]
#: Person planners: the paper's MDP (``mars-paper``), the tuned MDP (``mars``), belief sampling (``hindsight``).
VARIANTS: tuple[str, ...] = ("mars", "mars-paper", "hindsight")
#: Drone planners: the two MDP variants, the look-ahead leg search and the baselines.
DRONE_PLANNERS: tuple[str, ...] = ("mars", "mars-paper", "lookahead", "lawnmower", "random", "greedy", "none")
#: Each person planner's own drone planner (used when ``drone_planner`` is None).
DEFAULT_DRONES: dict[str, str] = {"mars": "mars", "mars-paper": "mars-paper", "hindsight": "lookahead"}
#: The fields ``mars eval`` sets from options of their own (``--guidance``, ``--drone-planner``, ``--seed``,
#: ``--cells-per-leg``), which :func:`parse_settings` refuses.
GAME_FIELDS: tuple[str, ...] = ("variant", "drone_planner", "seed", "cells_per_leg")


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """Everything :func:`planner.plan_step` needs besides the state.

    ``variant``: ``"mars-paper"`` is eqs. 1-5 of the paper as written; ``"mars"`` keeps their structure (a robot
    MDP over the PMF, a person MDP with a rollout to the first act) with the changes of docs/planner.md;
    ``"hindsight"`` samples target layouts from the belief and recommends the action of least mean cost over
    them (planner/hindsight.py), with the ``"lookahead"`` drones (planner/lookahead.py).
    """

    variant: Variant = "mars"
    #: The drones' planner; ``None`` = the same as ``variant``. Baselines: lawnmower, random, greedy, none.
    drone_planner: str | None = None
    #: Seed of the random-walk baseline (``plan_step`` stays a pure function of its inputs).
    seed: int = 0
    cells_per_leg: int = 3
    gamma: float = 0.95
    human_gamma: float = 0.95
    #: policy iteration: evaluation tolerance; value iteration: stop when no value moves by more than this
    tol: float = 1e-6
    dtype: Literal["float32", "float64"] = "float32"
    solver: Literal["policy", "value"] = "policy"
    #: value iteration only: stop once the greedy policy is the same this many checks in a row (0: values only)
    policy_stop: int = 0
    # -- eq. 1 (robot): alpha (0.5 - |0.5 - pmf(s')|) + beta * sum of distances - 1
    robot_alpha: float = 5.0
    robot_beta: float = -0.05
    # -- eqs. 2-5 (person): penalty = 1 - alpha * goals_left; beta = cost of leaving a goal / reward of acting on one
    human_alpha: float = 0.0
    human_beta: float = 10.0
    # -- "mars" only: the person's MDP with detonation cost and act reward apart, a constant step cost
    detonation_cost: float = 50.0
    act_reward: float = 40.0
    false_act_cost: float = 0.0
    human_stages: int = 3
    #: "mars" only: the person never steps off an unresolved cell above this probability without acting on it
    #: (1.0 disables the rule)
    safe_leave_p: float = 0.05
    step_cost: float = 1.0
    explore_weight: float = 0.0
    #: "mars" only: when the number of targets is known, plan on the PMF held to it (planner/count.py)
    count_conditioning: bool = True
    # -- "mars" only: the drone's leg search
    leg_gamma: float = 0.8
    near_person_weight: float = 16.0
    near_person_scale: float = 1.5
    route_weight: float = 0.5
    near_goal_weight: float = 0.0
    hole_weight: float = 0.0
    #: with at most ``endgame_goals`` targets left, the drone's reward is also weighted by
    #: ``1 + endgame_far_weight * distance to the person / (rows + cols - 2)``
    endgame_goals: int = 0
    endgame_far_weight: float = 0.0
    #: large grids (more than ``local_above_cells`` cells): each drone solves its MDP on a window of this many
    #: cells around it (0: always the whole grid)
    # -- "hindsight" (person) and "lookahead" (drones)
    #: target layouts drawn per plan (fewer when many targets make the tour tables large)
    samples: int = 256
    #: actions a detonation costs in the layouts' walks
    sample_detonation_cost: float = 20.0
    #: actions charged, in the layouts without a target there, for stepping onto a cell likely enough that the
    #: person must act on it before leaving (a wasted act)
    sample_enter_cost: float = 0.0
    #: weight of the detonation risk of passing over a cell: a move onto an unresolved cell with a target in
    #: fewer than ``1 / sample_detonation_cost`` of the layouts (one the person would leave without acting) is
    #: charged this times ``sample_detonation_cost`` in the layouts with a target there (0: the clairvoyant walk,
    #: which acts there exactly in those layouts)
    sample_pass_risk: float = 1.0
    #: hysteresis of the ``"hindsight"`` route: the previous route is kept unless the new one costs less, in the
    #: same layouts, by ``sample_hysteresis_margin`` actions plus ``sample_hysteresis_se`` standard errors of the
    #: paired difference; both routes priced over their first ``sample_hysteresis_steps`` actions, each followed
    #: by the best walk on in every layout (0: the whole routes)
    sample_hysteresis_margin: float = 0.1
    sample_hysteresis_se: float = 0.0
    sample_hysteresis_steps: int = 1
    #: a stronger hysteresis while no act cell is likely: when neither route's act cell has a target in
    #: ``sample_unlikely_share`` of the layouts or more (exploring: on a large grid few cells have been read, and
    #: the route's act cell is whichever nearly empty cell the layouts' walks pass first), the margin is at least
    #: ``sample_hysteresis_unlikely`` actions (0: no stronger margin; 1 helped on 32 x 32 grids and changed
    #: nothing measurable on the study game, docs/planner.md, but is not the default)
    sample_hysteresis_unlikely: float = 0.0
    sample_unlikely_share: float = 0.05
    # -- helper "scale" (issue #12, 32 x 32): exploring on large grids
    #: on grids of more than this many cells (0: never), while the least-cost route's act cell has a target in
    #: fewer than ``sample_unlikely_share`` of the layouts, the route walks instead to the unresolved cell other
    #: than the person's own with the best ``p * sample_explore_discount ** distance`` (the greedy person's rule:
    #: toward the drones' present readings, where the next readings decide), acting there only if the layouts
    #: then say so; the route is kept while its cell scores within one step's discount of the best
    sample_explore_above_cells: int = 0
    sample_explore_discount: float = 0.9
    #: on grids of more than this many cells (0: never), the look-ahead drones weigh the cells of the person's
    #: recommended route by ``lookahead_route_weight_large`` instead of ``route_weight``: on a large grid the
    #: near-person weight (``near_person_scale`` cells) covers only the route's first steps, and a reading further
    #: along it tells the person whether the walk there is worth it before they make it. With
    #: ``sample_bank_above_cells`` the default since session 9 (32 x 32: docs/planner.md, "Results at scale")
    lookahead_route_above_cells: int = 16 * 16
    lookahead_route_weight_large: float = 2.0
    #: on grids of more cells than this (0: never), while a cell has a target in ``sample_bank_share`` of the
    #: layouts or more and the layouts' route walks on to act on a less likely one, the route walks to the likely
    #: cell with the best ``share * sample_explore_discount ** distance`` and acts there first (banks a found
    #: target): the layouts' clairvoyant walks put a found target wherever their order through the sampled ones
    #: passes it, and on a large grid those are mostly faint cells nobody has read
    sample_bank_above_cells: int = 16 * 16
    sample_bank_share: float = 0.5
    #: the look-ahead drone's discount of its second leg (squared for the third)
    lookahead_gamma: float = 0.8
    #: weight of the discounted best cell anywhere at the end of the second leg
    lookahead_tail: float = 1.0
    # -- helper "fnrecover": recovering from a sensor false negative on a target (study game; docs/planner.md
    #    "Recovering from a false negative"); all off by default
    #: with a known count, ``sample_detonation_cost`` is multiplied by ``1 + this x missing``, ``missing`` the
    #: targets the count puts on cells read absent (:func:`planner.count.missing_mass`; 0: never)
    sample_shortfall_detonation: float = 0.0
    #: the look-ahead drones' extra value, per action of detonation risk, of reading a cell the person's route
    #: leaves without acting on it (``sample_detonation_cost x p`` there, ``p`` held to a known count; 0: none)
    lookahead_risk_weight: float = 0.0
    #: with a known count, while it puts half a target or more on cells read absent, the look-ahead drones'
    #: ``near_person_scale`` (None: unchanged)
    lookahead_shortfall_scale: float | None = None
    #: helper "fn" (session 9): like ``lookahead_risk_weight`` but only on the cells the route leaves that the
    #: sensor read absent (own probability under :data:`planner.count.ABSENT_P`: where a missed target hides);
    #: the unread cells on the route are left to the reading's value (0: none)
    lookahead_recheck_weight: float = 0.0
    #: the recheck value applies only while a known count puts at least this many of the targets left on cells
    #: read absent (:func:`planner.count.missing_mass`; 0: always, also with an unknown count)
    lookahead_recheck_missing: float = 0.0
    local_radius: int = 64
    local_above_cells: int = 128 * 128
    # -- guidance: hysteresis and alerts
    hysteresis_margin: float = 0.5
    likely_target_p: float = 0.8
    confident_p: float = 0.8
    drop_to_p: float = 0.5
    change_threshold: float = 0.05
    max_explained_changes: int = 5
    max_rollout: int = 0  # 0: rows * cols

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ConfigError("variant", f"must be one of {', '.join(VARIANTS)}, got {self.variant!r}")
        if self.drone_planner is not None and self.drone_planner not in DRONE_PLANNERS:
            raise ConfigError("drone_planner", f"must be one of {', '.join(DRONE_PLANNERS)}, got {self.drone_planner!r}")
        if self.cells_per_leg < 1:
            raise ConfigError("cells_per_leg", f"must be >= 1, got {self.cells_per_leg}")
        for name in ("gamma", "human_gamma", "leg_gamma"):
            g = getattr(self, name)
            if not (math.isfinite(g) and 0.0 <= g < 1.0):
                raise ConfigError(name, f"must be in [0, 1), got {g}")
        if not self.tol > 0:
            raise ConfigError("tol", f"must be positive, got {self.tol}")
        if self.dtype not in ("float32", "float64"):
            raise ConfigError("dtype", f"must be float32 or float64, got {self.dtype!r}")
        if self.solver not in ("policy", "value"):
            raise ConfigError("solver", f"must be policy or value, got {self.solver!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f.name, f"must be finite, got {v}")
        if not 1 <= self.samples <= 100_000:
            raise ConfigError("samples", f"must be in [1, 100000], got {self.samples}")
        for name in ("sample_detonation_cost", "sample_pass_risk", "sample_shortfall_detonation",
                     "lookahead_risk_weight", "lookahead_recheck_weight", "lookahead_recheck_missing"):
            if getattr(self, name) < 0:
                raise ConfigError(name, f"must be >= 0, got {getattr(self, name)}")
        if not 0.0 < self.sample_bank_share <= 1.0:
            raise ConfigError("sample_bank_share", f"must be in (0, 1], got {self.sample_bank_share}")
        for name in ("lookahead_route_above_cells", "lookahead_route_weight_large", "sample_bank_above_cells"):
            if getattr(self, name) < 0:
                raise ConfigError(name, f"must be >= 0, got {getattr(self, name)}")
        if self.sample_explore_above_cells < 0:
            raise ConfigError("sample_explore_above_cells", f"must be >= 0, got {self.sample_explore_above_cells}")
        if not 0.0 < self.sample_explore_discount < 1.0:
            raise ConfigError("sample_explore_discount", f"must be in (0, 1), got {self.sample_explore_discount}")
        if not 0.0 <= self.lookahead_gamma < 1.0:
            raise ConfigError("lookahead_gamma", f"must be in [0, 1), got {self.lookahead_gamma}")
        for name in ("hysteresis_margin", "sample_hysteresis_margin", "sample_hysteresis_se",
                     "sample_hysteresis_steps", "sample_hysteresis_unlikely", "sample_unlikely_share"):
            if getattr(self, name) < 0:
                raise ConfigError(name, f"must be >= 0, got {getattr(self, name)}")
        if self.lookahead_shortfall_scale is not None and not self.lookahead_shortfall_scale > 0:
            raise ConfigError("lookahead_shortfall_scale", f"must be positive, got {self.lookahead_shortfall_scale}")

    @property
    def drones(self) -> str:
        """The effective drone planner."""
        return self.drone_planner or DEFAULT_DRONES[self.variant]

    def with_(self, **changes: Any) -> PlannerConfig:
        """A copy with ``changes`` (validated)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _setting(name: str, kind: str, text: str) -> Any:
    """``text`` as the value of the field ``name`` whose annotation is ``kind``."""
    if kind == "bool":
        if text.lower() in _TRUE + _FALSE:
            return text.lower() in _TRUE
        raise ConfigError(name, f"must be true or false, got {text!r}")
    if kind.endswith("| None") and text.lower() == "none":
        return None
    base = kind.removesuffix("| None").strip()
    try:
        if base == "int":
            return int(text)
        if base == "float":
            return float(text)
    except ValueError:
        raise ConfigError(name, f"must be a{'n integer' if base == 'int' else ' number'}, got {text!r}") from None
    return text  # the string choices (dtype, solver): __post_init__ checks them


def parse_settings(items: Sequence[str]) -> dict[str, Any]:
    """``NAME=VALUE`` texts (``mars eval --set``) as :class:`PlannerConfig` field values, each typed as its field,
    checked together as one config. Refused: a text without ``=``, an unknown name, a name given twice, the
    :data:`GAME_FIELDS` and a value the config refuses."""
    kinds = {f.name: str(f.type) for f in fields(PlannerConfig)}
    settings: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ConfigError("settings", f"expected NAME=VALUE, got {item!r}")
        if name in GAME_FIELDS:
            raise ConfigError(name, "is set by its own option (--guidance, --drone-planner, --seed, --cells-per-leg)")
        if name not in kinds:
            raise ConfigError(name, "is not a planner setting (PlannerConfig's fields, docs/planner.md)")
        if name in settings:
            raise ConfigError(name, "is given twice")
        settings[name] = _setting(name, kinds[name], text.strip())
    PlannerConfig(**settings)  # refuses the values the config refuses, e.g. a negative cost
    return settings
