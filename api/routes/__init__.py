"""One router per resource; :data:`ROUTERS` is mounted under ``/api/v1`` by :func:`api.app.create_app`."""

from api.routes import (actions, area, detections, events, guidance, health, leases, metrics, missions, pmf, stream,
                        turn, vehicles)

ROUTERS = [health.router, missions.router, pmf.router, guidance.router, detections.router, actions.router,
           events.router, metrics.router, vehicles.router, turn.router, stream.router, area.router,
           leases.router]

__all__ = ["ROUTERS"]
