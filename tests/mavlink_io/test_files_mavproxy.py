"""MAVProxy reads our WPL files: ``wp load`` uploads them to a vehicle and every item arrives as written.

The vehicle is MAVSDK's own vehicle side (an AUTOPILOT instance with the MissionRawServer plugin) on an
ephemeral loopback port, so the file is checked by two independent implementations end to end. Bounded: one
MAVProxy process, two loads, every wait with a timeout.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from mavlink_io.files import write_mission
from mavlink_io.items import MissionItem, missions_match
from mavlink_io.waypoints import build_plan
from mission.grid import Grid, GridSpec
from tests.mavlink_io.waypoint_helpers import snake

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")
GRID = Grid(GridSpec(rows=3, cols=4, cell_size_m=5.0, origin_lat_deg=47.3977, origin_lon_deg=8.5456,
                     origin_alt_m=488.0, heading_deg=15.0))


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Output:
    """MAVProxy's console, read on a thread so that waits can time out."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._pump, args=(proc,), daemon=True)
        self._thread.start()

    def _pump(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            with self._cond:
                self.lines.append(line.rstrip())
                self._cond.notify_all()

    def wait_for(self, text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not any(text in line for line in self.lines):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True


def _as_items(received: Any) -> list[MissionItem]:
    return [MissionItem(seq=m.seq, command=m.command, frame=m.frame, current=bool(m.current),
                        autocontinue=bool(m.autocontinue), param1=m.param1, param2=m.param2, param3=m.param3,
                        param4=m.param4, lat_deg=m.x / 1e7, lon_deg=m.y / 1e7, alt_m=m.z,
                        mission_type=m.mission_type) for m in received.mission_items]


@pytest.mark.integration
@pytest.mark.timeout(90)
@pytest.mark.skipif(not MAVPROXY.exists(), reason="mavproxy.py is not installed in this environment")
def test_mavproxy_wp_load_uploads_our_wpl_item_for_item(tmp_path: Path) -> None:
    import mavsdk
    from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer

    plans = {flavour: build_plan(GRID, snake(3, 4), alt_m=15, speed_m_s=4, flavour=flavour, end=end)
             for flavour, end in (("px4", "rtl"), ("ardupilot", "land"))}
    for flavour, plan in plans.items():
        write_mission(tmp_path / f"{flavour}.waypoints", plan)

    port = _free_udp_port()
    vehicle = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT))
    proc: subprocess.Popen[str] | None = None
    try:
        assert vehicle.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
        server = MissionRawServer(vehicle.server_component())
        received: list[Any] = []
        arrived = threading.Condition()

        def on_mission(result: Any, mission: Any, _user: Any) -> None:
            with arrived:
                received.append((result, mission))
                arrived.notify_all()

        server.subscribe_incoming_mission(on_mission)
        proc = subprocess.Popen(
            [sys.executable, str(MAVPROXY), f"--master=udpout:127.0.0.1:{port}", "--no-state"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path)
        out = _Output(proc)
        assert out.wait_for("online system 1", 30), "\n".join(out.lines[-20:])
        assert proc.stdin is not None
        for n, (flavour, plan) in enumerate(plans.items(), start=1):
            proc.stdin.write(f"wp load {flavour}.waypoints\n")
            proc.stdin.flush()
            with arrived:
                assert arrived.wait_for(lambda n=n: len(received) >= n, 20), "\n".join(out.lines[-20:])
            result, mission = received[n - 1]
            assert result.name == "SUCCESS"
            assert out.wait_for(f"Loaded {len(plan.mission)} waypoints from {flavour}.waypoints", 5)
            items = _as_items(mission)
            assert missions_match(items, list(plan.mission)), (flavour, items)
            assert [it.current for it in items] == [it.current for it in plan.mission]
        proc.stdin.write("exit\n")
        proc.stdin.close()  # MAVProxy leaves its console loop at end of input
        proc.wait(timeout=20)  # its exit status is 1 after "exit"; not ours to judge
    finally:
        if proc is not None:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
            for stream in (proc.stdin, proc.stdout):
                if stream is not None and not stream.closed:
                    stream.close()
        vehicle.destroy()
