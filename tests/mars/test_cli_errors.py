"""Bad arguments to every ``mars`` command: a non-zero exit, exactly one line on stderr naming the problem, no
traceback, and nothing done before the arguments were checked (no vehicle contacted, no file written).

Most cases run in-process through :func:`mars.cli.main` (fast); a few run ``python -m mars`` as a real process
for what only a process shows (the exit status, a traceback printed by a library, a closed pipe, Ctrl-C).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from mars.cli import main

pytestmark = pytest.mark.timeout(180)


@pytest.fixture(scope="module")
def silent_port() -> Iterator[int]:
    """A loopback UDP port that is bound (so nobody else takes it) and never answers: no vehicle there."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        yield sock.getsockname()[1]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("cli-errors")
    plan = root / "m.plan"
    assert main(["plan", "--grid", "3x2", "--origin", "47.3977,8.5456", "-o", str(plan)]) == 0
    junk = root / "junk.db"
    junk.write_bytes(b"this is not an SQLite database\n" * 20)
    geojson = root / "m.geojson"
    assert main(["plan", "--grid", "3x2", "--origin", "47.3977,8.5456", "-o", str(geojson)]) == 0
    return {"dir": root, "plan": plan, "junk": junk, "geojson": geojson, "missing_dir": root / "no-such-dir"}


NOWHERE = "udpout://127.0.0.1:{silent}"
ORIGIN = ["--origin", "47.3977,8.5456"]

