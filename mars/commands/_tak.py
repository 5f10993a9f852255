"""The ``--tak`` options that ``mars serve`` and ``mars demo`` share (docs/tak.md)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from mars.cli import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("TAK bridge (docs/tak.md)")
    g.add_argument("--tak", action="append", default=[], metavar="URL",
                   help="publish to a TAK server or mesh: tcp://HOST:PORT, tls://HOST:PORT, udp://HOST:PORT or "
                        "udp+multicast://239.2.3.1:6969 (repeatable)")
    g.add_argument("--tak-cert", metavar="FILE", help="tls://: client certificate (PEM or .p12) the server issued")
    g.add_argument("--tak-key", metavar="FILE", help="tls://: the certificate's private key (PEM)")
    g.add_argument("--tak-ca", metavar="FILE", help="tls://: CA certificate(s) that signed the server's certificate")
    g.add_argument("--tak-cert-password", metavar="TEXT", help="tls://: password of the key or .p12 "
                                                              "(default: $MARS_TAK_CERT_PASSWORD)")
    g.add_argument("--tak-proto", choices=("auto", "0", "1"), default="auto",
                   help="TAK protocol: 0 XML, 1 protobuf, auto (XML, protobuf when a server offers it; default)")
    g.add_argument("--tak-multicast-if", metavar="ADDR", help="udp+multicast://: local interface address")
    g.add_argument("--tak-detection-type", action="append", default=[], metavar="COT_TYPE",
                   help="markers of this CoT type (prefix) placed in a grid are detections (default a-h-G)")
    g.add_argument("--tak-stale", type=float, default=90.0, metavar="S",
                   help="seconds an item stays on TAK maps without a refresh (default 90)")


def extension(args: argparse.Namespace) -> Any:
    """The ``create_app`` extension for ``--tak``, or ``None``; a bad URL or file is one clear ``CliError``."""
    if not args.tak:
        return None
    from api.tak import PublishOptions, TakEndpoint, TakOptions, TakUrlError, attach

    for name in ("tak_cert", "tak_key", "tak_ca"):
        path = getattr(args, name)
        if path is not None and not os.path.isfile(path):
            raise CliError(f"--{name.replace('_', '-')}: no such file: {path}")
    if not 3.0 <= args.tak_stale <= 86400:
        raise CliError(f"--tak-stale: expected 3 to 86400 seconds, got {args.tak_stale}")
    password = args.tak_cert_password or os.environ.get("MARS_TAK_CERT_PASSWORD")
    try:
        endpoints = [TakEndpoint.parse(url, cert=args.tak_cert, key=args.tak_key, ca=args.tak_ca, password=password,
                                       proto=args.tak_proto, multicast_if=args.tak_multicast_if) for url in args.tak]
    except TakUrlError as exc:
        raise CliError(f"--tak: {exc}") from None
    options = TakOptions(endpoints=endpoints, publish=PublishOptions(stale_s=args.tak_stale),
                         detection_types=tuple(args.tak_detection_type) or ("a-h-G",))
    return lambda service: attach(service, options)
