"""Reading a user's text file (a spec, a maps file, a report) or refusing it in one line that says why."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


def read_text(path: Path, error: Callable[[str], Exception], prefix: str = "") -> str:
    """The UTF-8 text of ``path``; else ``error(prefix + why)`` is raised, ``why`` naming the path and the cause
    (``cannot read P: No such file or directory``, ``P is not UTF-8 text``)."""
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{prefix}cannot read {path}: {exc.strerror or type(exc).__name__}") from None
    except UnicodeDecodeError:
        raise error(f"{prefix}{path} is not UTF-8 text") from None


__all__ = ["read_text"]
