"""What every command that opens a vehicle link shares: the URL check (with the hint for other tools'
spellings) and ``--signing-key``."""

from __future__ import annotations

import argparse
import sys

from mars.cli import CliError

URL_FORMS = ("udpin://HOST:PORT (listen), udpout://HOST:PORT (send to), tcpin://HOST:PORT (listen), "
             "tcpout://HOST:PORT (connect), serial:///dev/DEVICE:BAUD")
SIGNING_HELP = ("MAVLink 2 signing key: a file holding 64 hex digits or a passphrase (mode 600), or env:NAME "
                "for an environment variable; never the key itself. Frames without a good signature are refused")


def add_signing_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--signing-key", default=None, metavar="FILE|env:NAME", help=SIGNING_HELP)


def check_url(text: str, flag: str) -> str:
    """``text`` in MAVSDK's form (a hint on stderr when it was written in another tool's spelling)."""
    from mavlink_io.errors import UrlError
    from mavlink_io.urls import parse_url

    try:
        url = parse_url(text)
    except UrlError as exc:
        raise CliError(f"{flag}: {exc}") from None
    if url.note:
        print(f"note: {flag}: {url.note}", file=sys.stderr)
    return str(url)


def signing_key(args: argparse.Namespace) -> bytes | None:
    from mavlink_io.errors import SigningKeyError
    from mavlink_io.signing import load_key

    spec = getattr(args, "signing_key", None)
    if spec is None:
        return None
    try:
        return load_key(spec)
    except SigningKeyError as exc:
        raise CliError(f"--signing-key: {exc}") from None
