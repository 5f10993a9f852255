from __future__ import annotations

import subprocess
import sys

from mars import __version__
from mars.cli import main


def test_version_prints_and_exits_zero(capsys: object) -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "--version"], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"mars {__version__}"


def test_help_lists_usage() -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "--help"], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0
    assert "usage: mars" in proc.stdout


def test_unknown_command_is_an_error() -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "no-such-command"], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert "invalid choice" in proc.stderr


def test_no_command_prints_help() -> None:
    assert main([]) == 0


def test_replay_prints_state_and_metrics(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json as _json

    from mission import STUDY_GRID, EventStore, MissionConfig, MissionCreated, PersonMoved, Reading, Scenario

    db = tmp_path / "m.db"
    cfg = MissionConfig.for_scenario("demo-1", Scenario(grid=STUDY_GRID, targets=((1, 1),)))
    with EventStore(db) as store:
        store.create_mission(MissionCreated(10.0, cfg))
        store.append("demo-1", Reading(11.0, 1, 1, True, system_id=1, seq=0))
        store.append("demo-1", PersonMoved(12.0, "S", 1, 0, recommended="S"))
    assert main(["replay", str(db), "--json"]) == 0
    [summary] = _json.loads(capsys.readouterr().out)
    assert summary["most_likely_cell"] == [1, 1] and summary["metrics"]["total_moves"] == 1
    assert main(["replay", str(db)]) == 0  # the text for a person: no Python reprs
    out = capsys.readouterr().out
    assert "drone 1 at (4, 8)" in out and "person at (1, 0)" in out and "compliance 100%" in out
    for repr_sign in ("{", "}", "'", "None", "[", "]"):
        assert repr_sign not in out, out
    assert main(["replay", str(tmp_path / "missing.db")]) == 2
    assert main(["replay", str(db), "--mission", "nope"]) == 2