# (argv with {plan} {dir} {missing_dir} {junk} {geojson} {silent} placeholders, what stderr must name)
CASES: list[tuple[list[str], str]] = [
    # plan
    (["plan", "--grid", "9by5", *ORIGIN, "-o", "{dir}/a.plan"], "--grid"),
    (["plan", "--grid", "-9x5", *ORIGIN, "-o", "{dir}/a.plan"], "--grid"),
    (["plan", "--grid", "0x5", *ORIGIN, "-o", "{dir}/a.plan"], "--grid"),
    (["plan", "--cell-size", "-4", *ORIGIN, "-o", "{dir}/a.plan"], "--cell-size"),
    (["plan", "--cell-size", "nan", *ORIGIN, "-o", "{dir}/a.plan"], "--cell-size"),
    (["plan", "--origin", "97,8", "-o", "{dir}/a.plan"], "--origin"),
    (["plan", "--origin", "47.3977", "-o", "{dir}/a.plan"], "--origin"),
    (["plan", "--alt", "nan", *ORIGIN, "-o", "{dir}/a.plan"], "--alt"),
    (["plan", "--cells", "-1", *ORIGIN, "-o", "{dir}/a.plan"], "--cells"),
    (["plan", *ORIGIN], "--output"),
    (["plan", *ORIGIN, "-o", "{dir}/a.docx"], ".docx"),
    (["plan", *ORIGIN, "-o", "{missing_dir}/a.plan"], "cannot write"),
    # upload / download / fly
    (["upload", "{dir}/missing.plan", "--to", NOWHERE], "no such file"),
    (["upload", "{geojson}", "--to", NOWHERE], ".geojson"),
    (["upload", "{plan}", "--to", "udp://x"], "udp://x"),
    (["upload", "{plan}", "--to", "udpin://127.0.0.1:99999"], "99999"),
    (["upload", "{plan}", "--to", NOWHERE, "--connect-timeout", "0.3"], "no heartbeat"),
    (["upload", "{plan}", "--to", NOWHERE, "--connect-timeout", "-1"], "--connect-timeout"),
    (["upload", "{plan}", "--to", NOWHERE, "--connect-timeout", "nan"], "--connect-timeout"),
    (["upload", "{plan}", "--to", NOWHERE, "--system-id", "0"], "--system-id"),
    (["upload", "{plan}"], "--to"),
    (["download", "--from", "udp://x", "-o", "{dir}/d.plan"], "udp://x"),
    (["download", "--from", NOWHERE, "-o", "{dir}/d.foo"], ".foo"),
    (["download", "--from", NOWHERE, "-o", "{missing_dir}/d.plan"], "cannot write"),
    (["download", "--from", NOWHERE, "-o", "{dir}/d.plan", "--connect-timeout", "0.3"], "no heartbeat"),
    (["fly", "{plan}", "--to", NOWHERE, "--timeout", "-5"], "--timeout"),
    (["fly", "{plan}", "--to", NOWHERE, "--alt", "nan"], "--alt"),
    (["fly", "{plan}", "--to", NOWHERE, "--connect-timeout", "0.3"], "no heartbeat"),
    # sim
    (["sim", "--url", "udp://x"], "udp://x"),
    (["sim", "--url", "udpin://127.0.0.1:99999"], "99999"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--vehicles", "0"], "--vehicles"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--speedup", "nan"], "speedup"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--loss", "2"], "--loss"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--delay-ms", "-1"], "--delay-ms"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--duration", "-1"], "--duration"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--duration", "nan"], "--duration"),
    (["sim", "--url", "udpin://127.0.0.1:0", "--scenario", "{dir}/missing.json"], "missing.json"),
    # serve
    (["serve", "--db", "{dir}/s.db", "--port", "0", "--vehicle", "udp://x"], "--vehicle"),
    (["serve", "--db", "{dir}/s.db", "--port", "0", "--vehicle", "udpin://127.0.0.1:99999"], "--vehicle"),
    (["serve", "--db", "{dir}/s.db", "--port", "99999"], "--port"),
    (["serve", "--db", "{dir}/s.db", "--port", "0", "--operator-token", "short"], "--operator-token"),
    (["serve", "--db", "{missing_dir}/s.db", "--port", "0"], "event store"),
    (["serve", "--db", "{junk}", "--port", "0"], "event store"),
    # demo (all refused before anything starts)
    (["demo", "--once", "--grid", "9by5"], "--grid"),
    (["demo", "--once", "--drones", "0"], "--drones"),
    (["demo", "--once", "--speedup", "nan"], "--speedup"),
    (["demo", "--once", "--port", "99999"], "--port"),
    (["demo", "--once", "--max-turns", "0"], "--max-turns"),
    (["demo", "--once", "--human", "foo"], "--human"),
    (["demo", "--once", "--loss", "nan"], "--loss"),
    # eval
    (["eval", "--episodes", "0"], "--episodes"),
    (["eval", "--cells-per-leg", "0"], "--cells-per-leg"),
    (["eval", "--max-turns", "-1"], "--max-turns"),
    (["eval", "--human", "foo"], "--human"),
    (["eval", "--grid", "9by5"], "--grid"),
    (["eval", "--fp", "nan"], "--fp"),
    # bench
    (["bench", "warp-drive"], "warp-drive"),
    (["bench", "core", "--quick", "--size", "-5"], "--size"),
    (["bench", "core", "--quick", "--repeats", "0"], "--repeats"),
    (["bench", "core", "--quick", "--json", "{missing_dir}/x.json"], "--json"),
    # replay
    (["replay", "{dir}/missing.db"], "missing.db"),
    (["replay", "{junk}"], "junk.db"),
    # the top level
    (["no-such-command"], "no-such-command"),
]


def _fill(argv: list[str], files: dict[str, Path], silent: int) -> list[str]:
    names = {k: str(v) for k, v in files.items()}
    return [a.format(silent=silent, **names) for a in argv]


