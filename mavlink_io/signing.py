"""MAVLink 2 message signing: the key, signing what we send, and checking what we receive.

Signing what we send is pymavlink's (``MAVLink.signing``; :func:`sign_outgoing`). Checking a received frame
(:class:`FrameVerifier`) first compares the signature (SHA-256 of key + frame, 6 bytes, as the MAVLink spec
defines it) and only then hands the frame to pymavlink's ``check_signature`` for the timestamp rules (per
``(link id, system, component)`` stream the timestamp must grow; a new stream may be at most a minute behind).
The order matters: pymavlink records a stream's timestamp before it compares the signature, so a forged frame
carrying a far-future timestamp would otherwise make every genuine frame after it look like a replay.

Keys are 32 bytes. :func:`load_key` reads them from a file or an environment variable (``env:NAME``), never
from the command line: either 64 hex digits or a passphrase, whose SHA-256 is the key (MAVProxy's
``signing setup PASSPHRASE`` and QGroundControl derive the key the same way).
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
import time
from collections.abc import Mapping
from enum import Enum
from pathlib import Path

from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import SigningKeyError

#: The signing timestamp counts 10 microsecond units since 2015-01-01 00:00 UTC.
EPOCH_2015_S = 1420070400
SIGNATURE_LEN = 13  # link id (1), timestamp (6), signature (6)
ENV_PREFIX = "env:"


class Verdict(str, Enum):
    OK = "ok"
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAY = "old timestamp"  # a replayed frame, or a new stream more than a minute behind


def signing_timestamp(now_s: float | None = None) -> int:
    """The signing clock for the wall time ``now_s`` (default: now)."""
    return max(1, int(((time.time() if now_s is None else now_s) - EPOCH_2015_S) * 100_000))


def key_from_text(text: str) -> bytes:
    """64 hex digits are the key itself; anything else is a passphrase and the key is its SHA-256."""
    text = text.strip()
    if not text:
        raise SigningKeyError("the signing key is empty")
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def load_key(spec: str, *, environ: Mapping[str, str] | None = None) -> bytes:
    """The key named by ``spec``: ``env:NAME`` (an environment variable) or a file's path. A file others may
    read is refused (like ssh's private keys). Errors never include the key."""
    env = os.environ if environ is None else environ
    if spec.startswith(ENV_PREFIX):
        name = spec[len(ENV_PREFIX):]
        if not name:
            raise SigningKeyError("env: needs a variable name (--signing-key env:MARS_SIGNING_KEY)")
        value = env.get(name)
        if value is None:
            raise SigningKeyError(f"environment variable {name} is not set")
        return key_from_text(value)
    path = Path(spec)
    if not path.is_file():
        # a value without a path separator may be a key typed on the command line: it is not echoed
        shown = repr(spec) if os.sep in spec else "(the value is not shown)"
        raise SigningKeyError(f"no key file {shown}: --signing-key takes a file or env:NAME, never the key itself")
    mode = path.stat().st_mode
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SigningKeyError(f"key file {spec} is readable by others (mode {stat.S_IMODE(mode):o}); "
                              f"chmod 600 {spec}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningKeyError(f"cannot read key file {spec}: {exc.__class__.__name__}") from None
    return key_from_text(text)


def sign_outgoing(mav: mavlink.MAVLink, key: bytes | None, *, link_id: int = 0) -> None:
    """Sign every frame ``mav`` packs from now on with ``key`` (``None``: stop signing)."""
    if key is None:
        mav.signing.secret_key = None
        mav.signing.sign_outgoing = False
        return
    _check_key(key)
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = max(mav.signing.timestamp, signing_timestamp())


def _check_key(key: bytes) -> None:
    if not isinstance(key, bytes) or len(key) != 32:
        raise SigningKeyError("a signing key is 32 bytes")


class FrameVerifier:
    """Checks whole frames against one key; counts what it refused (``refused[verdict]``)."""

    def __init__(self, key: bytes) -> None:
        _check_key(key)
        self.key = key
        self._mav = mavlink.MAVLink(None)
        self._mav.signing.secret_key = key
        self._mav.signing.timestamp = signing_timestamp()
        self.accepted = 0
        self.refused: dict[Verdict, int] = {v: 0 for v in Verdict if v is not Verdict.OK}

    def check(self, frame: bytes) -> Verdict:
        verdict = self._verdict(frame)
        if verdict is Verdict.OK:
            self.accepted += 1
        else:
            self.refused[verdict] += 1
        return verdict

    def _verdict(self, frame: bytes) -> Verdict:
        if len(frame) < 12 + SIGNATURE_LEN or frame[0] != mavlink.PROTOCOL_MARKER_V2 \
                or not frame[2] & mavlink.MAVLINK_IFLAG_SIGNED:
            return Verdict.UNSIGNED
        if hashlib.sha256(self.key + frame[:-6]).digest()[:6] != frame[-6:]:
            return Verdict.BAD_SIGNATURE
        if not self._mav.check_signature(bytearray(frame), frame[5], frame[6]):
            return Verdict.REPLAY
        return Verdict.OK

    @property
    def refused_total(self) -> int:
        return sum(self.refused.values())
