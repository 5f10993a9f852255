"""``mars sweep``: spec validation, configuration hashes, real tiny sweeps (the table, its reuse on a re-run, CSV
against Parquet, the plots), the same table on a Dask LocalCluster, and a worker killed mid-sweep."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

from mars.sweep import COLUMNS, RESULT_COLUMNS, Spec, SweepError, parse_spec, read_csv, read_table
from planner.evaluate import EvalSetup, evaluate
from planner.humans import SimulatedPerson

ROOT = Path(__file__).resolve().parents[2]
GAME = {"grid": "5x4", "targets": 2, "episodes": 3, "seed": 7}


def _spec(**over: Any) -> dict[str, Any]:
    base: dict[str, Any] = {"game": dict(GAME), "planners": ["mars", "lawnmower"], "guidance": ["mars"],
                            "humans": ["compliant", "greedy"], "vary": {"fp": [0.05, 0.2]}}
    base.update(over)
    return base


def _sweep(tmp_path: Path, spec: dict[str, Any], out: Path, *extra: str, name: str = "spec.json") \
        -> subprocess.CompletedProcess[str]:
    path = tmp_path / name
    path.write_text(json.dumps(spec), encoding="utf-8")
    return subprocess.run([sys.executable, "-m", "mars", "sweep", str(path), "--out", str(out), "--no-progress",
                           *extra], cwd=ROOT, capture_output=True, text=True, timeout=600, check=False)


def _reused_line(stderr: str) -> str:
    return next(line for line in stderr.splitlines() if line.startswith("reused "))


# -- the spec ---------------------------------------------------------------------------------------------------

def test_a_spec_expands_to_every_combination_in_order() -> None:
    spec = parse_spec(_spec(vary={"fp": [0.05, 0.2], "targets": [1, 3]}))
    configs = spec.configs()
    assert len(configs) == 2 * 2 * 2 * 2
    assert [(c.game["fp"], c.game["targets"]) for c in configs[::4]] == [(0.05, 1), (0.05, 3), (0.2, 1), (0.2, 3)]
    assert {c.human for c in configs} == {"compliant:1", "greedy"}
    assert all(c.game["grid"] == "5x4" and c.game["seed"] == 7 and c.game["episodes"] == 3 for c in configs)


def test_the_hash_is_the_configuration_not_the_way_the_spec_is_written() -> None:
    a = parse_spec(_spec()).configs()
    reordered = {"vary": {"fp": [0.05, 0.2]}, "humans": ["compliant:1.0", "greedy"], "guidance": "mars",
                 "planners": ["mars", "lawnmower"], "game": dict(reversed(list(GAME.items())), fn=0.01)}
    b = parse_spec(reordered).configs()
    assert [c.hash for c in a] == [c.hash for c in b]
    assert len({c.hash for c in a}) == len(a)
    more_maps = parse_spec(_spec(game={**GAME, "episodes": 4})).configs()
    assert not {c.hash for c in a} & {c.hash for c in more_maps}
    assert all(len(c.hash) == 64 and int(c.hash, 16) >= 0 for c in a)


@pytest.mark.parametrize(("spec", "message"), [
    ({"games": {}}, "unknown key 'games'"),
    (_spec(game={"grid": "5x4", "target": 2}), "game: unknown key 'target'"),
    (_spec(game={"grid": "five"}), "grid must be COLSxROWS"),
    (_spec(game={"fp": 0.7}), "fp must be a number in [0, 0.5)"),
    (_spec(game={"episodes": 0}), "episodes must be >= 1"),
    (_spec(game={"targets": "4"}), "targets must be an integer"),
    (_spec(planners=["mars", "astar"]), "planners: unknown 'astar'"),
    (_spec(guidance=["paper"]), "guidance: unknown 'paper'"),
    (_spec(humans=["compliant:1.5"]), "humans: expected compliant[:C]"),
    (_spec(humans=["compliant", "compliant:1"]), "same person model"),
    (_spec(planners=[]), "planners must be a non-empty list"),
    (_spec(vary={"seed": [1, 2]}), "seed cannot vary"),
    (_spec(vary={"guidance": ["mars"]}), "a list at the top level"),
    (_spec(vary={"speed": [1]}), "vary: unknown parameter 'speed'"),
    (_spec(vary={"fp": 0.1}), "must be a non-empty list"),
    (_spec(vary={"fp": [0.1, 0.1]}), "lists a value twice"),
    (_spec(vary={"targets": [2, 20]}), "targets must be <= 16"),
    (_spec(vary={"grid": ["5x4", "2x1"]}), "targets must be in [1, 1] on a 2x1 grid"),
    ([1, 2], "a sweep spec is a mapping"),
])
def test_bad_specs_name_the_fault(spec: Any, message: str) -> None:
    with pytest.raises(SweepError) as caught:
        parse_spec(spec)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_a_spec_with_defaults_is_the_eval_game() -> None:
    spec = parse_spec({})
    assert isinstance(spec, Spec) and spec.vary == {}
    c = spec.configs()[0]
    assert c.setup() == EvalSetup(episodes=20)
    assert len(spec.configs()) == 7 * 1 * 3


@pytest.mark.integration
def test_bad_spec_files_exit_2_with_one_line(tmp_path: Path) -> None:
    bad = _sweep(tmp_path, _spec(vary={"fp": [0.1, 0.9]}), tmp_path / "out")
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "mars sweep: error: vary.fp: fp must be a number in [0, 0.5), got 0.9"]
    (tmp_path / "broken.yaml").write_text("game: {grid: 9x5\nplanners: [mars]\n", encoding="utf-8")
    broken = subprocess.run([sys.executable, "-m", "mars", "sweep", str(tmp_path / "broken.yaml"), "--out",
                             str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert broken.returncode == 2 and len(broken.stderr.strip().splitlines()) == 1
    assert "not valid YAML at line" in broken.stderr
    assert not (tmp_path / "out").exists()


# -- real sweeps ------------------------------------------------------------------------------------------------

@pytest.mark.integration
@pytest.mark.timeout(600)  # a hang bound: two small sweeps in subprocesses on a loaded machine
def test_a_sweep_writes_its_table_and_plots_and_a_rerun_reuses_the_finished_rows(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = _sweep(tmp_path, _spec(), out)
    assert first.returncode == 0, first.stderr[-2000:]
    assert _reused_line(first.stderr).startswith("reused 0 of 8 configurations")
    rows = read_table(out)
    assert len(rows) == 8 and list(rows[0]) == list(COLUMNS)
    assert {(r["fp"], r["drone_planner"], r["human"]) for r in rows} == {
        (fp, dp, h) for fp in (0.05, 0.2) for dp in ("mars", "lawnmower") for h in ("compliant:1", "greedy")}
    assert all(r["episodes"] == 3 and r["mean_moves_over_oracle"] >= 1.0 and r["wall_s"] > 0 for r in rows)
    assert read_csv(out / "sweep.csv") == rows  # the CSV says the same as the Parquet, to the last bit

    # the row is what evaluate() gives for that configuration on the same maps
    direct = evaluate(EvalSetup(cols=5, rows=4, targets=2, fp=0.2, episodes=3, seed=7), ["lawnmower"],
                      [SimulatedPerson.parse("greedy")])[0]
    row = next(r for r in rows if (r["fp"], r["drone_planner"], r["human"]) == (0.2, "lawnmower", "greedy"))
    assert row["mean_moves_over_oracle"] == direct["mean_moves_over_oracle"]
    assert row["detonations_per_round"] == direct["detonations_per_round"]

    for png in ("moves_vs_fp.png", "conditions.png"):
        with Image.open(out / png) as image:
            image.verify()
            assert image.format == "PNG" and image.size[0] > 200

    again = _sweep(tmp_path, _spec(vary={"fp": [0.05, 0.2, 0.3]}), out)
    assert again.returncode == 0, again.stderr[-2000:]
    assert _reused_line(again.stderr).startswith("reused 8 of 12 configurations")
    assert "playing 4 (12 episodes)" in _reused_line(again.stderr)
    assert "played 12 episodes" in again.stderr
    after = read_table(out)
    assert len(after) == 12
    assert after[:8] == rows  # the old rows, untouched (their wall time and timestamp too)
    assert {r["fp"] for r in after[8:]} == {0.3}
    assert read_csv(out / "sweep.csv") == after


@pytest.mark.integration
@pytest.mark.timeout(600)  # a hang bound: a LocalCluster start-up on a loaded machine
def test_a_sweep_on_two_dask_workers_gives_the_same_table(tmp_path: Path) -> None:
    spec = _spec(planners=["lawnmower"], humans=["compliant:0.8"], guidance=["mars", "mars-paper"])
    here = _sweep(tmp_path, spec, tmp_path / "here", "--workers", "1", "--no-plots")
    cluster = _sweep(tmp_path, spec, tmp_path / "cluster", "--workers", "2", "--no-plots")
    assert here.returncode == cluster.returncode == 0, cluster.stderr[-2000:]
    assert "on 2 local worker processes" in cluster.stderr

    def results(out: Path) -> list[dict[str, Any]]:
        return [{k: v for k, v in r.items() if k not in ("wall_s", "played_at")} for r in read_table(out)]

    assert results(tmp_path / "here") == results(tmp_path / "cluster")
    assert len(results(tmp_path / "here")) == 4


@pytest.mark.integration
@pytest.mark.timeout(600)  # a hang bound: a LocalCluster and a sweep on a loaded machine
def test_a_worker_killed_mid_sweep_has_its_episodes_re_run(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    spec = _spec(game={**GAME, "episodes": 8}, planners=["mars"], humans=["compliant"])
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec), encoding="utf-8")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0",
                      host="127.0.0.1") as cluster, Client(cluster.scheduler_address) as client:
        pids = list(client.run(os.getpid).values())
        killed: list[int] = []
        lines: list[str] = []
        with subprocess.Popen([sys.executable, "-m", "mars", "sweep", str(path), "--out", str(tmp_path / "out"),
                               "--scheduler", cluster.scheduler_address, "--no-plots"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as proc:
            assert proc.stderr is not None
            for line in proc.stderr:  # the progress lines (one per tenth, not a terminal) say how far it is
                lines.append(line)
                done = re.search(r"\] (\d+)/16 episodes", line)
                if done and int(done.group(1)) >= 2 and not killed:  # the sweep is under way on both workers
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
            assert proc.wait(timeout=300) == 0, "".join(lines)[-2000:]
    assert killed and any("16/16 episodes" in line for line in lines)
    rows = read_table(tmp_path / "out")
    for fp in (0.05, 0.2):
        expected = evaluate(EvalSetup(cols=5, rows=4, targets=2, fp=fp, episodes=8, seed=7), ["mars"],
                            [SimulatedPerson.parse("compliant")])[0]
        row = next(r for r in rows if r["fp"] == fp)
        assert {k: row[k] for k in RESULT_COLUMNS} == {k: expected[k] for k in RESULT_COLUMNS}
