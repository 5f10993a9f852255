"""Settings of the guidance service: a frozen dataclass that fails fast, read from the environment on request.

Nothing is read at import time: call :meth:`Settings.from_env` (the CLI does) or build one directly (tests do).
The environment variables, their meaning and defaults are listed in docs/api.md ("Settings").
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from api.errors import SettingsError

_MIN_TOKEN_CHARS = 8


def _new_token() -> str:
    return secrets.token_urlsafe(18)


@dataclass(frozen=True, slots=True)
class Settings:
    """Validated settings; ``operator_token`` and ``viewer_token`` must differ."""

    operator_token: str = field(default_factory=_new_token, repr=False)
    viewer_token: str = field(default_factory=_new_token, repr=False)
    #: the event store: a SQLite file (the embedded default) or a ``postgresql://`` URL (kept as a string)
    db_path: Path | str = Path("mars.db")
    host: str = "127.0.0.1"
    port: int = 8000
    max_body_bytes: int = 1 << 20
    ws_queue_size: int = 64
    ws_history: int = 1024
    ws_ping_interval_s: float = 20.0
    #: 256 x 256: a plan takes about a second there on this 2-core machine; beyond, re-planning after every input
    #: stops being interactive (a GridSpec alone allows 4096 x 4096).
    max_grid_cells: int = 256 * 256
    #: Live-paced simulated missions: the simulated drones fly this many times faster than cruise speed.
    live_speedup: float = 1.0
    #: A request that has not arrived whole this long after the connection opened (or the last response) gets 408.
    request_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("operator_token", "viewer_token"):
            value = getattr(self, name)
            if not isinstance(value, str) or len(value) < _MIN_TOKEN_CHARS:
                raise SettingsError(name, f"must be a string of at least {_MIN_TOKEN_CHARS} characters")
        if self.operator_token == self.viewer_token:
            raise SettingsError("viewer_token", "must differ from operator_token")
        if not str(self.db_path).startswith(("postgresql://", "postgres://")):
            object.__setattr__(self, "db_path", Path(self.db_path))
        if not 0 <= int(self.port) <= 65535:
            raise SettingsError("port", f"must be in [0, 65535], got {self.port}")
        for name, low in (("max_body_bytes", 1024), ("ws_queue_size", 4), ("ws_history", 16), ("max_grid_cells", 1)):
            if int(getattr(self, name)) < low:
                raise SettingsError(name, f"must be at least {low}, got {getattr(self, name)}")
        if not 0.01 <= self.live_speedup <= 1000:
            raise SettingsError("live_speedup", f"must be in [0.01, 1000], got {self.live_speedup}")
        if not 0.05 <= self.request_timeout_s <= 3600:
            raise SettingsError("request_timeout_s", f"must be in [0.05, 3600], got {self.request_timeout_s}")
        if not self.ws_ping_interval_s > 0:
            raise SettingsError("ws_ping_interval_s", f"must be positive, got {self.ws_ping_interval_s}")

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: object) -> Settings:
        """Settings from ``environ`` (default ``os.environ``); keyword ``overrides`` win (``None`` = not given)."""
        env = os.environ if environ is None else environ
        values: dict[str, object] = {}
        table: dict[str, tuple[str, type]] = {
            "operator_token": ("MARS_OPERATOR_TOKEN", str),
            "viewer_token": ("MARS_VIEWER_TOKEN", str),
            "db_path": ("MARS_DB", str),
            "host": ("MARS_HOST", str),
            "port": ("MARS_PORT", int),
            "max_body_bytes": ("MARS_MAX_BODY_BYTES", int),
            "ws_queue_size": ("MARS_WS_QUEUE", int),
            "ws_history": ("MARS_WS_HISTORY", int),
            "ws_ping_interval_s": ("MARS_WS_PING_S", float),
            "max_grid_cells": ("MARS_MAX_GRID_CELLS", int),
            "live_speedup": ("MARS_LIVE_SPEEDUP", float),
            "request_timeout_s": ("MARS_REQUEST_TIMEOUT_S", float),
        }
        for name, (var, kind) in table.items():
            raw = env.get(var)
            if raw is None or raw == "":
                continue
            try:
                values[name] = kind(raw)
            except ValueError:
                raise SettingsError(name, f"{var}={raw!r} is not a valid {kind.__name__}") from None
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)  # type: ignore[arg-type]

    def with_(self, **changes: object) -> Settings:
        return replace(self, **changes)  # type: ignore[arg-type]
