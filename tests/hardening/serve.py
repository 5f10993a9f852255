"""``mars serve`` as a real child process on an ephemeral loopback port, its stderr in a file we can read."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Self

import httpx

from tests.hardening.conftest import OPERATOR, VIEWER

ROOT = Path(__file__).resolve().parents[2]


class ServeProcess:
    """``python -m mars [-vv] serve --port 0 --db DB [--vehicle URL]``; tokens from the environment."""

    def __init__(self, db: Path, log: Path, *, vehicles: tuple[str, ...] = (), verbose: int = 0,
                 start_timeout_s: float = 90.0,  # a hang bound: a loaded machine starts slowly
                 env: dict[str, str] | None = None) -> None:
        env = {**os.environ, "MARS_OPERATOR_TOKEN": OPERATOR, "MARS_VIEWER_TOKEN": VIEWER, **(env or {})}
        args = [sys.executable, "-m", "mars", *(["-" + "v" * verbose] if verbose else []), "serve", "--port", "0",
                "--db", str(db)]
        for url in vehicles:
            args += ["--vehicle", url]
        self.log = log
        offset = log.stat().st_size if log.exists() else 0
        with log.open("a") as err:
            self.proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=err)
        deadline = time.monotonic() + start_timeout_s
        self.url = ""
        while time.monotonic() < deadline:
            found = re.findall(r"listening on (http://\S+)", log.read_text(errors="replace")[offset:])
            if found and self._healthy(found[-1]):
                self.url = found[-1]
                break
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        if not self.url:
            self.proc.kill()
            self.proc.wait(timeout=10)
            raise AssertionError(f"mars serve did not start:\n{log.read_text(errors='replace')[-3000:]}")
        self.http = httpx.Client(base_url=self.url, headers={"Authorization": f"Bearer {OPERATOR}"}, timeout=20)

    @staticmethod
    def _healthy(url: str) -> bool:
        try:
            return httpx.get(f"{url}/api/v1/health", timeout=10.0).status_code == 200
        except httpx.HTTPError:
            return False

    @property
    def ws_base(self) -> str:
        return self.url.replace("http://", "ws://")

    def kill9(self) -> None:
        self.http.close()
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        self.http.close()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


__all__ = ["OPERATOR", "ROOT", "VIEWER", "ServeProcess"]
