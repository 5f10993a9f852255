"""``mars serve --tak ...`` as a subprocess for the tests: started, its URL read from stderr, stopped by SIGTERM."""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import signal
import sys
from collections.abc import AsyncIterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OPERATOR, VIEWER = "tak-operator-1", "tak-viewer-1"
OP = {"Authorization": f"Bearer {OPERATOR}"}


@contextlib.asynccontextmanager
async def mars_serve(db: Path, *args: str) -> AsyncIterator[str]:
    """The service's base URL while it runs."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("MARS_")}
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(db), "--operator-token", OPERATOR,
        "--viewer-token", VIEWER, *args, cwd=ROOT, env=env, stdout=asyncio.subprocess.DEVNULL,
        stderr=asyncio.subprocess.PIPE)
    assert proc.stderr is not None
    lines: list[str] = []
    try:
        async with asyncio.timeout(60):
            while not (m := re.search(r"listening on (http://\S+)", "".join(lines))):
                line = (await proc.stderr.readline()).decode()
                if not line:
                    raise RuntimeError("mars serve exited: " + "".join(lines))
                lines.append(line)
        drain = asyncio.create_task(proc.stderr.read())
        yield m.group(1)
    finally:
        if proc.returncode is None:
            proc.send_signal(signal.SIGTERM)
            async with asyncio.timeout(30):
                await proc.wait()
        with contextlib.suppress(Exception):
            await drain
