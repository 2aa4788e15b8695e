"""Links that lose, repeat and reorder: ``amsim run`` behind :class:`LossyProxy`.

The ground station side is the test GCS (:meth:`tests.helpers.gcs.Gcs.udp`) that
re-sends as the MAVLink mission microservice says: MISSION_COUNT until the first request
arrives, the last item sent when no new request comes (the vehicle answers a repeated item
with the request it is waiting for, or repeats its final MISSION_ACK), MISSION_REQUEST_LIST
and MISSION_REQUEST_INT after a timeout, COMMAND_LONG with ``confirmation`` incremented.
The vehicle re-requests items on its own 0.5 s wall-clock timer.

A second ``udpout`` link of the vehicle goes straight (losslessly) to a monitor socket: it
sees everything the vehicle sent, to count effects (STATUSTEXT) and mission totals.
Nothing here asserts on wall-clock durations.  Figures: docs/robustness.md.
"""

from __future__ import annotations

import itertools
import math
import socket
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem
from amsim.params import Params, flatten
from tests.helpers.gcs import MISSION_REPLIES
from tests.helpers.lossy_proxy import Impairment, LossyProxy
from tests.helpers.lossy_rig import ITEMS, LAT, LON, LOSS, RESEND_S, Rig, make_mission, start_rig, stop_rig

M = mavlink
TIMEOUT_S = RESEND_S  # the GCS's re-send timer (wall); loopback answers come in ~1 ms
TRIALS = 20


@pytest.fixture(scope="module")
def rig() -> Iterator[Rig]:
    r = start_rig()
    yield r
    assert r.proc.poll() is None, r.proc.stderr.read()
    stop_rig(r)


def totals_seen(msgs) -> list[int]:
    return [m.total for m in msgs if m.get_type() == "MISSION_CURRENT"]


# ------------------------------------------------------------------ the proxy
def test_proxy_drops_duplicates_delays_reorders_at_its_rates():
    imp = Impairment(drop=0.2, duplicate=0.1, delay=0.2, delay_s=(0.001, 0.005), reorder=0.1)
    with LossyProxy(to_vehicle=imp, seed=3) as proxy:
        vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        vehicle.bind(("127.0.0.1", 0))
        vehicle.sendto(b"hello", ("127.0.0.1", proxy.vehicle_port))
        assert proxy.wait_for_vehicle(5.0)
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        n = 2000
        got: list[int] = []

        def receive(wait_s: float) -> None:
            vehicle.settimeout(wait_s)
            while True:
                try:
                    got.append(int.from_bytes(vehicle.recv(16), "big"))
                except TimeoutError:
                    return

        for i in range(n):
            gcs.sendto(i.to_bytes(4, "big"), ("127.0.0.1", proxy.gcs_port))
            if i % 50 == 0:
                receive(0.005)  # (small socket buffers: read as we go)
        receive(0.5)
        st = proxy.stats["to_vehicle"]
        assert st.received == n
        assert 0.15 < st.dropped / n < 0.25 and 0.05 < st.duplicated / n < 0.15
        assert st.delayed > 0 and st.reordered > 0
        assert len(got) == st.sent == n - st.dropped + st.duplicated
        assert len(set(got)) == n - st.dropped  # duplicates arrive, none invented
        assert any(b < a for a, b in itertools.pairwise(got))  # some out of order
        back = proxy.stats["to_gcs"]
        assert back.received == 0  # the vehicle's hello came before any GCS
        vehicle.close()
        gcs.close()


def test_proxy_same_seed_same_decisions():
    def run(seed):
        p = LossyProxy(to_vehicle=Impairment(drop=0.3, duplicate=0.2), seed=seed)
        decisions = []
        for i in range(300):
            p._impair("to_vehicle", i.to_bytes(2, "big"), ("127.0.0.1", 9))  # 9: discard
            decisions.append((p.stats["to_vehicle"].dropped, p.stats["to_vehicle"].duplicated))
        p.stop()
        return decisions
    assert run(5) == run(5) != run(6)


# ------------------------------------------------------- missions through loss
RIGS = 4  # vehicles running trials side by side (the trials mostly wait on timers)


