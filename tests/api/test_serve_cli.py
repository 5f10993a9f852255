"""`mars serve` as a user meets it: its errors are one line, its start-up says where it listens and how to get in."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

# hang bounds: each test starts one or two `mars serve` children, which a starved machine starts slowly
pytestmark = [pytest.mark.integration, pytest.mark.timeout(600)]
ROOT = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("MARS_")}


def test_a_port_in_use_is_one_clear_line(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run([sys.executable, "-m", "mars", "serve", "--port", str(port), "--db", str(tmp_path / "x.db")],
                              cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("mars serve: error: cannot listen on 127.0.0.1:")


def test_bad_settings_are_one_clear_line(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "serve", "--operator-token", "same-token-1",
                           "--viewer-token", "same-token-1", "--db", str(tmp_path / "x.db")],
                          cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2 and "--viewer-token: must differ from operator_token" in proc.stderr


def test_without_tokens_it_makes_them_up_and_prints_them(tmp_path: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(tmp_path / "x.db")],
                            cwd=ROOT, env=_env(), stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    assert proc.stderr is not None
    try:
        lines: list[str] = []
        deadline = time.monotonic() + 120  # a hang bound (a starved machine starts a child slowly)
        while time.monotonic() < deadline and not any("viewer http" in line for line in lines):
            lines.append(proc.stderr.readline())
        text = "".join(lines)
        url = re.search(r"listening on (http://127\.0\.0\.1:\d+)", text)
        op = re.search(r"operator token (\S+)", text)
        view = re.search(r"viewer token (\S+)", text)
        assert url and op and view, text
        with httpx.Client(base_url=url.group(1), timeout=10) as h:
            deadline = time.monotonic() + 120  # a hang bound (a starved machine starts a child slowly)
            while True:
                try:
                    if h.get("/api/v1/health").status_code == 200:
                        break
                except httpx.TransportError:
                    assert time.monotonic() < deadline
                    time.sleep(0.05)
            assert h.post("/api/v1/missions", json={}, headers={"Authorization": f"Bearer {view.group(1)}"}).status_code == 403
            assert h.post("/api/v1/missions", json={}, headers={"Authorization": f"Bearer {op.group(1)}"}).status_code == 201
            # the printed viewer link works as printed: its token is one of the made-up ones, not "<token>"
            link = re.search(r"viewer (http://\S+?);", text)
            assert link and "<token>" not in link.group(1), text
            token = httpx.URL(link.group(1)).params["token"]
            assert h.get(link.group(1)).status_code == 200
            assert h.get("/api/v1/whoami", params={"token": token}).json()["role"] == "operator"
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=15)
        proc.stderr.close()
    assert proc.returncode == 0  # Ctrl-C is a clean exit