@pytest.mark.timeout(30)  # a refusal that hangs fails here; how fast it refuses is not the test's business
@pytest.mark.parametrize(("argv", "names"), CASES, ids=[" ".join(a)[:60] for a, _ in CASES])
def test_bad_arguments_fail_with_one_line(argv: list[str], names: str, files: dict[str, Path], silent_port: int,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    before = sorted(p.name for p in files["dir"].iterdir())
    try:
        code = main(_fill(argv, files, silent_port))
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 1
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert code != 0
    assert len(lines) == 1, err
    assert names in lines[0], lines[0]
    assert "Traceback" not in err
    assert lines[0].startswith("mars"), lines[0]
    assert sorted(p.name for p in files["dir"].iterdir()) == before, "a refused command wrote a file"


def _mars(*args: str) -> subprocess.CompletedProcess[str]:
    # the timeout bounds a hang only: a loaded machine starts a Python process slowly
    return subprocess.run([sys.executable, "-m", "mars", *args], capture_output=True, text=True, timeout=120,
                          check=False)


@pytest.mark.integration
def test_a_process_with_nothing_listening_times_out_with_one_line(files: dict[str, Path], silent_port: int) -> None:
    proc = _mars("upload", str(files["plan"]), "--to", f"udpout://127.0.0.1:{silent_port}", "--connect-timeout", "0.5")
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == ["mars upload: error: no heartbeat from any vehicle within 0.5 s"]


@pytest.mark.integration
def test_a_bad_vehicle_url_stops_serve_before_it_listens(files: dict[str, Path]) -> None:
    proc = _mars("serve", "--db", str(files["dir"] / "p.db"), "--port", "0", "--vehicle", "udp://x")
    assert proc.returncode == 2
    assert len(proc.stderr.splitlines()) == 1 and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.integration
def test_a_closed_stdout_is_not_an_error(files: dict[str, Path]) -> None:
    db = files["dir"] / "many.db"
    from mission import STUDY_GRID, EventStore, MissionConfig, MissionCreated, Scenario

    with EventStore(db) as store:
        for i in range(200):
            cfg = MissionConfig.for_scenario(f"m-{i}", Scenario(grid=STUDY_GRID, targets=((1, 1),)))
            store.create_mission(MissionCreated(10.0, cfg))
    err_file = files["dir"] / "replay.err"
    with err_file.open("wb") as err_out:
        reader = subprocess.Popen([sys.executable, "-m", "mars", "replay", str(db), "--json"],
                                  stdout=subprocess.PIPE, stderr=err_out)
        assert reader.stdout is not None
        reader.stdout.read(10)
        reader.stdout.close()  # like `| head -c 10`
        reader.wait(30)
    err = err_file.read_text()
    assert "Error" not in err and "Traceback" not in err, err
    assert reader.returncode in (0, 141)


@pytest.mark.integration
def test_ctrl_c_mid_demo_round_exits_cleanly(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # SIGINT back to its default in the child (a background shell may have set it to ignored)
    child = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
             "from mars.cli import main; sys.exit(main(sys.argv[1:]))")
    with subprocess.Popen([sys.executable, "-c", child,
                           "demo", "--port", "0", "--speedup", "2", "--db", str(tmp_path / "d.db")],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) as proc:
        assert proc.stdout is not None
        try:
            line = proc.stdout.readline()
            while line.startswith(("viewer:", "headset")):  # the links come first
                line = proc.stdout.readline()
            assert line.startswith("turn"), line  # the first turn: the round is under way
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=120)
        finally:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "error" not in err, err
    assert err.splitlines()[-1] == "mars demo: interrupted during the round"


@pytest.mark.integration
def test_sigterm_stops_serve_like_ctrl_c(tmp_path: Path) -> None:
    with subprocess.Popen([sys.executable, "-m", "mars", "serve", "--db", str(tmp_path / "s.db"), "--port", "0"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as proc:
        assert proc.stderr is not None
        try:
            assert "listening on" in proc.stderr.readline()
            proc.send_signal(signal.SIGTERM)
            err = proc.stderr.read()
            proc.wait(30)
        finally:
            proc.kill()
    assert proc.returncode == 0, err
    assert err.splitlines()[-1] == "mars serve: stopped" and "Traceback" not in err
