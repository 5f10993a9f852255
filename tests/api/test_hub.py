"""The hub without sockets: numbering, resume history, condition filter, bounded queues and resync."""

from __future__ import annotations

import asyncio
import json

import pytest

from api.hub import ClientState, Hub, control, pump
from tests.waiting import until

pytestmark = pytest.mark.anyio


def test_seq_is_strictly_increasing_and_survives_jumps() -> None:
    hub = Hub("m", history=8)
    hub.reset(5000)
    a = hub.publish("pmf", {"x": 1})
    hub.advance(7000)
    b = hub.publish("guidance", {}, {"arrow"})
    assert (a.seq, b.seq) == (5001, 7001)
    assert json.loads(b.text) == {"type": "guidance", "seq": 7001, "mission_id": "m", "data": {}}
    assert hub.since(5000, "arrow") == [a, b]  # the jump lost nothing
    assert [m.seq for m in hub.since(5000, "heatmap") or []] == [5001]
    assert hub.since(7001, "arrow") == []
    assert hub.since(4999, "arrow") is None and hub.since(9999, "arrow") is None


def test_history_forgets_the_oldest_and_then_refuses_to_resume_before_it() -> None:
    hub = Hub("m", history=4)
    for i in range(6):
        hub.publish("mission", {"i": i})
    assert hub.since(1, "combined") is None  # message 2 was dropped
    assert [m.seq for m in hub.since(2, "combined") or []] == [3, 4, 5, 6]


def test_history_is_bounded_in_bytes_too() -> None:
    hub = Hub("m", history=1000, history_bytes=10_000)
    for _ in range(10):
        hub.publish("pmf", {"p": "x" * 3000})  # a big PMF
    assert hub.since(6, "combined") is None
    assert [m.seq for m in hub.since(7, "combined") or []] == [8, 9, 10]  # only ~10 kB are kept


async def test_a_full_queue_turns_into_one_resync() -> None:
    hub = Hub("m", queue_size=4)
    slow, fast = hub.attach("combined"), hub.attach("arrow")
    for i in range(10):
        hub.publish("guidance", {"i": i}, {"arrow", "combined"})
        fast.queue.get_nowait()  # the fast client keeps up
    assert slow.state is ClientState.RESYNC and slow.resyncs == 1
    assert slow.queue.qsize() == 1 and slow.queue.get_nowait() is None  # only the wake-up marker is left
    assert fast.state is ClientState.LIVE and fast.resyncs == 0


async def test_pump_sends_a_snapshot_on_resync_and_skips_what_it_covers() -> None:
    hub = Hub("m", queue_size=4)
    client = hub.attach("combined")
    sent: list[str] = []

    async def send(text: str) -> None:
        sent.append(text)

    def snapshot(c: object) -> str:
        client.last_seq = hub.last_seq
        return f"snapshot@{hub.last_seq}"

    for i in range(6):
        hub.publish("pmf", {"i": i})  # overflows: resync pending
    task = asyncio.create_task(pump(client, send, snapshot))
    await until(lambda: len(sent) == 1, "the resync snapshot")
    hub.publish("pmf", {"i": 6})
    await until(lambda: len(sent) == 2, "the message after the snapshot")
    hub.detach(client)
    client.queue.put_nowait(None)
    await asyncio.wait_for(task, 1)
    assert sent[0] == "snapshot@6" and json.loads(sent[1])["seq"] == 7 and len(sent) == 2


def test_unknown_conditions_are_refused() -> None:
    with pytest.raises(ValueError, match="condition"):
        Hub("m").attach("hologram")


def test_a_resume_across_a_condition_switch_is_a_snapshot() -> None:
    hub = Hub("m")
    hub.publish("pmf", {})
    before = hub.last_seq
    hub.set_condition("arrow")
    assert hub.since(before, "arrow") is None  # the client's state is of the old condition
    first_after = hub.publish("guidance", {})
    assert hub.since(before, "arrow") is None
    later = hub.publish("guidance", {})
    assert hub.since(first_after.seq, "arrow") == [later]  # resuming after the switch works as usual


