"""Errors of the planner.

Hierarchy::

    PlannerError
     +-- ConfigError      an invalid hyper-parameter; ``field`` names it
     +-- PlanningError    a plan cannot be made for this state (no person, agent off the grid, ...)
"""

from __future__ import annotations


class PlannerError(Exception):
    """Base of every error raised by :mod:`planner`."""


class ConfigError(PlannerError, ValueError):
    """An invalid :class:`planner.PlannerConfig` field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class PlanningError(PlannerError, ValueError):
    """The state cannot be planned for (an agent off the grid, nothing to plan, ...)."""
