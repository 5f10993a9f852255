"""``mars setup-signing --to URL --new-key FILE``: give a vehicle a MAVLink 2 signing key (SETUP_SIGNING)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from mars.cli import CliError
from mars.commands._link import SIGNING_HELP
from mars.commands.upload import add_connection_options, run_vehicle


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "setup-signing", help="give a vehicle a MAVLink 2 signing key (SETUP_SIGNING)",
        description="Send SETUP_SIGNING with the new key to the vehicle and wait until it signs its heartbeats "
                    "with it. Do this over a link you trust (USB, or a radio in the workshop): the message "
                    "carries the key in the clear. A vehicle that holds a key already takes a new one only over a "
                    "link signed with the old one (--signing-key). Afterwards pass the new key as --signing-key "
                    "to mars serve, upload, fly and download.",
        epilog="example: mars setup-signing --to serial:///dev/ttyACM0:115200 --new-key ~/.mars/fleet.key")
    add_connection_options(p, flag="--to")
    p.add_argument("--new-key", required=True, metavar="FILE|env:NAME", help=f"the key to give: {SIGNING_HELP}")
    p.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for a heartbeat signed with the new key (default 5)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from mavlink_io.errors import SigningKeyError
    from mavlink_io.key_setup import setup_signing
    from mavlink_io.signing import load_key

    if args.backend != "ours":
        raise CliError("--backend mavsdk cannot send SETUP_SIGNING; use the default backend")
    try:
        key = load_key(args.new_key)
    except SigningKeyError as exc:
        raise CliError(f"--new-key: {exc}") from None
    if not 0 < args.timeout <= 300:
        raise CliError(f"--timeout must be in (0, 300] seconds, got {args.timeout}")

    async def job(client: Any) -> int:
        await setup_signing(client.link, client.system_id, key, timeout_s=args.timeout)
        return int(client.system_id)

    sysid = run_vehicle(args, job)
    print(f"vehicle {sysid} signs with the new key; pass it as --signing-key from now on")
    print("setup-signing: done", file=sys.stderr)
    return 0
