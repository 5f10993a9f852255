"""A user's text file that cannot be read (missing, a directory, not UTF-8) is refused in one line naming the
path and the cause, by every command that reads one: ``mars eval --maps``, ``mars sweep SPEC``, ``mars bench NAME
--report``; nothing is played, swept or measured first."""

from __future__ import annotations

from pathlib import Path

import pytest

from mars.cli import main
from mars.files import read_text


class Refused(Exception):
    pass


def test_read_text_gives_the_text_or_one_line_saying_why(tmp_path: Path) -> None:
    good = tmp_path / "good.txt"
    good.write_text("héllo\n", encoding="utf-8")
    assert read_text(good, Refused) == "héllo\n"
    latin = tmp_path / "latin.txt"
    latin.write_bytes("h\xe9llo".encode("latin-1"))
    cases = {
        tmp_path / "missing.txt": "--x: cannot read {p}: No such file or directory",
        tmp_path: "--x: cannot read {p}: Is a directory",
        latin: "--x: {p} is not UTF-8 text",
    }
    for path, message in cases.items():
        with pytest.raises(Refused) as info:
            read_text(path, Refused, "--x: ")
        assert str(info.value) == message.format(p=path)


@pytest.fixture
def latin(tmp_path: Path) -> Path:
    path = tmp_path / "latin.txt"
    path.write_bytes(b'{"targets": [[0, 0]]}\xff\n')
    return path


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_eval_maps_sweep_spec_and_bench_report_refuse_a_file_that_is_not_text(
        latin: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    commands = {
        ("eval", "--maps", str(latin), "--no-progress", "--workers", "1"): f"--maps: {latin} is not UTF-8 text",
        ("sweep", str(latin), "--out", str(tmp_path / "out")): f"{latin} is not UTF-8 text",
        ("bench", "planner", "--quick", "--report", str(latin)): f"--report: {latin} is not UTF-8 text",
        ("eval", "--maps", str(tmp_path / "none.jsonl"), "--no-progress"):
            f"--maps: cannot read {tmp_path / 'none.jsonl'}: No such file or directory",
    }
    for argv, message in commands.items():
        assert main(list(argv)) == 2, argv
        assert message in _one_line(capsys), argv
    assert not (tmp_path / "out").exists()  # nothing swept
