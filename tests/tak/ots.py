"""A throwaway OpenTAKServer on 127.0.0.1 for the real-server test (``make test-tak-server`` installs it).

OpenTAKServer 1.7.13 (1.7.14 has f-strings that parse only on Python 3.12) runs unpatched from its own venv
(``MARS_OTS_VENV``) with Debian's PostgreSQL + PostGIS and RabbitMQ, as three processes: the API first (its
migrations), then the EUD handler (CoT over TCP) and the CoT parser. Every port is ephemeral except RabbitMQ's
AMQP port: OpenTAKServer connects to 5672 and has no setting for it. Needs root (PostgreSQL and RabbitMQ run as
their own users).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from api.tak.cot import Cot, to_xml
from api.tak.link import stream_frames

PG_BIN = Path("/usr/lib/postgresql/15/bin")
RABBITMQ_SERVER = Path("/usr/sbin/rabbitmq-server")
AMQP_PORT = 5672


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _wait_port(port: int, timeout_s: float, procs: list[subprocess.Popen[bytes]], what: str, log: Path) -> None:
    deadline = time.monotonic() + timeout_s
    while not _listening(port):
        dead = [p for p in procs if p.poll() is not None]
        if dead or time.monotonic() > deadline:
            tail = log.read_text(errors="replace")[-3000:] if log.exists() else ""
            raise RuntimeError(f"{what} did not listen on {port} ({'exited' if dead else 'timed out'}):\n{tail}")
        time.sleep(0.5)


async def _relays_once(port: int, tag: str) -> bool:
    """Two probe clients: does the second's point reach the first? (An EUD that connects before the EUD
    handler's RabbitMQ channel is open is never relayed to, so the test waits for a server that relays.)"""
    now = time.time()

    def sa(uid: str) -> bytes:
        return to_xml(Cot(uid=uid, type="a-f-G-U-C", how="h-e", lat_deg=0.0, lon_deg=0.0, time_s=now,
                          stale_s=now + 60, callsign=uid, group_name="Cyan", group_role="Team Member"))

    ra, wa = await asyncio.open_connection("127.0.0.1", port)
    _, wb = await asyncio.open_connection("127.0.0.1", port)
    try:
        await asyncio.sleep(1.0)
        for w, uid in ((wa, f"probe-a-{tag}"), (wb, f"probe-b-{tag}")):
            w.write(sa(uid))
            await w.drain()
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(5):
                async for frame in stream_frames(ra):
                    if f"probe-b-{tag}".encode() in frame:
                        return True
        return False
    finally:
        wa.close()
        wb.close()


async def _until_relaying(port: int, timeout_s: float = 120) -> None:
    deadline = time.monotonic() + timeout_s
    tries = 0
    while not await _relays_once(port, str(tries)):
        tries += 1
        if time.monotonic() > deadline:
            raise RuntimeError(f"OpenTAKServer accepts connections on {port} but relays nothing")


def missing() -> str | None:
    """Why the real server cannot run here, or ``None``."""
    venv = os.environ.get("MARS_OTS_VENV")
    if not venv or not (Path(venv) / "bin" / "opentakserver").exists():
        return "MARS_OTS_VENV does not name an OpenTAKServer venv (run `make test-tak-server`)"
    if os.geteuid() != 0:
        return "PostgreSQL and RabbitMQ are started as their own users: needs root"
    for path in (PG_BIN / "initdb", RABBITMQ_SERVER):
        if not path.exists():
            return f"{path} is missing (make tak-server installs it)"
    if _listening(AMQP_PORT):
        return f"something already listens on 127.0.0.1:{AMQP_PORT} (RabbitMQ's port, which OpenTAKServer needs)"
    return None


@dataclass
class OpenTakServer:
    """Ports of a running server; ``cot_port`` is its plain TCP CoT stream."""

    root: Path
    cot_port: int = 0
    api_port: int = 0
    procs: list[subprocess.Popen[bytes]] = field(default_factory=list)


def _as(user: str, command: str, env: dict[str, str] | None = None, **kw: object) -> subprocess.Popen[bytes]:
    return subprocess.Popen(["su", user, "-s", "/bin/bash", "-c", command], env=env, **kw)  # type: ignore[call-overload,no-any-return]


