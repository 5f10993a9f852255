"""``mars eval --set NAME=VALUE``: a planner setting other than the defaults, typed as its PlannerConfig field,
refused word for word when it cannot be one, and played: the results and the JSON's config show it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mars.cli import main
from planner.config import GAME_FIELDS, PlannerConfig, parse_settings
from planner.errors import ConfigError


def test_settings_are_typed_as_their_fields() -> None:
    got = parse_settings(["samples=128", "sample_detonation_cost = 12.5", "count_conditioning=no",
                          "lookahead_shortfall_scale=none", "dtype=float64", "local_radius=8"])
    assert got == {"samples": 128, "sample_detonation_cost": 12.5, "count_conditioning": False,
                   "lookahead_shortfall_scale": None, "dtype": "float64", "local_radius": 8}
    assert type(got["samples"]) is int and type(got["sample_detonation_cost"]) is float
    assert parse_settings(["lookahead_shortfall_scale=0.75"]) == {"lookahead_shortfall_scale": 0.75}
    for text in ("true", "YES", "on", "1"):
        assert parse_settings([f"count_conditioning={text}"]) == {"count_conditioning": True}
    assert parse_settings([]) == {}
    assert PlannerConfig(**parse_settings(["samples=64"])).samples == 64


@pytest.mark.parametrize(("items", "message"), [
    (["samples"], "settings: expected NAME=VALUE, got 'samples'"),
    (["=3"], "settings: expected NAME=VALUE, got '=3'"),
    (["samples=abc"], "samples: must be an integer, got 'abc'"),
    (["samples=2.5"], "samples: must be an integer, got '2.5'"),
    (["gamma=high"], "gamma: must be a number, got 'high'"),
    (["count_conditioning=maybe"], "count_conditioning: must be true or false, got 'maybe'"),
    (["lookahead_shortfall_scale=wide"], "lookahead_shortfall_scale: must be a number, got 'wide'"),
    (["no_such_knob=1"], "no_such_knob: is not a planner setting (PlannerConfig's fields, docs/planner.md)"),
    (["samples=3", "samples=4"], "samples: is given twice"),
    (["sample_pass_risk=-1"], "sample_pass_risk: must be >= 0, got -1.0"),
    (["samples=0"], "samples: must be in [1, 100000], got 0"),
    (["gamma=nan"], "gamma: must be in [0, 1), got nan"),
    (["dtype=float16"], "dtype: must be float32 or float64, got 'float16'"),
])
def test_refused_settings_say_why(items: list[str], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_settings(items)
    assert str(info.value) == message


@pytest.mark.parametrize("name", GAME_FIELDS)
def test_the_fields_of_other_options_are_refused(name: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_settings([f"{name}=1"])
    assert str(info.value) == f"{name}: is set by its own option (--guidance, --drone-planner, --seed, --cells-per-leg)"


GAME = ["eval", "--episodes", "3", "--grid", "6x4", "--targets", "2", "--drone-planner", "lookahead",
        "--human", "compliant", "--no-progress", "--workers", "1"]


def test_a_setting_is_played_and_recorded(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*GAME, "--json", str(tmp_path / "plain.json")]) == 0
    assert "planner settings" not in capsys.readouterr().err
    assert main([*GAME, "--set", "samples=1", "--json", str(tmp_path / "one.json")]) == 0
    assert "planner settings: samples=1" in capsys.readouterr().err
    plain = json.loads((tmp_path / "plain.json").read_text())
    one = json.loads((tmp_path / "one.json").read_text())
    assert plain["config"]["planner_settings"] == {}
    assert one["config"]["planner_settings"] == {"samples": 1}
    # one layout a plan instead of 256 plays these three seeded rounds differently (the same maps and noise)
    assert one["results"][0]["mean_total_moves"] != plain["results"][0]["mean_total_moves"]


@pytest.mark.parametrize(("argv", "line"), [
    (["--set", "samples"], "mars eval: error: --set: expected NAME=VALUE, got 'samples'"),
    (["--set", "seed=4"], ("mars eval: error: --set seed: is set by its own option (--guidance, --drone-planner, "
                           "--seed, --cells-per-leg)")),
    (["--set", "sample_detonation_cost=-5"], "mars eval: error: --set sample_detonation_cost: must be >= 0, got -5.0"),
])
def test_the_cli_refuses_a_bad_setting_before_playing(argv: list[str], line: str, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.json"
    assert main([*GAME, *argv, "--json", str(out)]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == line
    assert not out.exists()
