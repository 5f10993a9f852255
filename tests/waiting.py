"""Wait for an observable condition with a deadline, instead of sleeping a fixed time and hoping it happened.

The deadline only bounds a hang (a failure names what never happened); how long the wait took is never asserted.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable


async def until(predicate: Callable[[], object], what: str, *, timeout_s: float = 20.0, poll_s: float = 0.01) -> None:
    """Return as soon as ``predicate()`` is true; ``AssertionError`` naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        await asyncio.sleep(poll_s)


def wait_until(predicate: Callable[[], object], what: str, *, timeout_s: float = 20.0, poll_s: float = 0.02) -> None:
    """The blocking form of :func:`until`, for tests that drive threads or child processes."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(poll_s)
