"""``mars demo`` for a person watching or playing (issue 11, item 9): links first, paced turns, the store kept
with ``--db``, and a round a person plays from the browser."""

from __future__ import annotations

import asyncio
import itertools
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from mars.demo_run import DemoOptions, DemoRun
from mission import EventStore, PersonActed, PersonMoved

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
ROOT = Path(__file__).resolve().parents[2]


def _demo(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mars", "demo", "--once", "--port", "0", "--max-turns", "2",
                           "--speedup", "50", *args], cwd=ROOT, capture_output=True, text=True, timeout=240,
                          check=False)


def test_demo_prints_the_links_first_and_keeps_the_store_given(tmp_path: Path) -> None:
    db = tmp_path / "kept.db"
    done = _demo("--db", str(db))
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("viewer: http://127.0.0.1:") and lines[1].startswith("headset (WebXR): http://")
    assert lines[2].startswith("turn   1")  # the links came before the round
    assert f"store {db} is kept" in done.stderr
    with EventStore(db, writer=False) as store:  # and it is there, with the round in it
        [mission] = store.missions()
        assert store.last_seq(mission) > 10
    temporary = _demo()
    assert temporary.returncode == 0, temporary.stderr
    assert "is temporary and deleted at exit (--db FILE keeps it)" in temporary.stderr


def test_turns_are_paced_for_a_watcher() -> None:
    async def main() -> list[float]:
        async with DemoRun(DemoOptions(seed=3, speedup=50.0, max_turns=3, turn_s=0.6)) as run:
            await run.play(out=lambda _: None)
            return [e.t_s for _, e in run.store.events(run.mission_id) if isinstance(e, PersonMoved | PersonActed)]

    acted_at = asyncio.run(main())  # when the service stored each of the person's actions
    assert len(acted_at) == 3
    assert all(b - a >= 0.6 for a, b in itertools.pairwise(acted_at)), acted_at  # at most one per --turn-s


def test_a_person_plays_the_round_from_the_browser() -> None:
    async def main() -> tuple[list[str], list[str]]:
        async with DemoRun(DemoOptions(seed=3, speedup=50.0, max_turns=2, human="browser")) as run:
            lines: list[str] = []
            game = asyncio.create_task(run.play(out=lines.append))
            token = httpx.URL(run.player_url).params["token"]
            base = f"/api/v1/missions/{run.mission_id}"
            posted = []
            async with httpx.AsyncClient(base_url=run.base_url, headers={"Authorization": f"Bearer {token}"},
                                         timeout=30) as http:
                for action in ("E", "S"):  # what the viewer posts on the arrow keys
                    while True:
                        r = await http.get(f"{base}/turn")
                        if r.status_code == 200 and r.json()["phase"] == "person":
                            break
                        await asyncio.sleep(0.05)
                    assert (await http.post(f"{base}/actions", json={"action": action})).status_code == 200
                    posted.append(action)
            result = await asyncio.wait_for(game, 120)
        return [t.action for t in result.turns], posted

    played, posted = asyncio.run(main())
    assert played == posted == ["E", "S"]
