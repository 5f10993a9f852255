"""An asyncio event loop in a thread: synchronous test code (hypothesis, subprocesses) drives in-process
asyncio peers (the simulated fleet, a Link) that keep running while the test blocks."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


class LoopThread:
    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, name="hardening-loop", daemon=True)
        self.thread.start()

    def run(self, coro: Coroutine[Any, Any, T], timeout_s: float = 10.0) -> T:
        """``coro``'s result, run on the loop; after ``timeout_s`` it is cancelled (it does not run on behind the
        test's back) and ``TimeoutError`` raised."""
        future = asyncio.run_coroutine_threadsafe(coro, self.loop)
        try:
            return future.result(timeout_s)
        except TimeoutError:
            future.cancel()
            raise TimeoutError(f"{getattr(coro, '__qualname__', coro)} did not finish in {timeout_s:g} s") from None

    def close(self) -> None:
        """Cancel whatever still runs on the loop (a failed test's clients and peers), let it unwind, stop."""

        async def cancel_all() -> None:
            tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
            for task in tasks:
                task.cancel()
            if tasks:
                await asyncio.wait(tasks, timeout=20)

        try:
            asyncio.run_coroutine_threadsafe(cancel_all(), self.loop).result(30)
        finally:
            self.loop.call_soon_threadsafe(self.loop.stop)
            self.thread.join(timeout=30)
            if not self.thread.is_alive():
                self.loop.close()
