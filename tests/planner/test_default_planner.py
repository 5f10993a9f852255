"""The default planner: belief sampling (``hindsight`` + ``lookahead``) for a new mission and the CLI; a stored
mission from before the fields existed replays with the tuned MDP planner it was played with."""

from __future__ import annotations

import json
from pathlib import Path

from mars.cli import build_parser, main
from mission import STUDY_GRID, MissionConfig, MissionCreated, Scenario
from mission.events import event_from_dict, event_to_dict


def test_a_new_mission_plans_with_belief_sampling_and_a_stored_one_without_the_fields_with_mars() -> None:
    cfg = MissionConfig.for_scenario("m1", Scenario(grid=STUDY_GRID, targets=((1, 1),)))
    assert (cfg.guidance, cfg.drone_planner) == ("hindsight", "lookahead")
    data = event_to_dict(MissionCreated(1.0, cfg))
    assert event_from_dict(json.loads(json.dumps(data))).config == cfg  # a new log replays as written
    old = json.loads(json.dumps(data))
    del old["config"]["guidance"], old["config"]["drone_planner"]  # a log written before the fields existed
    back = event_from_dict(old).config
    assert (back.guidance, back.drone_planner) == ("mars", "mars")


def test_eval_and_demo_default_to_belief_sampling(tmp_path: Path) -> None:
    assert build_parser().parse_args(["demo"]).guidance == "hindsight"
    out = tmp_path / "r.json"
    assert main(["eval", "--episodes", "1", "--human", "compliant", "--drone-planner", "lookahead", "--no-progress",
                 "--workers", "1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["config"]["guidance"] == "hindsight"
    assert [r["guidance"] for r in data["results"]] == ["hindsight"]
