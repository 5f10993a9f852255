"""The store under a second writer, a deleted file and a full disk, with real ``mars serve`` processes.

The full disk is real: a 1 MiB tmpfs mounted for the test (the suite runs as root here and in CI), filled with a
file until the kernel says ENOSPC. What a user notices: a clear 503 instead of a 500, ``/health`` saying
``degraded`` and why, every acknowledged input in the store afterwards, and writes working again once space is
back, without a restart.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from mission import EventStore
from tests.hardening.serve import OPERATOR, ROOT, VIEWER, ServeProcess

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
MID = "m1"


def _create(serve: ServeProcess) -> None:
    r = serve.http.post("/api/v1/missions", json={"mission_id": MID, "simulation": {"seed": 5}})
    assert r.status_code == 201, r.text


def _step(serve: ServeProcess) -> httpx.Response:
    """One move of the person, back and forth between two rows (never off the grid)."""
    mission = serve.http.get(f"/api/v1/missions/{MID}").json()
    row = mission["person"]["row"]
    return serve.http.post(f"/api/v1/missions/{MID}/actions", json={"action": "S" if row == 0 else "N"})


def test_a_second_serve_on_the_same_store_is_refused_with_one_line(tmp_path: Path) -> None:
    db = tmp_path / "mars.db"
    with ServeProcess(db, tmp_path / "first.log") as first:
        _create(first)
        env = {**os.environ, "MARS_OPERATOR_TOKEN": OPERATOR, "MARS_VIEWER_TOKEN": VIEWER}
        second = subprocess.run([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(db)], cwd=ROOT,
                                env=env, capture_output=True, text=True, timeout=60, check=False)
        assert second.returncode == 2
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1, second.stderr
        assert f"already open for writing by another process (pid {first.proc.pid})" in lines[0]
        assert lines[0].startswith("mars serve: error:")
        assert _step(first).status_code == 200  # the first is untouched
        first.kill9()
    # the kernel dropped the lock with the process: the next serve starts and serves the mission
    with ServeProcess(db, tmp_path / "third.log") as third:
        assert third.http.get(f"/api/v1/missions/{MID}").status_code == 200
        assert _step(third).status_code == 200


def test_a_deleted_database_file_refuses_writes_with_503_and_health_says_why(tmp_path: Path) -> None:
    db = tmp_path / "mars.db"
    with ServeProcess(db, tmp_path / "serve.log") as serve:
        _create(serve)
        assert _step(serve).status_code == 200
        for suffix in ("", "-wal", "-shm"):
            Path(f"{db}{suffix}").unlink(missing_ok=True)
        r = _step(serve)
        assert r.status_code == 503, r.text
        assert "was deleted while in use" in r.json()["detail"]
        assert "Nothing of this request was stored" in r.json()["detail"]
        health = serve.http.get("/api/v1/health").json()
        assert health["status"] == "degraded"
        assert "was deleted while in use" in health["reason"]
        assert serve.http.get(f"/api/v1/missions/{MID}").status_code == 200  # reads still work


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 1 MiB tmpfs, unmounted afterwards."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)], capture_output=True, check=False,
                          text=True)
    assert done.returncode == 0, f"this test mounts a tmpfs and needs root: {done.stderr.strip()}"
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=True)


def _fill(path: Path) -> None:
    """Write ``path`` until the file system is full."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as exc:
        assert exc.errno == errno.ENOSPC
    finally:
        os.close(fd)


def test_a_full_disk_is_503_and_degraded_then_recovers_when_space_returns(small_disk: Path) -> None:
    db = small_disk / "mars.db"
    acknowledged: list[dict[str, Any]] = []
    with ServeProcess(db, small_disk.parent / "serve.log") as serve:
        _create(serve)
        filler = small_disk / "filler"
        _fill(filler)
        refused = None
        for _ in range(200):  # the WAL fills its last free pages within a few requests
            r = _step(serve)
            if r.status_code == 200:
                acknowledged.append(r.json())
                continue
            refused = r
            break
        assert refused is not None and refused.status_code == 503, refused and refused.text
        assert "disk full" in refused.json()["detail"]
        assert "Nothing of this request was stored" in refused.json()["detail"]
        health = serve.http.get("/api/v1/health").json()
        assert health["status"] == "degraded" and "disk full" in health["reason"]
        assert _step(serve).status_code == 503  # still full: still refused, never a 500

        filler.unlink()
        deadline = time.monotonic() + 120  # a hang bound (a starved machine starts a child slowly)
        while serve.http.get("/api/v1/health").json()["status"] != "ok":
            assert time.monotonic() < deadline, "health never recovered after space returned"
            time.sleep(0.1)
        r = _step(serve)
        assert r.status_code == 200, r.text
        acknowledged.append(r.json())
    with EventStore(db, writer=False) as store:
        stored = dict(store.events(MID))
    for ack in acknowledged:  # every acknowledged move is in the store, as it was acknowledged
        assert ack["first_seq"] in stored and type(stored[ack["first_seq"]]).__name__ == "PersonMoved"