@contextlib.contextmanager
def open_tak_server(venv: Path) -> Iterator[OpenTakServer]:
    venv = venv.resolve()  # the servers run in their own folder
    root = Path(tempfile.mkdtemp(prefix="mars-ots-"))
    root.chmod(0o755)
    pg, rmq, data, home = root / "pg", root / "rmq", root / "data", root / "home"
    for d in (pg, rmq, data, home):
        d.mkdir()
    shutil.chown(pg, "postgres")
    shutil.chown(rmq, "rabbitmq")
    server = OpenTakServer(root)
    pg_port, dist_port, epmd_port = _free_port(), _free_port(), _free_port()
    node = f"mars{secrets.token_hex(3)}@localhost"
    rmq_env = {**os.environ, "RABBITMQ_MNESIA_BASE": str(rmq / "mnesia"), "RABBITMQ_LOG_BASE": str(rmq / "log"),
               "RABBITMQ_NODE_IP_ADDRESS": "127.0.0.1", "RABBITMQ_NODE_PORT": str(AMQP_PORT),
               "RABBITMQ_DIST_PORT": str(dist_port), "ERL_EPMD_ADDRESS": "127.0.0.1", "ERL_EPMD_PORT": str(epmd_port),
               "RABBITMQ_NODENAME": node, "HOME": str(rmq),
               "RABBITMQ_SERVER_ADDITIONAL_ERL_ARGS": "-kernel inet_dist_use_interface {127,0,0,1}"}
    try:
        subprocess.run(["su", "postgres", "-c", f"{PG_BIN}/initdb -D {pg} -A trust -U postgres"], check=True,
                       capture_output=True, timeout=120)
        start = f"{PG_BIN}/pg_ctl -D {pg} -l {pg}/log -w -o '-c listen_addresses=127.0.0.1 -p {pg_port} -k {pg}' start"
        subprocess.run(["su", "postgres", "-c", start], check=True, capture_output=True, timeout=120)
        for sql in ("create database ots", "create extension postgis"):
            db = "-d ots" if "extension" in sql else ""
            psql = f"{PG_BIN}/psql -h 127.0.0.1 -p {pg_port} -U postgres {db} -c '{sql}'"
            subprocess.run(["su", "postgres", "-c", psql], check=True, capture_output=True, timeout=60)
        rabbit_log = rmq / "server.log"
        with rabbit_log.open("wb") as out:
            server.procs.append(_as("rabbitmq", f"exec {RABBITMQ_SERVER}", rmq_env, stdout=out, stderr=out))
        _wait_port(AMQP_PORT, 120, server.procs, "RabbitMQ", rabbit_log)
        server.api_port, server.cot_port = _free_port(), _free_port()
        env = {**os.environ, "OTS_DATA_FOLDER": str(data), "HOME": str(home),
               "SQLALCHEMY_DATABASE_URI": f"postgresql+psycopg://postgres@127.0.0.1:{pg_port}/ots",
               "OTS_LISTENER_ADDRESS": "127.0.0.1", "OTS_LISTENER_PORT": str(server.api_port),
               "OTS_STREAMING_INTERFACE": "127.0.0.1", "OTS_TCP_STREAMING_PORT": str(server.cot_port),
               "OTS_SSL_STREAMING_PORT": str(_free_port()), "OTS_UDP_PORT": str(_free_port()),
               "OTS_MARTI_HTTP_PORT": str(_free_port()), "OTS_MARTI_HTTPS_PORT": str(_free_port()),
               "OTS_ENABLE_PLUGINS": "False", "OTS_MEDIAMTX_ENABLE": "False"}
        bin_ = venv / "bin"
        for name, port in (("opentakserver", server.api_port), ("eud_handler", server.cot_port), ("cot_parser", None)):
            log = root / f"{name}.log"
            with log.open("wb") as out:
                server.procs.append(subprocess.Popen([str(bin_ / name)], cwd=home, env=env, stdout=out, stderr=out,
                                                     start_new_session=True))
            if port is not None:  # the API runs the migrations the other two need
                _wait_port(port, 240, server.procs, name, log)
        asyncio.run(_until_relaying(server.cot_port))
        yield server
    finally:
        for proc in reversed(server.procs[1:]):  # OpenTAKServer's: each in its own session, children included
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in reversed(server.procs[1:]):
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(20)
        subprocess.run(["su", "rabbitmq", "-s", "/bin/bash", "-c", "rabbitmqctl -n " + node + " stop"], env=rmq_env,
                       capture_output=True, timeout=60, check=False)
        if server.procs:
            try:
                server.procs[0].wait(30)
            except subprocess.TimeoutExpired:
                server.procs[0].kill()
                server.procs[0].wait(10)
        subprocess.run(["su", "rabbitmq", "-s", "/bin/bash", "-c", "epmd -kill"], env=rmq_env, capture_output=True,
                       timeout=30, check=False)
        subprocess.run(["su", "postgres", "-c", f"{PG_BIN}/pg_ctl -D {pg} -m fast -w stop"], capture_output=True,
                       timeout=60, check=False)
        shutil.rmtree(root, ignore_errors=True)


def main(argv: list[str]) -> int:
    """``python -m tests.tak.ots [mars bench tak options]``: the TAK benchmark against a throwaway OpenTAKServer
    (``make bench-tak-server``); OpenTAKServer's TCP port takes XML only."""
    why = missing()
    if why is not None:
        print(f"cannot start OpenTAKServer: {why}", file=sys.stderr)
        return 2
    with open_tak_server(Path(os.environ["MARS_OTS_VENV"])) as server:
        url = f"tcp://127.0.0.1:{server.cot_port}"
        return subprocess.run([sys.executable, "-m", "mars", "bench", "tak", "--server", url, "--protos", "0", *argv],
                              check=False).returncode


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
