"""A throwaway PostgreSQL cluster on a free loopback port, for the tests and the store benchmark.

Debian's server binaries (``initdb``, ``pg_ctl`` under ``/usr/lib/postgresql/N/bin``) make a cluster in a fresh
folder with trust authentication, listening on 127.0.0.1 only; it is stopped and removed on :meth:`close`. Run as
root, the cluster runs as the ``postgres`` user (PostgreSQL refuses to run as root).
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Self


class PostgresUnavailable(RuntimeError):
    """No PostgreSQL server binaries here, or the cluster did not start (the message says which)."""


def server_bin() -> Path:
    """The newest installed server's bin folder."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"), key=lambda p: int(Path(p).parts[-3]))
    if not found:
        raise PostgresUnavailable("no PostgreSQL server found (install Debian's postgresql package)")
    return Path(found[-1]).parent


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class PgCluster:
    """``with PgCluster() as pg: pg.url("db")``; :meth:`create_database` makes a fresh database."""

    def __init__(self, *, start_timeout_s: float = 60.0) -> None:
        self.bin = server_bin()
        self.root = Path(tempfile.mkdtemp(prefix="mars-pg-"))
        self.data = self.root / "data"
        self.port = _free_port()
        self._user: str | None = None
        if os.geteuid() == 0:
            self._user = "postgres"
            entry = pwd.getpwnam(self._user)
            os.chown(self.root, entry.pw_uid, entry.pw_gid)
        self._run([str(self.bin / "initdb"), "-D", str(self.data), "-U", "postgres", "--auth=trust",
                   "--no-sync", "-E", "UTF8"], timeout_s=start_timeout_s)
        options = f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1 -c fsync=on"
        self._run([str(self.bin / "pg_ctl"), "-D", str(self.data), "-l", str(self.root / "server.log"), "-o",
                   options, "-w", "-t", str(int(start_timeout_s)), "start"], timeout_s=start_timeout_s + 5)
        self._databases = 0

    def _run(self, args: list[str], *, timeout_s: float) -> None:
        if self._user is not None:
            args = ["runuser", "-u", self._user, "--", *args]
        done = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, check=False)
        if done.returncode != 0:
            log = (self.root / "server.log").read_text(errors="replace")[-2000:] \
                if (self.root / "server.log").exists() else ""
            raise PostgresUnavailable(f"{Path(args[-1]).name if args else ''}: {' '.join(args[-3:])} failed: "
                                      f"{done.stderr.strip() or done.stdout.strip()}\n{log}")

    def url(self, database: str = "postgres") -> str:
        return f"postgresql://postgres@127.0.0.1:{self.port}/{database}"

    def create_database(self, prefix: str = "mars") -> str:
        """A new empty database; returns its URL."""
        import psycopg  # only the store's users need it

        self._databases += 1
        name = f"{prefix}_{os.getpid()}_{self._databases}_{int(time.time() * 1000) % 100000}"
        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)

    def stop(self, mode: str = "fast") -> None:
        if self.data.exists():
            try:
                self._run([str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", mode, "-w", "stop"], timeout_s=60)
            except PostgresUnavailable:
                pass

    def start(self) -> None:
        """Start the (stopped) cluster again on the same port."""
        options = f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1 -c fsync=on"
        self._run([str(self.bin / "pg_ctl"), "-D", str(self.data), "-l", str(self.root / "server.log"), "-o",
                   options, "-w", "start"], timeout_s=65)

    def close(self) -> None:
        self.stop("immediate")
        shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
