"""The one composition root of `mars serve` and `mars demo`: store, service, vehicles, app and uvicorn server."""

from __future__ import annotations

import socket
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from mars.cli import CliError

if TYPE_CHECKING:  # the heavy imports wait until a command builds a server
    import uvicorn
    from fastapi import FastAPI

    from api.service import MissionService
    from api.settings import Settings
    from api.vehicles import VehicleAdapter
    from mission import Store


@dataclass
class Deployment:
    """What :func:`build` made. Serve with ``server.run(sockets=[sock])`` (or ``await server.serve(...)``), then
    :meth:`close`."""

    settings: Settings
    store: Store
    service: MissionService
    vehicles: VehicleAdapter | None
    app: FastAPI
    server: uvicorn.Server
    sock: socket.socket
    tls: bool = False

    @property
    def url(self) -> str:
        host, port = self.sock.getsockname()[:2]
        scheme = "https" if self.tls else "http"
        return f"{scheme}://[{host}]:{port}" if self.sock.family == socket.AF_INET6 else f"{scheme}://{host}:{port}"

    def close(self) -> None:
        self.store.close()
        self.sock.close()


def listen(host: str, port: int) -> socket.socket:
    """A bound, listening TCP socket; raises :class:`CliError` when the address is taken or not ours.

    It listens at once, so a client that connects as soon as "listening on" is printed (before uvicorn has
    started) waits in the backlog instead of being refused."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # proto=IPPROTO_TCP matters: asyncio sets TCP_NODELAY only on sockets that say they are TCP, and without it
    # every response waits ~40 ms for a delayed ACK (Nagle)
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise CliError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    sock.listen(2048)  # uvicorn's own backlog
    return sock


def build(settings: Settings, sock: socket.socket, *, vehicle_urls: Sequence[str] = (),
          vehicle_options: Mapping[str, Any] | None = None, extensions: Sequence[Any] = (),
          basemap: Any = None, tls: tuple[str, str] | None = None, server_id: str | None = None,
          lease_s: float | None = None) -> Deployment:
    """The service on the store at ``settings.db_path``, flying its missions with the vehicles on
    ``vehicle_urls`` (``vehicle_options`` for :class:`api.vehicles.VehicleAdapter`; simulated drones when there
    are none), other adapters (``extensions``, e.g. the TAK bridge) and the viewer's ``basemap``, behind the app
    and a uvicorn server for ``sock`` (HTTPS with ``tls``: certificate and key files). On PostgreSQL the server is
    ``server_id`` (default: host, pid, random) holding leases of ``lease_s`` seconds, and serves the missions of the
    other servers on the database read-only (:mod:`api.followers`)."""
    import uvicorn

    from api.app import create_app
    from api.basemap import install_basemap
    from api.http_server import uvicorn_config
    from api.service import MissionService
    from api.vehicles import VehicleAdapter
    from mission import open_store
    from mission.errors import StoreError
    from mission.storage import is_url

    shared = is_url(str(settings.db_path))
    if not shared and (server_id is not None or lease_s is not None):
        sock.close()
        raise CliError("--server-id and --lease-s are for a shared PostgreSQL store (--db postgresql://...); a SQLite "
                       "file has one server")
    try:
        if shared:
            from mission.pgleases import DEFAULT_LEASE_S
            from mission.pgstore import PgStore

            store: Store = PgStore(str(settings.db_path), server_id=server_id,
                                   lease_s=DEFAULT_LEASE_S if lease_s is None else lease_s)
        else:
            store = open_store(str(settings.db_path))
    except StoreError as exc:
        sock.close()
        raise CliError(str(exc)) from None
    service = MissionService(store, queue_size=settings.ws_queue_size, history=settings.ws_history,
                             drone_source="vehicles" if vehicle_urls else "simulated",
                             live_speedup=settings.live_speedup)
    vehicles = VehicleAdapter(service, vehicle_urls, **(vehicle_options or {})) if vehicle_urls else None
    followers = None
    if shared:
        from api.followers import Followers

        assert isinstance(store, PgStore)
        followers = Followers(service, store)
        extensions = [*extensions, followers]
    app = create_app(settings, service, vehicles=vehicles, extensions=extensions)
    app.state.followers = followers
    install_basemap(app, basemap)
    tls_options = {"ssl_certfile": tls[0], "ssl_keyfile": tls[1]} if tls is not None else {}
    return Deployment(settings=settings, store=store, service=service, vehicles=vehicles, app=app,
                      server=uvicorn.Server(uvicorn_config(app, settings, **tls_options)), sock=sock, tls=tls is not None)