def _trials(worker: int, trials: int = TRIALS, loss: float = LOSS) -> list[tuple[int, int, int]]:
    """Run this worker's share of the trials on its own vehicle and proxy."""
    rig = start_rig(seed=worker, loss=loss)
    out = []
    try:
        gcs = rig.gcs()
        for trial in range(worker, trials, RIGS):
            rig.proxy.reseed(1000 + trial)
            items = make_mission(trial)
            sent_before = gcs.sent
            ack = gcs.upload(items)
            assert ack == M.MAV_MISSION_ACCEPTED, (trial, ack)
            back = gcs.download()
            assert back == items, f"trial {trial}: contents differ"
            out.append((trial, gcs.sent - sent_before, len(back)))
            gcs.drain()
        gcs.close()
        assert rig.proc.poll() is None
        st = rig.proxy.stats
        out.append((-1, st["to_vehicle"].dropped, st["to_vehicle"].received))
        out.append((-2, st["to_gcs"].dropped, st["to_gcs"].received))
    finally:
        stop_rig(rig)
    return out


def _run_trials(trials: int, loss: float) -> None:
    with ThreadPoolExecutor(RIGS) as pool:
        parts = pool.map(lambda w: _trials(w, trials, loss), range(RIGS))
        results = [r for part in parts for r in part]
    done = sorted(r for r in results if r[0] >= 0)
    assert [t for t, _, _ in done] == list(range(trials))
    assert all(n == ITEMS for _, _, n in done)
    for direction in (-1, -2):
        dropped = sum(d for k, d, _ in results if k == direction)
        received = sum(n for k, _, n in results if k == direction)
        assert loss - 0.05 < dropped / received < loss + 0.05, (direction, dropped, received)
    print(f"\n{trials} trials x {ITEMS} items at {loss:.0%} loss, GCS datagrams per trial: "
          f"{[n for _, n, _ in done]}; (dropped, received) {[r for r in results if r[0] < 0]}")


def test_mission_upload_and_download_200_items_through_20_percent_loss():
    """20 seeded trials: upload 200 items and read them back through 20 % loss each way."""
    _run_trials(TRIALS, LOSS)


@pytest.mark.soak
def test_mission_transfers_soak_100_trials_at_30_percent_loss():
    _run_trials(100, 0.30)


def test_parameter_list_through_20_percent_loss(rig):
    gcs = rig.gcs()
    try:
        got = gcs.param_list()
    finally:
        gcs.close()
    expected = {k: v for k, v in flatten(Params()).items() if len(k) <= 16}
    assert set(got) == set(expected)
    for name, value in expected.items():
        assert got[name] == pytest.approx(value, rel=1e-6, abs=1e-30), name


def test_commands_have_exactly_one_effect_through_loss(rig):
    """30 guided targets, each COMMAND_LONG re-sent until acknowledged; each runs once."""
    gcs = rig.gcs()
    rig.monitor.messages()
    try:
        for i in range(30):
            lat = 47.3977420 + (i + 1) * 1e-5
            assert gcs.command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, lat, 8.5455940,
                               math.nan) == M.MAV_RESULT_ACCEPTED
            # COMMAND_ACK does not say which send it answers: let late ACKs of this
            # command pass before the next one, or one of them would be taken for its ACK
            gcs.drain(0.1)
    finally:
        gcs.close()
    texts = [m.text for m in rig.monitor.messages() if m.get_type() == "STATUSTEXT"]
    going = [t for t in texts if t.startswith("Going to")]
    assert len(going) == 30 and len(set(going)) == 30, going


def test_second_gcs_upload_refused_while_one_is_in_progress(rig):
    a, b = rig.gcs(255), rig.gcs(254)
    try:
        items = make_mission(99, 30)
        # A starts and answers 5 requests; B's upload meanwhile is refused, not merged
        req = None
        for _ in range(100):  # COUNT until the first request comes
            a.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))
            req = a.wait(lambda m: m.get_type() == "MISSION_REQUEST_INT" and a.mine(m), TIMEOUT_S * 2)
            if req is not None:
                break
        assert req is not None and req.seq == 0
        denied = None
        for _ in range(100):
            b.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
            denied = b.wait(lambda m: m.get_type() == "MISSION_ACK" and b.mine(m), TIMEOUT_S * 2)
            if denied is not None:
                break
        assert denied is not None and denied.type == M.MAV_MISSION_DENIED
        for it in make_mission(7, 3):
            b.send(it.to_mission_item_int(1, 1))  # ignored: B has no upload
        assert a.upload(items) == M.MAV_MISSION_ACCEPTED  # A carries on (re-announcing)
        assert a.download() == items
        b.drain()  # the DENIED answers to B's repeated COUNTs (a MISSION_ACK names no upload)
        assert b.upload(items[:3]) == M.MAV_MISSION_ACCEPTED  # free again afterwards
        a.drain()
    finally:
        a.close()
        b.close()


