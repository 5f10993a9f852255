"""``mars serve``: the guidance service (REST, WebSocket, viewer) on one event store.

Tokens come from ``--operator-token``/``--viewer-token``, else ``MARS_OPERATOR_TOKEN``/``MARS_VIEWER_TOKEN``,
else random ones printed at start-up. ``--vehicle URL`` (repeatable) flies real or simulated vehicles (the vehicle
adapter, :mod:`api.vehicles`); without it the missions' drones are simulated. The server is built by
:func:`mars.composition.build`, as ``mars demo``'s is.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.commands import _tak
from mars.commands._link import URL_FORMS, add_signing_option, check_url, signing_key
from mars.composition import build, listen
from mars.tls import TlsFiles, check_files, self_signed

log = logging.getLogger(__name__)


def register(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "serve",
        help="run the guidance service: REST + WebSocket API and the browser viewer",
        description="Serve missions from an event store: REST under /api/v1, the stream, and the viewer at /.",
    )
    p.add_argument("--vehicle", action="append", default=[], metavar="URL",
                   help=f"vehicle connection (repeatable): {URL_FORMS}")
    p.add_argument("--db", default=None, metavar="FILE|URL",
                   help="event store: a SQLite file, or postgresql://USER@HOST[:PORT]/DB for a command post "
                        "(default: $MARS_DB or mars.db)")
    p.add_argument("--basemap", default=None, metavar="FILE|URL",
                   help="the viewer's base map: a raster .pmtiles or .mbtiles archive (served offline by MARS), or "
                        "an XYZ tile URL template such as https://tile.example/{z}/{x}/{y}.png")
    p.add_argument("--host", default=None, help="bind address (default: $MARS_HOST or 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="TCP port, 0 for any free one (default: $MARS_PORT or 8000)")
    p.add_argument("--operator-token", default=None, help="token for writes (default: $MARS_OPERATOR_TOKEN or random)")
    p.add_argument("--viewer-token", default=None, help="token for reads (default: $MARS_VIEWER_TOKEN or random)")
    tls = p.add_argument_group("HTTPS (a headset's browser offers WebXR only to https:// or localhost)")
    tls.add_argument("--tls-cert", default=None, metavar="FILE", help="serve HTTPS with this PEM certificate")
    tls.add_argument("--tls-key", default=None, metavar="FILE", help="the certificate's PEM private key")
    tls.add_argument("--tls-self-signed", action="store_true",
                     help="serve HTTPS with a self-signed certificate made at start (the headset asks once to accept "
                          "it; check the printed fingerprint)")
    shared = p.add_argument_group("several servers on one PostgreSQL store (a command post; docs/scale.md)")
    shared.add_argument("--server-id", default=None, metavar="ID",
                        help="this server's name on the database: it owns the missions it creates, and a restart "
                             "with the same ID owns them again at once (default: host, pid and a random part)")
    shared.add_argument("--lease-s", type=float, default=None, metavar="S",
                        help="seconds a mission's lease lasts without renewal: another server may take the mission "
                             "over that long after this one stopped (default: 15)")
    add_signing_option(p)
    _tak.add_arguments(p)
    p.set_defaults(func=run)


# settings fields that have a flag here: errors name the flag the user typed
_FLAGS = {"port": "--port", "host": "--host", "db_path": "--db", "operator_token": "--operator-token",
          "viewer_token": "--viewer-token"}


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _tls(args: argparse.Namespace, host: str) -> tuple[TlsFiles | None, tempfile.TemporaryDirectory[str] | None]:
    """The certificate and key to serve HTTPS with (and the folder of a self-signed pair, removed at the end)."""
    if args.tls_self_signed:
        if args.tls_cert or args.tls_key:
            raise CliError("--tls-self-signed and --tls-cert/--tls-key exclude each other")
        folder = tempfile.TemporaryDirectory(prefix="mars-tls-")
        return self_signed(Path(folder.name), host), folder
    if bool(args.tls_cert) != bool(args.tls_key):
        raise CliError("--tls-cert and --tls-key go together")
    if args.tls_cert:
        try:
            return check_files(args.tls_cert, args.tls_key), None
        except ValueError as exc:
            raise CliError(str(exc)) from None
    return None, None


def run(args: argparse.Namespace) -> int:
    import os

    from api.errors import SettingsError
    from api.settings import Settings
    from mission.storage import redact

    given = {k: os.environ.get(v) for k, v in (("op", "MARS_OPERATOR_TOKEN"), ("view", "MARS_VIEWER_TOKEN"))}
    try:
        settings = Settings.from_env(operator_token=args.operator_token, viewer_token=args.viewer_token,
                                     db_path=args.db, host=args.host, port=args.port)
    except SettingsError as exc:
        flag = _FLAGS.get(exc.field)
        raise CliError(f"{flag}{str(exc)[len(exc.field):]}" if flag else str(exc)) from None
    except ValueError as exc:
        raise CliError(str(exc)) from None
    # a bad URL or key is refused before anything starts, not as a traceback from the lifespan
    urls = [check_url(url, "--vehicle") for url in args.vehicle]
    key = signing_key(args)
    if key is not None and not urls:
        raise CliError("--signing-key signs vehicle links: it needs --vehicle URL")
    basemap = None
    if args.basemap is not None:  # checked before anything starts: a bad archive is a start-up error
        from api.basemap import BasemapError, open_basemap

        try:
            basemap = open_basemap(args.basemap)
        except BasemapError as exc:
            raise CliError(str(exc)) from None
    tls_files, tls_dir = _tls(args, settings.host)
    tak = _tak.extension(args)
    deployment = build(settings, listen(settings.host, settings.port), vehicle_urls=urls,
                       vehicle_options={"signing_key": key} if key is not None else None,
                       extensions=[tak] if tak is not None else (), basemap=basemap,
                       tls=(str(tls_files.cert), str(tls_files.key)) if tls_files is not None else None,
                       server_id=args.server_id, lease_s=args.lease_s)
    base = deployment.url
    # SIGTERM (systemd, docker stop) stops like Ctrl-C: uvicorn shuts down, re-raises the signal, and this handler
    # turns it into the KeyboardInterrupt below, so the store is closed and "stopped" printed (was: exit 143)
    with contextlib.suppress(ValueError):  # not the main thread: leave signals alone
        signal.signal(signal.SIGTERM, _interrupt)
    try:
        server_id = getattr(deployment.store, "server_id", None)
        print(f"mars serve: listening on {base} (store {redact(str(settings.db_path))}"
              f"{f', server id {server_id}' if server_id else ''})", file=sys.stderr)
        if tls_files is not None:
            print(f"mars serve: HTTPS certificate {tls_files.cert} (SHA-256 {tls_files.fingerprint()})",
                  file=sys.stderr)
        elif settings.host not in ("127.0.0.1", "::1", "localhost"):
            print(f"mars serve: warning: {settings.host} is reachable from the network and this server speaks plain "
                  "HTTP: tokens and guidance travel unencrypted (put a TLS proxy in front)", file=sys.stderr)
        if not args.operator_token and not given["op"]:
            print(f"mars serve: operator token {settings.operator_token}", file=sys.stderr)
        if not args.viewer_token and not given["view"]:
            print(f"mars serve: viewer token {settings.viewer_token}", file=sys.stderr)
        # links that work as printed when this run made the token up (it is printed above anyway); a token the
        # user gave stays theirs to paste
        if not args.operator_token and not given["op"]:
            token = settings.operator_token
        elif not args.viewer_token and not given["view"]:
            token = settings.viewer_token
        else:
            token = "<token>"
        print(f"mars serve: viewer {base}/?token={token}; headset (WebXR) {base}/xr/?token={token}; API docs "
              f"{base}/docs", file=sys.stderr)
        sys.stderr.flush()
        deployment.server.run(sockets=[deployment.sock])
    except KeyboardInterrupt:  # uvicorn shuts down cleanly, then re-raises the Ctrl-C: stopping is not an error
        pass
    finally:
        deployment.close()
        if tls_dir is not None:
            tls_dir.cleanup()
    print("mars serve: stopped", file=sys.stderr)
    return 0
