"""Errors of the guidance service; the app's exception handlers turn them into HTTP responses.

Hierarchy::

    ApiError
     +-- SettingsError        invalid settings (``field`` names the culprit); raised at start-up
     +-- MissionNotFound      no mission with that id                                  -> 404
     +-- MissionOverError     an action or detection after the mission ended           -> 409
     +-- InvalidRequest       a request that is well-formed but not possible (``field``) -> 422

Errors of :mod:`mission` (``SpecError``, ``OutsideGridError``, ``EventError``) are mapped to 422 as well.
"""

from __future__ import annotations


class ApiError(Exception):
    """Base of every error raised by :mod:`api`."""


class SettingsError(ApiError, ValueError):
    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class MissionNotFound(ApiError, LookupError):
    def __init__(self, mission_id: str) -> None:
        super().__init__(f"no mission with id {mission_id!r}")
        self.mission_id = mission_id


class MissionOverError(ApiError):
    def __init__(self, mission_id: str, reason: str = "") -> None:
        detail = f" ({reason})" if reason else ""
        super().__init__(f"mission {mission_id!r} has ended{detail}; it accepts no more actions or detections")
        self.mission_id = mission_id


class InvalidRequest(ApiError, ValueError):
    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