def test_timed_out_upload_leaves_the_old_mission(rig):
    gcs = rig.gcs()
    try:
        old = make_mission(5, 12)
        assert gcs.upload(old) == M.MAV_MISSION_ACCEPTED
        gcs.drain()  # late answers of that upload (a MISSION_ACK does not say which upload)
        rig.monitor.messages()
        assert gcs.upload(make_mission(6, 40), stop_after=10) is None  # then silence
        # the vehicle re-requests every 0.5 s, then cancels 8 s after the last new item
        deadline = time.monotonic() + 30
        cancelled = []
        seen: list = []
        while time.monotonic() < deadline and not cancelled:
            time.sleep(0.2)
            msgs = rig.monitor.messages()
            seen += msgs
            cancelled = [m for m in msgs if m.get_type() == "MISSION_ACK"
                         and m.type == M.MAV_MISSION_OPERATION_CANCELLED]
        assert cancelled
        assert set(totals_seen(seen)) <= {len(old)}
        gcs.drain()
        assert gcs.download() == old
    finally:
        gcs.close()


def test_vehicle_flies_the_old_mission_until_the_new_one_is_complete(seed=1):
    """In AUTO on the ground, a 200-item upload through loss: MISSION_CURRENT's total is
    the old count until the final ACK, the new count after, never anything between.
    MISSION_CURRENT is asked at 50 Hz (every control period: an upload of any length has
    samples; at the default 1 Hz a quick upload on a starved vehicle had none, in CI), and
    the samples after are waited for on the vehicle's messages, not on a wall-clock sleep."""
    rig = start_rig(speedup=5.0, seed=seed)
    try:
        gcs = rig.gcs()
        old = [MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                           x=LAT + 2000 * (i + 1), y=LON, z=0.0) for i in range(5)]
        assert gcs.upload(old) == M.MAV_MISSION_ACCEPTED
        assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_MISSION_CURRENT,
                           20_000) == M.MAV_RESULT_ACCEPTED
        assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert gcs.command(M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
        rig.monitor.messages()
        new = make_mission(seed)
        assert gcs.upload(new) == M.MAV_MISSION_ACCEPTED
        during = rig.monitor.messages()
        after: list = []
        deadline = time.monotonic() + 60.0  # a hang's bound only: ends at the 5th sample
        while len(totals_seen(after)) < 5 and time.monotonic() < deadline:
            after.extend(rig.monitor.messages())
            time.sleep(0.01)
        totals = totals_seen(during)
        assert totals and set(totals) <= {len(old), len(new)}
        if len(new) in totals:  # once replaced, never the old one again
            assert len(old) not in totals[totals.index(len(new)):]
        first = next(m for m in during if m.get_type() == "MISSION_CURRENT")
        assert first.total == len(old) and first.mission_mode == 1  # flying the old one
        assert set(totals_seen(after)) == {len(new)}
        assert gcs.download() == new
        gcs.close()
        assert rig.proc.poll() is None
    finally:
        stop_rig(rig)


# ------------------------------------------------- in process: the vehicle's side
def _bench():
    from tests.helpers.bench import Bench
    wall = [0.0]
    return Bench(wall=lambda: wall[0]), wall


def _send_as(bench, codec, msg) -> list:
    bench.feed(codec.encode(msg))
    bench.sitl.serve_links()
    return [m for m in bench.received() if getattr(m, "target_system", codec.src_system)
            == codec.src_system and m.get_type() in MISSION_REPLIES]


def test_repeated_item_after_the_end_gets_the_final_ack_again():
    """A late duplicate request can make a GCS re-send an earlier item after the last one;
    if the final ACK was lost, that item must fetch it again (it was ignored: the GCS waited
    forever, seen through the proxy)."""
    from amsim.mavlink.dialect import Codec
    b, wall = _bench()
    a = Codec(255, 190)
    items = make_mission(3, 6)
    replies = _send_as(b, a, M.MAVLink_mission_count_message(1, 1, 6, 0))
    while replies[0].get_type() != "MISSION_ACK":
        replies = _send_as(b, a, items[replies[0].seq].to_mission_item_int(1, 1))
    assert replies[0].type == M.MAV_MISSION_ACCEPTED
    (ack,) = _send_as(b, a, items[5].to_mission_item_int(1, 1))  # the last one: at once
    assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_ACCEPTED
    assert _send_as(b, a, items[3].to_mission_item_int(1, 1)) == []  # maybe a late duplicate
    for _ in range(2):  # no: the GCS is retrying it
        (ack,) = _send_as(b, a, items[3].to_mission_item_int(1, 1))
        assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_ACCEPTED
    assert _send_as(b, Codec(254, 190), items[5].to_mission_item_int(1, 1)) == []  # not its upload
    # a timed-out upload: its items fetch OPERATION_CANCELLED, and the old mission stays
    _send_as(b, a, M.MAVLink_mission_count_message(1, 1, 4, 0))
    _send_as(b, a, items[0].to_mission_item_int(1, 1))
    cancelled = []
    for _ in range(14):  # 8.4 s without a new item: cancelled after 8 s
        wall[0] += 0.6
        cancelled += [m for m in b.steps(1) if m.get_type() == "MISSION_ACK"]
    assert [m.type for m in cancelled] == [M.MAV_MISSION_OPERATION_CANCELLED]
    for seq in (1, 0, 1):  # the item it waited for and the one before: the cancel at once
        (ack,) = _send_as(b, a, items[seq].to_mission_item_int(1, 1))
        assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert list(b.vehicle.mission) == items


def test_gcs_cancel_leaves_the_old_mission_flying():
    from amsim.mavlink.dialect import Codec
    b, _ = _bench()
    a = Codec(255, 190)
    old = [MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                       x=LAT + 3000 * (i + 1), y=LON, z=0.0) for i in range(3)]
    replies = _send_as(b, a, M.MAVLink_mission_count_message(1, 1, 3, 0))
    while replies[0].get_type() != "MISSION_ACK":
        replies = _send_as(b, a, old[replies[0].seq].to_mission_item_int(1, 1))
    assert b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert b.command(M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
    b.steps(50)
    x0 = b.vehicle.x[0]
    new = make_mission(8, 20)
    replies = _send_as(b, a, M.MAVLink_mission_count_message(1, 1, 20, 0))
    for _ in range(10):
        replies = _send_as(b, a, new[replies[0].seq].to_mission_item_int(1, 1))
        b.steps(5)
        assert b.vehicle.mission == tuple(old)
    _send_as(b, a, M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0))
    b.steps(100)
    assert b.vehicle.mission == tuple(old) and b.vehicle.mode.name == "AUTO"
    assert b.vehicle.x[0] > x0 + 1.0  # it kept driving the old mission all along


