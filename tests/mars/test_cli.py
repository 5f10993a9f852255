from __future__ import annotations

import subprocess
import sys

from mars import __version__
from mars.cli import main


def test_version_prints_and_exits_zero(capsys: object) -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "--version"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"mars {__version__}"


def test_help_lists_usage() -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert "usage: mars" in proc.stdout


def test_unknown_command_is_an_error() -> None:
    proc = subprocess.run([sys.executable, "-m", "mars", "no-such-command"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "invalid choice" in proc.stderr


def test_no_command_prints_help() -> None:
    assert main([]) == 0
