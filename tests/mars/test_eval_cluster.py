"""``mars eval`` on many processes: the same results for 1 worker, 3 workers and a running Dask cluster, and a
worker killed mid-run has its episodes re-run (a real ``distributed.LocalCluster`` of worker processes)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from mars.cluster import dask_runner
from planner.evaluate import EvalSetup, evaluate
from planner.humans import SimulatedPerson

pytestmark = pytest.mark.integration
ROOT = Path(__file__).resolve().parents[2]
GAME = ["--episodes", "5", "--drone-planner", "mars,lawnmower", "--human", "compliant,greedy", "--no-progress"]


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0",
                      host="127.0.0.1") as c:
        yield c


def _eval(tmp_path: Path, name: str, *extra: str) -> dict[str, Any]:
    out = tmp_path / f"{name}.json"
    done = subprocess.run([sys.executable, "-m", "mars", "eval", *GAME, "--json", str(out), *extra], cwd=ROOT,
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    data: dict[str, Any] = json.loads(out.read_text())
    return data


@pytest.mark.timeout(900)  # a hang bound: three whole mars eval runs with cluster start-ups on a shared machine
def test_one_worker_three_workers_and_a_cluster_give_the_same_json(tmp_path: Path, cluster: Any) -> None:
    one = _eval(tmp_path, "one", "--workers", "1")
    three = _eval(tmp_path, "three", "--workers", "3")
    remote = _eval(tmp_path, "remote", "--scheduler", cluster.scheduler_address)
    assert one["results"] == three["results"] == remote["results"]
    assert one["config"] == three["config"] == remote["config"]
    assert [r["episodes"] for r in one["results"]] == [5, 5, 5, 5]
    assert (three["run"]["workers"], remote["run"]["scheduler"]) == (3, cluster.scheduler_address)


@pytest.mark.timeout(600)
def test_a_worker_killed_mid_run_has_its_episodes_re_run(cluster: Any) -> None:
    from distributed import Client

    setup = EvalSetup(episodes=8, seed=3)
    humans = [SimulatedPerson.parse("compliant")]
    expected = evaluate(setup, ["mars"], humans)
    killed: list[int] = []
    with Client(cluster.scheduler_address) as client:
        pids = list(client.run(os.getpid).values())

    def progress(done: int, total: int) -> None:
        if done == 2 and not killed:  # episodes are still running on both workers: kill one of them
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    with dask_runner(scheduler=cluster.scheduler_address) as runner:
        got = evaluate(setup, ["mars"], humans, runner=runner, progress=progress)
    assert killed and got == expected


def test_bad_cluster_options_are_one_clear_line(tmp_path: Path) -> None:
    both = subprocess.run([sys.executable, "-m", "mars", "eval", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert both.returncode == 2 and "exclude each other" in both.stderr
    zero = subprocess.run([sys.executable, "-m", "mars", "eval", "--workers", "0"], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, check=False)
    assert zero.returncode == 2 and "--workers must be >= 1" in zero.stderr
    nobody = subprocess.run([sys.executable, "-m", "mars", "eval", *GAME, "--scheduler", "tcp://127.0.0.1:9"],
                            cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert nobody.returncode == 2 and "cannot reach the Dask scheduler" in nobody.stderr
