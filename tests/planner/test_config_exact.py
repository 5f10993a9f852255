"""The planner's configuration: every refusal word for word (the API and `mars` pass them on as they are), each
bound accepted exactly at its edge, the drones each person planner flies with, copies and the field list."""

from __future__ import annotations

import dataclasses
import math

import pytest

from planner.config import DEFAULT_DRONES, DRONE_PLANNERS, VARIANTS, PlannerConfig, parse_settings
from planner.errors import ConfigError


@pytest.mark.parametrize(("changes", "field", "message"), [
    ({"variant": "paper"}, "variant", "must be one of mars, mars-paper, hindsight, got 'paper'"),
    ({"drone_planner": "spiral"}, "drone_planner",
     "must be one of mars, mars-paper, lookahead, lawnmower, random, greedy, none, got 'spiral'"),
    ({"cells_per_leg": 0}, "cells_per_leg", "must be >= 1, got 0"),
    ({"gamma": 1.0}, "gamma", "must be in [0, 1), got 1.0"),
    ({"gamma": -0.01}, "gamma", "must be in [0, 1), got -0.01"),
    ({"human_gamma": 1.0}, "human_gamma", "must be in [0, 1), got 1.0"),
    ({"leg_gamma": 1.5}, "leg_gamma", "must be in [0, 1), got 1.5"),
    ({"leg_gamma": math.nan}, "leg_gamma", "must be in [0, 1), got nan"),
    ({"gamma": math.inf}, "gamma", "must be in [0, 1), got inf"),
    ({"tol": 0.0}, "tol", "must be positive, got 0.0"),
    ({"tol": -1e-6}, "tol", "must be positive, got -1e-06"),
    ({"dtype": "float16"}, "dtype", "must be float32 or float64, got 'float16'"),
    ({"solver": "newton"}, "solver", "must be policy or value, got 'newton'"),
    ({"robot_alpha": math.inf}, "robot_alpha", "must be finite, got inf"),
    ({"detonation_cost": -math.inf}, "detonation_cost", "must be finite, got -inf"),
    ({"step_cost": math.nan}, "step_cost", "must be finite, got nan"),
    ({"tol": math.inf}, "tol", "must be finite, got inf"),
    ({"samples": 0}, "samples", "must be in [1, 100000], got 0"),
    ({"samples": 100_001}, "samples", "must be in [1, 100000], got 100001"),
    ({"sample_detonation_cost": -0.5}, "sample_detonation_cost", "must be >= 0, got -0.5"),
    ({"sample_pass_risk": -1.0}, "sample_pass_risk", "must be >= 0, got -1.0"),
    ({"lookahead_gamma": 1.0}, "lookahead_gamma", "must be in [0, 1), got 1.0"),
    ({"lookahead_gamma": -0.1}, "lookahead_gamma", "must be in [0, 1), got -0.1"),
    ({"hysteresis_margin": -0.5}, "hysteresis_margin", "must be >= 0, got -0.5"),
    ({"sample_hysteresis_margin": -0.1}, "sample_hysteresis_margin", "must be >= 0, got -0.1"),
    ({"sample_hysteresis_se": -1.0}, "sample_hysteresis_se", "must be >= 0, got -1.0"),
    ({"sample_hysteresis_steps": -1}, "sample_hysteresis_steps", "must be >= 0, got -1"),
    ({"sample_hysteresis_unlikely": -2.0}, "sample_hysteresis_unlikely", "must be >= 0, got -2.0"),
    ({"sample_unlikely_share": -0.05}, "sample_unlikely_share", "must be >= 0, got -0.05"),
    ({"sample_explore_above_cells": -1}, "sample_explore_above_cells", "must be >= 0, got -1"),
    ({"sample_explore_discount": 0.0}, "sample_explore_discount", "must be in (0, 1), got 0.0"),
    ({"sample_explore_discount": 1.0}, "sample_explore_discount", "must be in (0, 1), got 1.0"),
    ({"sample_shortfall_detonation": -0.5}, "sample_shortfall_detonation", "must be >= 0, got -0.5"),
    ({"lookahead_risk_weight": -2.0}, "lookahead_risk_weight", "must be >= 0, got -2.0"),
    ({"lookahead_recheck_weight": -1.0}, "lookahead_recheck_weight", "must be >= 0, got -1.0"),
    ({"lookahead_recheck_missing": -0.25}, "lookahead_recheck_missing", "must be >= 0, got -0.25"),
    ({"lookahead_shortfall_scale": 0.0}, "lookahead_shortfall_scale", "must be positive, got 0.0"),
    ({"lookahead_shortfall_scale": -1.0}, "lookahead_shortfall_scale", "must be positive, got -1.0"),
    ({"lookahead_shortfall_scale": math.inf}, "lookahead_shortfall_scale", "must be finite, got inf"),
])
def test_a_bad_setting_is_refused_naming_it_word_for_word(changes: dict[str, object], field: str,
                                                          message: str) -> None:
    with pytest.raises(ConfigError) as err:
        PlannerConfig(**changes)  # type: ignore[arg-type]
    assert err.value.field == field and str(err.value) == f"{field}: {message}"
    with pytest.raises(ConfigError) as err:
        PlannerConfig().with_(**changes)
    assert str(err.value) == f"{field}: {message}"


