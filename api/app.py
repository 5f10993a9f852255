"""``create_app(settings, service, vehicles)``: the FastAPI application of the guidance service (nothing is built
at import; ``mars.composition`` builds the whole server)."""

from __future__ import annotations

import logging
import math
from collections.abc import AsyncIterator, Callable, Sequence
from contextlib import AbstractAsyncContextManager, AsyncExitStack, asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from swagger_ui_bundle import swagger_ui_path

from api.deps import Vehicles
from api.errors import InvalidRequest, MissionNotFound, MissionOverError
from api.limits import BodySizeLimit
from api.routes import ROUTERS
from api.service import MissionService
from api.settings import Settings
from mission import (
    ActionError,
    EventError,
    NotOwnerError,
    OutsideGridError,
    SpecError,
    StoreError,
    StoreUnavailableError,
    open_store,
)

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


#: A 422 names at most this many problems, each input echoed in at most this many characters.
MAX_ERRORS = 20
MAX_ECHO_CHARS = 120
#: Problems with the whole body or a whole list (too many items, wrong type) come before those inside it.
_FIRST = ("too_long", "too_short", "json_invalid", "model_type", "list_type", "dict_type", "union_tag_invalid",
          "missing", "extra_forbidden")


def _text(value: object) -> str:
    """``value`` as bounded, valid UTF-8 text (lone surrogates escaped)."""
    text = value if isinstance(value, str) else repr(value)
    if len(text) > MAX_ECHO_CHARS:
        text = text[:MAX_ECHO_CHARS] + f"... ({len(text)} characters)"
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def _echo(value: Any) -> Any:
    """A short, flat, JSON-safe echo of an input: never the whole body, never recursive."""
    if value is None or isinstance(value, bool | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, str):
        return _text(value)
    if isinstance(value, dict):
        return _text(f"an object with keys {', '.join(map(str, list(value)[:8]))}" + (", ..." if len(value) > 8 else ""))
    if isinstance(value, list | tuple):
        return f"a list of {len(value)} items"
    return _text(type(value).__name__)


def _bounded_errors(errors: Sequence[Any]) -> list[dict[str, Any]]:
    """Pydantic's errors, the real problem first, at most ``MAX_ERRORS``, each small and valid UTF-8."""
    def rank(e: Any) -> tuple[int, int]:
        kind = e.get("type", "")
        return (_FIRST.index(kind) if kind in _FIRST else len(_FIRST), len(e.get("loc", ())))

    ordered = sorted(errors, key=rank)
    out: list[dict[str, Any]] = []
    for e in ordered[:MAX_ERRORS]:
        item: dict[str, Any] = {"type": _text(e.get("type", "")), "loc": [_echo(x) for x in e.get("loc", ())][:12],
                                "msg": _text(e.get("msg", ""))}
        if "input" in e:
            item["input"] = _echo(e["input"])
        out.append(item)
    if len(ordered) > MAX_ERRORS:
        out.append({"type": "more_errors", "loc": ["body"], "msg": f"and {len(ordered) - MAX_ERRORS} more problems"})
    return out


def _install_handlers(app: FastAPI) -> None:
    async def request_invalid(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        return JSONResponse({"detail": _bounded_errors(exc.errors())}, 422)

    async def not_found(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, 404)

    async def ended(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, 409)

    async def invalid(_: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, (InvalidRequest, SpecError, ActionError))
        return _unprocessable(exc.field, str(exc))

    async def event_error(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": f"not possible now: {exc}"}, 422)

    async def store_error(_: Request, exc: Exception) -> JSONResponse:
        if isinstance(exc, StoreUnavailableError):
            log.error("%s", exc)
            return JSONResponse({"detail": f"{exc}. Nothing of this request was stored; retry once GET "
                                           "/api/v1/health reports ok"}, 503, headers={"Retry-After": "5"})
        if isinstance(exc, NotOwnerError):  # another server owns the mission (a shared PostgreSQL store)
            return JSONResponse({"detail": str(exc), "owner": exc.owner}, 409)
        if "already exists" in str(exc):
            return JSONResponse({"detail": str(exc)}, 409)
        log.error("event store: %s", exc)
        return JSONResponse({"detail": f"event store error: {exc}"}, 503)

    app.add_exception_handler(RequestValidationError, request_invalid)
    app.add_exception_handler(MissionNotFound, not_found)
    app.add_exception_handler(MissionOverError, ended)
    app.add_exception_handler(InvalidRequest, invalid)
    app.add_exception_handler(SpecError, invalid)
    app.add_exception_handler(ActionError, invalid)
    app.add_exception_handler(EventError, event_error)
    app.add_exception_handler(OutsideGridError, event_error)
    app.add_exception_handler(StoreError, store_error)


def _install_docs(app: FastAPI) -> None:
    """``/docs``: Swagger UI from the installed ``swagger-ui-bundle`` package, so it works offline (no CDN)."""
    app.mount("/docs/assets", StaticFiles(directory=swagger_ui_path), name="swagger-ui")

    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/openapi.json", title=f"{app.title} - API docs",
                                   swagger_js_url="/docs/assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs/assets/swagger-ui.css", swagger_favicon_url="/favicon.ico",
                                   swagger_ui_parameters={"validatorUrl": None})  # no badge from an online validator

    app.add_api_route("/docs", docs, methods=["GET"], include_in_schema=False)


Extension = Callable[[MissionService], AbstractAsyncContextManager[object]]


def create_app(settings: Settings, service: MissionService | None = None, vehicles: Vehicles | None = None, *,
               extensions: Sequence[Extension] = ()) -> FastAPI:
    """The app; its lifespan rebuilds the missions of ``service`` (by default a service on a store opened at
    ``settings.db_path``, closed at shut-down; a given service's store stays open), then enters ``vehicles``
    (the adapter that flies the missions, e.g. ``mars serve --vehicle``) and the other adapters (each of
    ``extensions`` is called with the service, e.g. the TAK bridge) until shut-down."""
    if vehicles is not None and service is None:
        raise ValueError("vehicles fly the missions of a given service: pass the service they were built on")

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[dict[str, Any]]:
        own = service is None
        svc = service
        if svc is None:
            store = open_store(str(settings.db_path))
            svc = MissionService(store, queue_size=settings.ws_queue_size, history=settings.ws_history,
                                 live_speedup=settings.live_speedup)
        try:
            await svc.start()
            app.state.service = svc
            async with AsyncExitStack() as stack:
                if vehicles is not None:
                    await stack.enter_async_context(vehicles)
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
        docs_url=None,
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.vehicles = vehicles
    _install_handlers(app)
    for router in ROUTERS:
        app.include_router(router, prefix="/api/v1")
    _install_docs(app)
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="viewer")
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    return app
