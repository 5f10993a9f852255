"""``mars bench served --guidance``: every named person planner plays the same maps by the evaluator and over
HTTP, and the planners are compared map by map."""

from __future__ import annotations

from pathlib import Path

import pytest

from mars.cli import main
from tests.bench.checks import rows_by_figure, run_bench


def test_two_planners_play_the_same_maps_both_ways(tmp_path: Path) -> None:
    result = run_bench("served", ["--maps", "2", "--seed", "3", "--guidance", "mars,hindsight"], tmp_path)
    assert [(p["guidance"], p["drones"]) for p in result["planners"]] == [("mars", "mars"),
                                                                          ("hindsight", "lookahead")]
    rows = rows_by_figure(result)
    for name in ("mars+mars", "hindsight+lookahead"):
        same = rows[f"{name}: rounds identical event for event"]
        assert same["value"] == 2 and same["met"] is True
        served = rows[f"{name}: moves / oracle served over HTTP (2 maps, compliant:1)"]
        assert served["value"] == served["baseline_value"] >= 1.0
    diff = rows["hindsight+lookahead minus mars+mars: moves / oracle served, paired by map"]
    hs, mars = (rows[f"{n}: moves / oracle served over HTTP (2 maps, compliant:1)"]["value"]
                for n in ("hindsight+lookahead", "mars+mars"))
    assert diff["value"] == pytest.approx(hs - mars)


def test_an_unknown_guidance_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "served", "--guidance", "mars,nope"])
    assert exc.value.code == 2
    assert "expected a comma list of mars, mars-paper, hindsight, got 'mars,nope'" in capsys.readouterr().err
