"""``create_app(settings)``: the FastAPI application of the guidance service (nothing is built at import)."""

from __future__ import annotations

import logging
import math
from collections.abc import AsyncIterator, Callable, Sequence
from contextlib import AbstractAsyncContextManager, AsyncExitStack, asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from api.errors import InvalidRequest, MissionEnded, MissionNotFound
from api.limits import BodySizeLimit
from api.routes import ROUTERS
from api.service import MissionService
from api.settings import Settings
from mission import EventError, EventStore, OutsideGridError, SpecError, StoreError, StoreUnavailableError

log = logging.getLogger(__name__)
STATIC_DIR = Path(__file__).with_name("static")

DESCRIPTION = """
The MARS guidance service: missions, the PMF (descriptive guidance, a log-scaled heatmap), the person's
recommended path (prescriptive guidance, arrows and an act-here pin), detections, the person's actions, the
event log and the study metrics. A live stream per mission at `/api/v1/missions/{id}/stream` (WebSocket; see
docs/websocket.md).

**Access**: send `Authorization: Bearer <token>` (or `?token=`). The *viewer* token reads; the *operator* token
also creates missions and posts detections, actions and commands. A missing or unknown token is 401; a viewer
token on an operator endpoint is 403.
"""


def _unprocessable(field: str, message: str) -> JSONResponse:
    return JSONResponse({"detail": [{"loc": ["body", field], "msg": message, "type": "value_error"}]}, 422)


def _json_safe(value: Any) -> Any:
    """``value`` with NaN and infinities as strings: a 422 that echoes a NaN input must still render as JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def _install_handlers(app: FastAPI) -> None:
    async def request_invalid(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        return JSONResponse({"detail": _json_safe(jsonable_encoder(exc.errors()))}, 422)

    async def not_found(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, 404)

    async def ended(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, 409)

    async def invalid(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, (InvalidRequest, SpecError))
        return _unprocessable(exc.field, str(exc))

    async def event_error(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": f"not possible now: {exc}"}, 422)

    async def store_error(_: Request, exc: Exception) -> JSONResponse:
        if isinstance(exc, StoreUnavailableError):
            log.error("%s", exc)
            return JSONResponse({"detail": f"{exc}. Nothing of this request was stored; retry once GET "
                                           "/api/v1/health reports ok"}, 503, headers={"Retry-After": "5"})
        if "already exists" in str(exc):
            return JSONResponse({"detail": str(exc)}, 409)
        log.error("event store: %s", exc)
        return JSONResponse({"detail": f"event store error: {exc}"}, 503)

    app.add_exception_handler(RequestValidationError, request_invalid)
    app.add_exception_handler(MissionNotFound, not_found)
    app.add_exception_handler(MissionEnded, ended)
    app.add_exception_handler(InvalidRequest, invalid)
    app.add_exception_handler(SpecError, invalid)
    app.add_exception_handler(EventError, event_error)
    app.add_exception_handler(OutsideGridError, event_error)
    app.add_exception_handler(StoreError, store_error)


Extension = Callable[[MissionService], AbstractAsyncContextManager[object]]


def create_app(settings: Settings, *, service: MissionService | None = None,
               extensions: Sequence[Extension] = ()) -> FastAPI:
    """The app; its lifespan opens the store at ``settings.db_path`` and rebuilds the missions in it.

    Pass ``service`` to run on an existing :class:`MissionService` (its store stays open afterwards).
    ``extensions`` are entered, in order, once the missions are rebuilt and left at shut-down, each called with
    the service: this is where a vehicle adapter starts its links (see ``mars serve --vehicle``).
    """

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[dict[str, Any]]:
        own = service is None
        svc = service
        if svc is None:
            store = EventStore(settings.db_path)
            svc = MissionService(store, queue_size=settings.ws_queue_size, history=settings.ws_history,
                                 live_speedup=settings.live_speedup)
        try:
            await svc.start()
            app.state.service = svc
            async with AsyncExitStack() as stack:
                for extension in extensions:
                    await stack.enter_async_context(extension(svc))
                yield {}
        finally:
            await svc.stop()
            if own:
                svc.store.close()

    app = FastAPI(
        title="MARS guidance service",
        version="1",
        description=DESCRIPTION,
        lifespan=lifespan,
        openapi_url="/openapi.json",
        docs_url="/docs",
        redoc_url=None,
    )
    app.state.settings = settings
    _install_handlers(app)
    for router in ROUTERS:
        app.include_router(router, prefix="/api/v1")
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="viewer")
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    return app
