"""Errors of :mod:`mavlink_io.files`.

Hierarchy::

    MavlinkIoError                 (mavlink_io.errors)
     +-- MissionFileError          a mission file cannot be read or written (``path``)
          +-- UnknownFormatError   the extension names no format we know (``extension``)
          +-- MalformedFileError   the content is wrong; ``line`` (1-based, or None for JSON) and ``field`` say where

``str()`` is one line that names the file, the place and what is wrong.
"""

from __future__ import annotations

from pathlib import Path

from mavlink_io.errors import MavlinkIoError


class MissionFileError(MavlinkIoError, ValueError):
    """A mission file that cannot be read or written."""

    def __init__(self, path: str | Path, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = str(path)


class UnknownFormatError(MissionFileError):
    def __init__(self, path: str | Path, extension: str, known: tuple[str, ...]) -> None:
        super().__init__(path, f"unknown mission file extension {extension or '(none)'!r}; "
                               f"use one of {', '.join(known)}")
        self.extension = extension


class MalformedFileError(MissionFileError):
    def __init__(self, path: str | Path, message: str, *, line: int | None = None, field: str | None = None) -> None:
        where = ", ".join(p for p in (f"line {line}" if line is not None else "", f"field {field!r}" if field else "")
                          if p)
        super().__init__(path, f"{where}: {message}" if where else message)
        self.line = line
        self.field = field
