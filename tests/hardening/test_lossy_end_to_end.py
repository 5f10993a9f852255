"""A whole mission over a bad radio: 20% loss each way (plus duplicates and reordering) between the service and
the simulated vehicles. The round completes and every detection a vehicle produced is stored exactly once."""

from __future__ import annotations

import asyncio
from collections import Counter
from typing import Any

import pytest

from mars.demo_run import DemoOptions
from mission import Reading
from tests.hardening.lossy import ProxiedRound
from tests.mavlink_io.lossy_proxy import Faults

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]
LOSS = Faults(loss=0.20, duplicate=0.05, reorder=0.10)


def _check_round(run: ProxiedRound) -> dict[str, Any]:
    stored = [e for _, e in run.store.events(run.mission_id) if isinstance(e, Reading)]
    keys = Counter((r.system_id, r.seq) for r in stored)
    produced = {(sid, seq): (row, col, present) for sid, seq, row, col, present in run.produced}
    assert len(produced) == len(run.produced)  # the sim never reused a seq
    assert max(keys.values()) == 1, [k for k, n in keys.items() if n > 1]  # nothing stored twice
    assert set(keys) == set(produced)  # nothing lost, nothing invented
    for r in stored:  # and each stored reading is the one the vehicle made
        assert produced[(r.system_id, r.seq)] == (r.row, r.col, r.present)
    for vehicle in run.fleet.vehicles.values():
        assert len(vehicle.detections) == 0 and vehicle.detections.dropped == 0  # all acknowledged, none given up
    assert run.proxy is not None
    stats = run.proxy.stats
    duplicates = run.adapter.stats["duplicates"]  # the one de-duplication: copies the store already held
    return {"readings": len(stored), "duplicates_dropped": duplicates,
            "uploads": run.adapter.stats["uploads"], "upload_errors": run.adapter.stats["upload_errors"],
            "proxy_received": stats.received, "proxy_dropped": stats.dropped, "proxy_duplicated": stats.duplicated,
            "proxy_reordered": stats.reordered, "loss_rate": stats.dropped / max(1, stats.received)}


def test_a_full_mission_at_20_percent_loss_each_way_stores_every_detection_once() -> None:
    # speedup 10, not more: under this loss each turn waits seconds of wall time for retries, and the sim's
    # battery drains with sim time (at 25x a one-drone round used 84% of it, and once it ran out)
    seed, drones = 8, 2

    async def main() -> tuple[Any, dict[str, Any]]:
        opts = DemoOptions(seed=seed, speedup=10.0, drones=drones, targets=1)
        async with ProxiedRound(opts, up=LOSS, down=LOSS, proxy_seed=seed) as run:
            result = await run.play(out=lambda _line: None)
            for _ in range(100):  # the last resends and acks settle
                if all(len(v.detections) == 0 for v in run.fleet.vehicles.values()):
                    break
                await asyncio.sleep(0.05)
            return result, _check_round(run)

    result, numbers = asyncio.run(asyncio.wait_for(main(), 100))
    print(f"\nlossy round seed {seed}, {drones} drone(s): {len(result.turns)} turns in {result.wall_s:.1f} s, {numbers}")
    assert result.ended and result.mission["ended_reason"] == "all targets resolved"
    assert result.mission["targets_found"] + result.mission["detonations"] == 1
    assert numbers["readings"] >= 3 * drones * (len(result.turns) - 1)  # each drone read its leg each turn
    assert 0.15 < numbers["loss_rate"] < 0.25 and numbers["proxy_dropped"] > 50  # the link really was that bad
    assert numbers["duplicates_dropped"] > 0  # resends and proxy duplicates reached the service, were dropped