EVENTS = ("next", "stale", "count_again", "b_count", "b_item", "cancel", "wait", "step")


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(EVENTS), min_size=5, max_size=80))
def test_the_vehicle_mission_is_never_partial(events):
    """Whatever interleaving of items, repeats, a second GCS, cancels and timeouts: the
    list the vehicle flies is the old one, or a new one whose upload was ACCEPTED."""
    from amsim.mavlink.dialect import Codec
    b, wall = _bench()
    a, other = Codec(255, 190), Codec(254, 190)
    old = tuple(make_mission(1, 4))
    assert b.sitl.mav.missions.replace(0, old)[0] == M.MAV_MISSION_ACCEPTED
    new_a, new_b = make_mission(2, 9), make_mission(3, 3)
    accepted: list[tuple] = []
    want_a = want_b = None
    _send_as(b, a, M.MAVLink_mission_count_message(1, 1, len(new_a), 0))
    want_a = 0
    for ev in events:
        replies_a: list = []
        replies_b: list = []
        if ev == "next" and want_a is not None:
            replies_a = _send_as(b, a, new_a[want_a].to_mission_item_int(1, 1))
        elif ev == "stale":
            replies_a = _send_as(b, a, new_a[(want_a or 1) - 1].to_mission_item_int(1, 1))
        elif ev == "count_again":
            replies_a = _send_as(b, a, M.MAVLink_mission_count_message(1, 1, len(new_a), 0))
        elif ev == "b_count":
            replies_b = _send_as(b, other, M.MAVLink_mission_count_message(1, 1, len(new_b), 0))
        elif ev == "b_item" and want_b is not None:
            replies_b = _send_as(b, other, new_b[want_b].to_mission_item_int(1, 1))
        elif ev == "cancel":
            _send_as(b, a, M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0))
        elif ev == "wait":
            wall[0] += 0.6
        out = b.steps(1) if ev in ("wait", "step") else []
        replies_a += [m for m in out if m.get_type() in MISSION_REPLIES and m.target_system == 255]
        replies_b += [m for m in out if m.get_type() in MISSION_REPLIES and m.target_system == 254]
        for r in replies_a:
            if r.get_type() == "MISSION_ACK":
                want_a = None
                if r.type == M.MAV_MISSION_ACCEPTED:
                    accepted.append(tuple(new_a))
            else:
                want_a = r.seq
        for r in replies_b:
            if r.get_type() == "MISSION_ACK":
                want_b = None
                if r.type == M.MAV_MISSION_ACCEPTED:
                    accepted.append(tuple(new_b))
            else:
                want_b = r.seq
        assert b.vehicle.mission in (old, *accepted), ev
