"""What a newcomer tripped on at the command line (issue 11, item 11)."""

from __future__ import annotations

import asyncio
import re
import sys
from pathlib import Path

import pytest

from mars.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("argv", [["serve", "--bogus"], ["plan", "--origin", "47,8", "-o", "x.plan", "--nope"],
                                  ["replay", "x.db", "--colour"]])
def test_an_unknown_flag_names_the_subcommand(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"mars {argv[0]}: error: unrecognized arguments: {argv[-1]}"), err
    assert f"see 'mars {argv[0]} --help'" in err


async def _sim_port() -> tuple[asyncio.subprocess.Process, int]:
    proc = await asyncio.create_subprocess_exec(sys.executable, "-m", "mars", "sim", "--url", "udpin://127.0.0.1:0",
                                                cwd=ROOT, stdout=asyncio.subprocess.PIPE,
                                                stderr=asyncio.subprocess.DEVNULL)
    assert proc.stdout is not None
    line = (await asyncio.wait_for(proc.stdout.readline(), 60)).decode()
    found = re.search(r"local port (\d+)", line)
    assert found, line
    return proc, int(found.group(1))


@pytest.mark.integration
@pytest.mark.timeout(180)
def test_backend_mavsdk_keeps_mavsdk_lines_off_stderr_unless_verbose(tmp_path: Path) -> None:
    async def main_() -> None:
        sim, port = await _sim_port()
        try:
            for verbose in ([], ["-v"]):
                done = await asyncio.create_subprocess_exec(
                    sys.executable, "-m", "mars", *verbose, "download", "--backend", "mavsdk", "--from",
                    f"udpout://127.0.0.1:{port}", "-o", str(tmp_path / "m.plan"), cwd=ROOT,
                    stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE)
                _, err_bytes = await asyncio.wait_for(done.communicate(), 90)
                err = err_bytes.decode()
                if verbose:
                    assert "MAVSDK version" in err, err
                else:  # the simulator has no mission: one clear line, and nothing of MAVSDK's
                    assert err.strip().splitlines() == [
                        f"mars download: error: MissionFileError: {tmp_path / 'm.plan'}: the mission has no items"], err
        finally:
            sim.terminate()
            await sim.wait()

    asyncio.run(main_())
