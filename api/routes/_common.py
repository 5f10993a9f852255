"""What every mission route shares: documented error responses."""

from __future__ import annotations

from typing import Any

from api.schemas.status import ErrorOut

READ_ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorOut, "description": "missing or unknown token"},
    404: {"model": ErrorOut, "description": "no such mission"},
}
WRITE_ERRORS: dict[int | str, dict[str, Any]] = {
    **READ_ERRORS,
    400: {"model": ErrorOut, "description": "the body is not valid JSON"},
    403: {"model": ErrorOut, "description": "the viewer token may not change a mission"},
    409: {"model": ErrorOut, "description": "the mission has ended"},
    413: {"model": ErrorOut, "description": "request body too large"},
}
