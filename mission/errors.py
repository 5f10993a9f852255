"""Errors of the mission core.

Hierarchy::

    MissionError
     +-- SpecError          an invalid grid, sensor or mission spec; ``field`` names the culprit
     +-- OutsideGridError   a position or cell that is not on the grid
     +-- EventError         an event that cannot be applied to the state (``expected``/``got``)
     +-- StoreError         the event store is unusable (wrong schema, closed, corrupt row)
          +-- StoreBusyError         another writer holds the store (one writer per store)
          +-- StoreUnavailableError  a write could not be made durable (disk full, file deleted); ``reason``
          +-- NotOwnerError          another server holds the mission's lease (a shared PostgreSQL store)
     +-- ActionError        a person's action the game's rules refuse; ``field`` is "action" or "outcome"
"""

from __future__ import annotations


class MissionError(Exception):
    """Base of every error raised by :mod:`mission`."""


class SpecError(MissionError, ValueError):
    """An invalid specification; ``field`` is the name of the offending field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class OutsideGridError(MissionError, ValueError):
    """A cell or position outside the grid."""


class EventError(MissionError, ValueError):
    """An event that does not fit the state it is applied to."""


class StoreError(MissionError):
    """The event store cannot be used."""


class StoreBusyError(StoreError):
    """Another process already writes to this store."""


class StoreUnavailableError(StoreError):
    """A write could not be made durable; nothing of it was acknowledged. ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"event store unavailable: {reason}")
        self.reason = reason


class NotOwnerError(StoreError):
    """A write to a mission whose lease another server holds; nothing was written. ``owner`` names it."""

    def __init__(self, mission_id: str, owner: str, message: str | None = None) -> None:
        super().__init__(message or (
            f"mission {mission_id!r} is owned by server {owner!r}; this server serves it read-only: send changes to "
            f"that server, or take the mission over (POST /api/v1/missions/{mission_id}/takeover) once its lease "
            "expired"))
        self.mission_id = mission_id
        self.owner = owner


class ActionError(MissionError, ValueError):
    """A person's action the rules refuse (off the grid, on a resolved cell, while paused ...)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