def test_advance_never_moves_the_numbering_back() -> None:
    hub = Hub("m")
    hub.reset(3000)
    hub.publish("pmf", {})
    hub.advance(2000)  # a lower seq (an older event's): ignored
    assert hub.last_seq == 3001 and hub.publish("pmf", {}).seq == 3002
    hub.advance(3002)  # the current one: nothing skipped
    assert hub.publish("pmf", {}).seq == 3003
    hub.advance(5000)
    assert hub.publish("pmf", {}).seq == 5001


async def test_pump_sends_nothing_a_snapshot_already_covered() -> None:
    """A message numbered at or below the client's snapshot is not sent again; the next one is."""
    hub = Hub("m", queue_size=8)
    client = hub.attach("combined")
    covered = [hub.publish("pmf", {"i": i}) for i in range(3)]  # 1, 2, 3 queued for the client
    client.last_seq = covered[-1].seq  # as if a snapshot at seq 3 had been sent meanwhile
    fresh = hub.publish("pmf", {"i": 3})
    sent: list[str] = []

    async def send(text: str) -> None:
        sent.append(text)

    task = asyncio.create_task(pump(client, send, lambda c: "snapshot"))
    await until(lambda: len(sent) >= 1, "the fresh message")
    hub.detach(client)
    client.queue.put_nowait(None)
    await asyncio.wait_for(task, 1)
    assert [json.loads(t)["seq"] for t in sent] == [fresh.seq] and client.last_seq == fresh.seq


def test_detach_forgets_the_client() -> None:
    hub = Hub("m")
    a, b = hub.attach("arrow"), hub.attach("combined")
    hub.detach(a)
    assert hub.clients == 1 and a.closed and not b.closed
    hub.publish("guidance", {}, {"arrow", "combined"})
    assert a.queue.empty() and b.queue.qsize() == 1  # a detached client gets nothing more


def test_reset_empties_the_byte_budget_of_the_history_too() -> None:
    probe = Hub("m").publish("pmf", {"p": "x" * 100})
    size = len(probe.text)  # every message below has this size
    hub = Hub("m", history=1000, history_bytes=3 * size)
    for _ in range(3):
        hub.publish("pmf", {"p": "x" * 100})
    hub.reset(0)
    for _ in range(3):  # exactly the budget again: nothing is dropped
        hub.publish("pmf", {"p": "x" * 100})
    assert [m.seq for m in hub.since(0, "combined") or []] == [1, 2, 3]


def test_set_condition_moves_and_resyncs_every_client_but_those_that_chose_one() -> None:
    hub = Hub("m")
    follows, chose = hub.attach("combined"), hub.attach("heatmap")
    chose.extra["override"] = True
    hub.publish("pmf", {})
    hub.set_condition("arrow")
    assert follows.condition == "arrow" and follows.state is ClientState.RESYNC
    assert follows.queue.qsize() == 1 and follows.queue.get_nowait() is None  # the backlog replaced by a resync
    assert chose.condition == "heatmap" and chose.state is ClientState.LIVE and chose.queue.qsize() == 1
    assert hub.since(hub.last_seq, "arrow") is None  # resuming from before the switch: a snapshot


def test_request_resync_marks_a_live_client_once() -> None:
    hub = Hub("m")
    client = hub.attach("combined")
    hub.publish("pmf", {})
    hub.request_resync(client)
    assert client.state is ClientState.RESYNC and client.queue.qsize() == 1 and client.queue.get_nowait() is None
    hub.request_resync(client)  # already pending: no second marker
    assert client.queue.empty()


async def test_control_messages_go_out_unnumbered_and_are_dropped_when_the_queue_is_full() -> None:
    hub = Hub("m", queue_size=2)
    client = hub.attach("combined")
    client.last_seq = 99  # a snapshot far ahead: numbered messages would be skipped, control ones are not
    control(client, '{"type":"pong"}')
    control(client, '{"type":"pong","n":2}')
    control(client, '{"type":"pong","n":3}')  # full: dropped, no error
    assert client.queue.qsize() == 2
    sent: list[str] = []

    async def send(text: str) -> None:
        sent.append(text)

    task = asyncio.create_task(pump(client, send, lambda c: "snapshot"))
    await until(lambda: len(sent) == 2, "the two control messages")
    hub.detach(client)
    client.queue.put_nowait(None)
    await asyncio.wait_for(task, 1)
    assert sent == ['{"type":"pong"}', '{"type":"pong","n":2}'] and client.last_seq == 99


