"""``WS /api/v1/missions/{id}/stream``: a snapshot (or the missed messages), then numbered updates.

Close codes: 4401 missing/unknown token, 4403 a viewer token asking for another condition, 4404 no such mission,
4400 bad query (e.g. an unknown condition).
The protocol is described in docs/websocket.md.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import time

from fastapi import APIRouter, HTTPException, WebSocket, WebSocketDisconnect

from api.deps import Role, websocket_role
from api.errors import MissionNotFound
from api.hub import ALL_CONDITIONS, CONDITIONS, control, pump

log = logging.getLogger(__name__)
router = APIRouter(tags=["stream"])


def _ctl(type_: str, **data: object) -> str:
    return json.dumps({"type": type_, "data": data}, separators=(",", ":"))


@router.websocket("/missions/{mission_id}/stream")
async def stream(websocket: WebSocket, mission_id: str) -> None:
    await websocket.accept()
    try:
        role = websocket_role(websocket)
    except HTTPException as exc:
        await websocket.close(code=4401, reason=str(exc.detail)[:120])
        return
    try:
        runtime = websocket.app.state.service.get(mission_id)
    except MissionNotFound as exc:
        await websocket.close(code=4404, reason=str(exc)[:120])
        return
    q = websocket.query_params
    condition = q.get("condition")
    if condition is not None and condition not in ALL_CONDITIONS:
        await websocket.close(code=4400, reason=f"condition must be one of {', '.join(CONDITIONS)}")
        return
    if condition is not None and condition != runtime.state.condition and role is not Role.OPERATOR:
        # a headset sees what the study condition allows; only the operator may look through another one
        await websocket.close(code=4403, reason="only the operator token may view another guidance condition")
        return
    since: int | None = None
    if q.get("since") not in (None, ""):
        try:
            since = int(q["since"])
        except ValueError:
            await websocket.close(code=4400, reason="since must be an integer seq")
            return

    hub = runtime.hub
    # attach and build the first messages with no await in between: nothing can slip through
    client = hub.attach(condition or runtime.state.condition)
    client.extra["override"] = condition is not None
    missed = hub.since(since, client.condition) if since is not None else None
    if missed is not None:
        first = [m.text for m in missed]
    else:
        first = [runtime.snapshot_text(client, "connect" if since is None else "resume-gap")]
    client.last_seq = hub.last_seq
    settings = websocket.app.state.settings

    async def receive() -> None:
        # one timeout per incoming message or idle interval (not per outgoing message): an idle stream is pinged
        while True:
            try:
                raw = await asyncio.wait_for(websocket.receive_text(), timeout=settings.ws_ping_interval_s)
            except TimeoutError:
                control(client, _ctl("ping", t_s=time.time()))
                continue
            try:
                msg = json.loads(raw)
                kind = msg.get("type")
            except (ValueError, AttributeError):
                control(client, _ctl("error", detail="messages must be JSON objects with a type"))
                continue
            if kind == "ping":
                control(client, _ctl("pong", t_s=msg.get("t_s"), server_t_s=time.time()))
            elif kind == "resync":
                hub.request_resync(client)
            elif kind != "pong":
                control(client, _ctl("error", detail=f"unknown message type {kind!r}: expected ping, pong or resync"))

    tasks: list[asyncio.Task[None]] = []
    try:
        for text in first:
            await websocket.send_text(text)
        tasks = [
            asyncio.create_task(pump(client, websocket.send_text, runtime.snapshot_text)),
            asyncio.create_task(receive()),
        ]
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for task in done:
            failure = task.exception()
            if failure is not None and not isinstance(failure, (WebSocketDisconnect, RuntimeError, OSError)):
                log.warning("mission %s stream: %r", mission_id, failure)
    except (WebSocketDisconnect, RuntimeError, OSError):
        pass
    finally:
        hub.detach(client)
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(BaseException):
                await task
        with contextlib.suppress(Exception):
            await websocket.close()