@pytest.mark.parametrize("changes", [
    {"cells_per_leg": 1},
    {"gamma": 0.0, "human_gamma": 0.0, "leg_gamma": 0.0},
    {"gamma": 0.999, "human_gamma": 0.999999, "leg_gamma": math.nextafter(1.0, 0.0)},
    {"tol": 5e-324},
    {"dtype": "float64", "solver": "value"},
    {"samples": 1},
    {"samples": 100_000},
    {"sample_detonation_cost": 0.0, "sample_pass_risk": 0.0},
    {"lookahead_gamma": 0.0},
    {"lookahead_gamma": math.nextafter(1.0, 0.0)},
    {"hysteresis_margin": 0.0, "sample_hysteresis_margin": 0.0, "sample_hysteresis_se": 0.0,
     "sample_hysteresis_steps": 0, "sample_hysteresis_unlikely": 0.0, "sample_unlikely_share": 0.0},
    {"robot_beta": -1e308, "human_alpha": 1e308},
    {"sample_explore_above_cells": 0, "sample_shortfall_detonation": 0.0, "lookahead_risk_weight": 0.0,
     "lookahead_recheck_weight": 0.0, "lookahead_recheck_missing": 0.0},
    {"sample_explore_discount": 5e-324},
    {"sample_explore_discount": math.nextafter(1.0, 0.0)},
    {"lookahead_shortfall_scale": 5e-324},
    {"lookahead_shortfall_scale": None},
    *({"variant": v} for v in VARIANTS),
    *({"drone_planner": d} for d in DRONE_PLANNERS),
])
def test_each_bound_is_accepted_at_its_edge(changes: dict[str, object]) -> None:
    cfg = PlannerConfig(**changes)  # type: ignore[arg-type]
    assert all(getattr(cfg, k) == v for k, v in changes.items())


def test_each_person_planner_flies_its_own_drones_unless_told() -> None:
    assert DEFAULT_DRONES == {"mars": "mars", "mars-paper": "mars-paper", "hindsight": "lookahead"}
    for variant, drones in DEFAULT_DRONES.items():
        assert PlannerConfig(variant=variant).drones == drones  # type: ignore[arg-type]
        assert PlannerConfig(variant=variant, drone_planner="greedy").drones == "greedy"  # type: ignore[arg-type]
    assert PlannerConfig(variant="hindsight", drone_planner="mars").drones == "mars"


def test_a_copy_changes_only_what_it_is_told() -> None:
    base = PlannerConfig(samples=17, variant="hindsight")
    copy = base.with_(cells_per_leg=5, seed=3)
    assert (copy.cells_per_leg, copy.seed, copy.samples, copy.variant) == (5, 3, 17, "hindsight")
    assert base.cells_per_leg == 3 and base.seed == 0
    assert base.with_() == base


def test_the_settings_as_a_dict_name_every_field_with_its_value() -> None:
    cfg = PlannerConfig(variant="mars-paper", seed=4, tol=1e-8)
    d = cfg.to_dict()
    assert list(d) == [f.name for f in dataclasses.fields(PlannerConfig)]
    assert d == {f.name: getattr(cfg, f.name) for f in dataclasses.fields(PlannerConfig)}
    assert (d["variant"], d["seed"], d["tol"], d["drone_planner"]) == ("mars-paper", 4, 1e-8, None)
    assert PlannerConfig(**d) == cfg


def test_a_setting_given_as_text_splits_at_its_first_equals_sign() -> None:
    # everything after the first "=" is the value: a value holding "=" is refused as that value, naming the field
    with pytest.raises(ConfigError) as err:
        parse_settings(["samples=1=2"])
    assert str(err.value) == "samples: must be an integer, got '1=2'"
    with pytest.raises(ConfigError) as err:
        parse_settings(["dtype==float64"])
    assert str(err.value) == "dtype: must be float32 or float64, got '=float64'"
    assert parse_settings([" gamma = 0.5 "]) == {"gamma": 0.5}
