"""The guidance service: the running missions, their REST API and WebSocket stream, and the browser viewer.

Build it with :func:`create_app` from :class:`Settings`; :class:`MissionService` is the part a vehicle adapter
talks to (see docs/api.md, "Vehicle adapters").
"""

from api.app import create_app
from api.service import MissionRuntime, MissionService
from api.settings import Settings

__all__ = ["MissionRuntime", "MissionService", "Settings", "create_app"]