def test_a_message_is_compact_json_with_its_type_and_seq() -> None:
    hub = Hub("m")
    msg = hub.publish("pmf", {"a": [1, 2]})
    assert (msg.seq, msg.type) == (1, "pmf")
    assert msg.text == '{"type":"pmf","seq":1,"mission_id":"m","data":{"a":[1,2]}}'  # serialised once, compact
    late = hub.attach("combined")
    assert late.last_seq == 1  # a client attached now starts after what it will get in its snapshot


def test_the_byte_budget_keeps_exactly_what_fits_and_always_the_newest() -> None:
    size = len(Hub("m").publish("pmf", {"p": "x" * 100}).text)
    fits = Hub("m", history=1000, history_bytes=3 * size)
    for _ in range(3):
        fits.publish("pmf", {"p": "x" * 100})
    assert [m.seq for m in fits.since(0, "combined") or []] == [1, 2, 3]  # exactly the budget: all kept
    tight = Hub("m", history=1000, history_bytes=size * 3 // 2)
    for _ in range(2):
        tight.publish("pmf", {"p": "x" * 100})
    assert tight.since(0, "combined") is None and [m.seq for m in tight.since(1, "combined") or []] == [2]
    tiny = Hub("m", history=1000, history_bytes=size // 2)
    tiny.publish("pmf", {"p": "x" * 100})
    assert [m.seq for m in tiny.since(0, "combined") or []] == [1]  # one message over budget is still kept


def test_every_overflow_counts_its_dropped_messages_and_its_resync(caplog: pytest.LogCaptureFixture) -> None:
    hub = Hub("m", queue_size=4)
    client = hub.attach("combined")
    with caplog.at_level("INFO", logger="api.hub"):
        for _ in range(5):
            hub.publish("pmf", {})
        assert (client.dropped, client.resyncs, client.state) == (4, 1, ClientState.RESYNC)
        while not client.queue.empty():  # what the sender does: take the marker, send a snapshot, go live
            client.queue.get_nowait()
        client.state = ClientState.LIVE
        for _ in range(5):
            hub.publish("pmf", {})
    assert (client.dropped, client.resyncs) == (8, 2)
    assert [r.getMessage() for r in caplog.records] == ["mission m: client fell 4 messages behind; resyncing"] * 2


async def test_pump_hands_the_client_to_its_snapshot_and_sends_a_backlog_in_order() -> None:
    hub = Hub("m", queue_size=8)
    client = hub.attach("combined")
    client.state = ClientState.RESYNC
    client.queue.put_nowait(None)
    sent: list[str] = []
    seen: list[object] = []

    async def send(text: str) -> None:
        sent.append(text)

    def snapshot(c: object) -> str:
        seen.append(c)
        return "snapshot"

    task = asyncio.create_task(pump(client, send, snapshot))
    await until(lambda: sent == ["snapshot"], "the snapshot")
    for i in range(3):
        hub.publish("pmf", {"i": i})
    await until(lambda: len(sent) == 4, "the three messages")
    hub.detach(client)
    client.queue.put_nowait(None)
    await asyncio.wait_for(task, 1)
    assert seen == [client] and [json.loads(t)["data"]["i"] for t in sent[1:]] == [0, 1, 2]


def test_by_default_a_client_holds_64_messages_and_the_history_1024() -> None:
    hub = Hub("m")
    client = hub.attach("combined")
    for _ in range(64):
        hub.publish("pmf", {})
    assert client.state is ClientState.LIVE and client.queue.qsize() == 64
    hub.publish("pmf", {})
    assert client.state is ClientState.RESYNC
    for _ in range(1024 - 65):
        hub.publish("pmf", {})
    assert len(hub.since(0, "combined") or []) == 1024
    hub.publish("pmf", {})
    assert hub.since(0, "combined") is None and len(hub.since(1, "combined") or []) == 1024


def test_set_condition_skips_an_override_and_goes_on_with_the_others() -> None:
    hub = Hub("m")
    chose = hub.attach("heatmap")
    chose.extra["override"] = True
    followers = [hub.attach("combined") for _ in range(8)]  # whatever the set's order, most come after it
    hub.set_condition("arrow")
    assert all(c.condition == "arrow" and c.state is ClientState.RESYNC for c in followers)
    assert chose.condition == "heatmap"
