"""Dependencies declared by type: the settings, the mission service, the vehicles, and the two access roles.

Tokens travel as ``Authorization: Bearer <token>`` or, where a header cannot be set (a browser's WebSocket, an
``<img src>``), as the ``token`` query parameter. The operator token may do everything the viewer token may.
"""

from __future__ import annotations

import enum
import secrets
from collections.abc import Mapping
from typing import Annotated, Any, Protocol

from fastapi import Depends, HTTPException, Request, WebSocket, status

from api.service import MissionService
from api.settings import Settings


class Vehicles(Protocol):
    """What the app needs of the vehicles that fly its missions (``api.vehicles.VehicleAdapter``): entered by
    the lifespan once the missions are rebuilt, and asked whose turn it is in the missions it flies and how many
    detections it could never store (by reason)."""

    @property
    def unstorable(self) -> Mapping[str, int]: ...

    async def __aenter__(self) -> Any: ...

    async def __aexit__(self, *exc: object) -> None: ...

    def flies(self, mission_id: str) -> bool: ...

    def turn_view(self, mission_id: str) -> dict[str, Any]: ...


class Role(enum.Enum):
    VIEWER = "viewer"
    OPERATOR = "operator"


_HOW = "send 'Authorization: Bearer <token>' or add '?token=<token>'"


def _presented_token(headers: object, query: object) -> str | None:
    auth = headers.get("authorization")  # type: ignore[attr-defined]
    if auth:
        scheme, _, value = auth.partition(" ")
        if scheme.lower() == "bearer" and value.strip():
            return str(value.strip())
        return ""  # present but malformed
    token = query.get("token")  # type: ignore[attr-defined]
    return None if token is None else str(token)


def role_for(settings: Settings, token: str | None) -> Role:
    """The role a token grants; raises 401 when it is missing or unknown."""
    if token is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED, f"missing access token: {_HOW}", headers={"WWW-Authenticate": "Bearer"}
        )
    if secrets.compare_digest(token.encode(), settings.operator_token.encode()):
        return Role.OPERATOR
    if secrets.compare_digest(token.encode(), settings.viewer_token.encode()):
        return Role.VIEWER
    raise HTTPException(
        status.HTTP_401_UNAUTHORIZED,
        "invalid access token: it is neither the operator nor the viewer token of this server",
        headers={"WWW-Authenticate": 'Bearer error="invalid_token"'},
    )


def get_settings(request: Request) -> Settings:
    return request.app.state.settings  # type: ignore[no-any-return]


def get_service(request: Request) -> MissionService:
    return request.app.state.service  # type: ignore[no-any-return]


def get_vehicles(request: Request) -> Vehicles | None:
    return request.app.state.vehicles  # type: ignore[no-any-return]


def require_viewer(request: Request) -> Role:
    return role_for(request.app.state.settings, _presented_token(request.headers, request.query_params))


def require_operator(request: Request) -> Role:
    role = require_viewer(request)
    if role is not Role.OPERATOR:
        raise HTTPException(
            status.HTTP_403_FORBIDDEN,
            "forbidden: this request changes a mission and needs the operator token; the viewer token may only read",
        )
    return role


def websocket_role(websocket: WebSocket) -> Role:
    """The role of a WebSocket client (raises ``HTTPException`` 401; the route turns it into a close code)."""
    return role_for(websocket.app.state.settings, _presented_token(websocket.headers, websocket.query_params))


SettingsDep = Annotated[Settings, Depends(get_settings)]
ServiceDep = Annotated[MissionService, Depends(get_service)]
VehiclesDep = Annotated[Vehicles | None, Depends(get_vehicles)]
ViewerDep = Annotated[Role, Depends(require_viewer)]
OperatorDep = Annotated[Role, Depends(require_operator)]
