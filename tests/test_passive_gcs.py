"""Mission transfers through 20 % loss each way with a ground station that never re-sends.

The vehicle alone must recover from loss. The ground station here is *passive*:

- **upload**: it sends MISSION_COUNT, and repeats it every ``COUNT_REPEAT_S`` until the
  vehicle's first MISSION_REQUEST_INT of that upload arrives. From then on it sends exactly
  one MISSION_ITEM_INT for each MISSION_REQUEST_INT it receives (a repeated request gets
  the item again) and nothing else: no timer, no item re-sent on its own, no heartbeat.
  The upload ends for it at the first MISSION_ACK addressed to it.
- **download**: it does only the downloader's part of the protocol: MISSION_REQUEST_LIST
  re-sent every ``DOWNLOAD_RETRY_S`` until MISSION_COUNT comes, MISSION_REQUEST_INT for
  each item re-sent every ``DOWNLOAD_RETRY_S`` until that item comes, and one MISSION_ACK
  at the end, never re-sent (the vehicle does not answer it).

The proxy (tests/helpers/lossy_proxy.py, ``lossy()``: 20 % loss each way, 5 % duplicates, 10 %
delayed, 5 % reordered) never sends a datagram in place of a lost one. It taps every
datagram, so the test sees what reached the vehicle and what the vehicle sent.

The vehicles are one ``amsim run --count N`` process; vehicle i sends to port
``base + 10 i``, where proxy i listens. The trials run side by side (they mostly wait on
the vehicle's 0.5 s re-request timer). Nothing here asserts on wall-clock durations; the
durations are printed (figures: docs/robustness.md).
"""

from __future__ import annotations

import contextlib
import dataclasses
import random
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor

import pytest

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.mission_items import MissionItem
from tests.helpers.lossy_proxy import TO_GCS, TO_VEHICLE, LossyProxy
from tests.helpers.lossy_rig import lossy, make_mission
from tests.helpers.sitl import ROOT

M = mavlink
TRIALS = 20
CANCEL_TRIALS = 4
ITEMS = 200
COUNT_REPEAT_S = 0.5  # the passive GCS's MISSION_COUNT repeat, until the first request
DOWNLOAD_RETRY_S = 0.05  # the downloader's re-request timer
GIVE_UP_S = 300.0  # a transfer still unfinished then has failed (no assertion on time)
MISSION_IDS = {M.MAVLINK_MSG_ID_MISSION_ITEM_INT, M.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
               M.MAVLINK_MSG_ID_MISSION_REQUEST, M.MAVLINK_MSG_ID_MISSION_COUNT,
               M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST, M.MAVLINK_MSG_ID_MISSION_ACK}


def mission_frames(data: bytes) -> Iterator[bytes]:
    """The MAVLink 2 frames of mission-protocol messages in a datagram (cheap: headers only)."""
    i = 0
    while i + 10 <= len(data) and data[i] == 0xFD:
        length = 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
        if int.from_bytes(data[i + 7:i + 10], "little") in MISSION_IDS:
            yield data[i:i + length]
        i += length


class Tap:
    """What the proxy saw of the mission protocol: (direction, delivered, message) in order."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._codecs = {TO_GCS: Codec(), TO_VEHICLE: Codec()}
        self.events: list[tuple[str, bool, object]] = []

    def __call__(self, direction: str, data: bytes, delivered: bool) -> None:
        frames = b"".join(mission_frames(data))
        if not frames:
            return
        msgs = self._codecs[direction].parse(frames, datagram=True)
        with self._lock:
            self.events.extend((direction, delivered, m) for m in msgs)

    def mark(self) -> int:
        with self._lock:
            return len(self.events)

    def since(self, start: int) -> list[tuple[str, bool, object]]:
        with self._lock:
            return list(self.events[start:])


class PassiveGcs:
    """The passive ground station (module docstring) on a UDP socket to one proxy."""

    def __init__(self, port: int, target_system: int, sysid: int = 255, compid: int = 190) -> None:
        self.target = target_system
        self.sysid, self.compid = sysid, compid
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.connect(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.codec = Codec(sysid, compid)
        self.rx = Codec()
        self.sent: Counter[str] = Counter()
        self.requests_received = 0

    def close(self) -> None:
        self.sock.close()

    def send(self, msg) -> None:
        with contextlib.suppress(OSError):
            self.sock.send(self.codec.encode(msg))
        self.sent[msg.get_type()] += 1

    def receive(self, wait_s: float) -> list:
        """Mission messages from the vehicle addressed to us, within ``wait_s``."""
        self.sock.settimeout(max(wait_s, 0.001))
        try:
            data = self.sock.recv(65535)
        except (TimeoutError, ConnectionRefusedError):
            return []
        return [m for m in self.rx.parse(data, datagram=True)
                if m.get_srcSystem() == self.target and m.get_type().startswith("MISSION_")
                and getattr(m, "target_system", 0) == self.sysid]

    def upload(self, items: list[MissionItem], silent_after: int | None = None) -> int:
        """The final MISSION_ACK's type; with ``silent_after``, stop answering after that
        many requests (and still wait for the vehicle's verdict)."""
        count = M.MAVLink_mission_count_message(self.target, 1, len(items), 0)
        self.send(count)
        asked = False
        next_count = time.monotonic() + COUNT_REPEAT_S
        deadline = time.monotonic() + GIVE_UP_S
        while time.monotonic() < deadline:
            if not asked and time.monotonic() >= next_count:
                self.send(count)  # only until the first request
                next_count = time.monotonic() + COUNT_REPEAT_S
            for m in self.receive(0.05):
                if m.get_type() == "MISSION_ACK" and m.mission_type == 0 and asked:
                    return m.type
                if m.get_type() != "MISSION_REQUEST_INT" or not 0 <= m.seq < len(items):
                    continue
                asked = True
                self.requests_received += 1
                if silent_after is None or self.requests_received <= silent_after:
                    item = dataclasses.replace(items[m.seq], seq=m.seq)
                    self.send(item.to_mission_item_int(self.target, 1))
        raise AssertionError("the upload never ended")

    def _until(self, msg, pred: Callable) -> object:
        deadline = time.monotonic() + GIVE_UP_S
        while time.monotonic() < deadline:
            self.send(msg)
            retry_at = time.monotonic() + DOWNLOAD_RETRY_S
            while (left := retry_at - time.monotonic()) > 0:
                for m in self.receive(left):
                    if pred(m):
                        return m
        raise AssertionError(f"no answer to {msg.get_type()}")

    def download(self) -> list[MissionItem]:
        count = self._until(M.MAVLink_mission_request_list_message(self.target, 1, 0),
                            lambda m: m.get_type() == "MISSION_COUNT").count
        items = [MissionItem.from_mission_item_int(self._until(
            M.MAVLink_mission_request_int_message(self.target, 1, seq, 0),
            lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == s))
            for seq in range(count)]
        self.send(M.MAVLink_mission_ack_message(self.target, 1, M.MAV_MISSION_ACCEPTED, 0))
        return items


@dataclasses.dataclass
class Fleet:
    proc: subprocess.Popen
    proxies: list[LossyProxy]
    taps: list[Tap]


def _bind_proxies(n: int) -> tuple[list[LossyProxy], list[Tap]]:
    """n proxies whose vehicle ports are base, base + 10, ... (a fleet's port layout)."""
    rng = random.Random()
    for _ in range(100):
        base = rng.randrange(20000, 32000 - 10 * n)
        proxies: list[LossyProxy] = []
        taps = [Tap() for _ in range(n)]
        try:
            for i in range(n):
                proxies.append(LossyProxy(lossy(), lossy(), seed=1000 + i, vehicle_port=base + 10 * i,
                                          tap=taps[i]))
        except OSError:
            for p in proxies:
                p.stop()
            continue
        return proxies, taps
    raise RuntimeError("no free block of ports")


@pytest.fixture(scope="module")
def fleet() -> Iterator[Fleet]:
    n = TRIALS + CANCEL_TRIALS
    proxies, taps = _bind_proxies(n)
    base = proxies[0].vehicle_port
    cmd = [sys.executable, "-m", "amsim.cli", "run", "--count", str(n), "--tcp", "off",
           "--out", f"udpout:127.0.0.1:{base}", "--speedup", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        for p in proxies:
            p.start()
        for p in proxies:
            assert p.wait_for_vehicle(180.0), proc.stderr.read() if proc.poll() is not None else ""
        yield Fleet(proc, proxies, taps)
        assert proc.poll() is None, proc.stderr.read()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        for p in proxies:
            p.stop()


def _vehicle_sent(events, kind: str) -> list:
    return [m for d, delivered, m in events if d == TO_GCS and not delivered and m.get_type() == kind]


def _reached_vehicle(events, kind: str) -> list:
    return [m for d, delivered, m in events if d == TO_VEHICLE and delivered and m.get_type() == kind]


def _settled(tap: Tap, start: int, done: Callable[[list], bool]) -> list:
    """The tap's events since ``start`` once ``done`` holds (in-flight datagrams landed)."""
    deadline = time.monotonic() + 10.0
    while True:
        events = tap.since(start)
        if done(events) or time.monotonic() > deadline:
            return events
        time.sleep(0.05)


def _trial(fleet: Fleet, i: int) -> dict:
    proxy, tap = fleet.proxies[i], fleet.taps[i]
    gcs = PassiveGcs(proxy.gcs_port, target_system=1 + i)
    items = make_mission(i, ITEMS)
    try:
        t0 = time.monotonic()
        start = tap.mark()
        ack = gcs.upload(items)
        t_up = time.monotonic() - t0
        assert ack == M.MAV_MISSION_ACCEPTED, (i, ack)
        assert gcs.sent["MISSION_ITEM_INT"] == gcs.requests_received  # one item per request
        up = tap.since(start)
        down_start = tap.mark()
        t1 = time.monotonic()
        back = gcs.download()
        t_down = time.monotonic() - t1
        assert back == items, f"trial {i}: contents differ"

        def answered(events) -> bool:
            asked = Counter(m.seq for m in _reached_vehicle(events, "MISSION_REQUEST_INT"))
            return asked == Counter(m.seq for m in _vehicle_sent(events, "MISSION_ITEM_INT"))

        down = _settled(tap, down_start, answered)
    finally:
        gcs.close()
    # the vehicle answered every request that reached it, repeats included, with that item
    requests = _reached_vehicle(down, "MISSION_REQUEST_INT")
    assert answered(down), i
    assert len(_vehicle_sent(down, "MISSION_COUNT")) == len(_reached_vehicle(down, "MISSION_REQUEST_LIST"))
    # the downloader's final ACK gets no answer, and nothing after the vehicle's first COUNT
    # of the download is an ACK (the upload's repeated final ACKs stop when the GCS moves on)
    vehicle = [m for d, delivered, m in down if d == TO_GCS and not delivered]
    first_count = next(k for k, m in enumerate(vehicle) if m.get_type() == "MISSION_COUNT")
    assert [m for m in vehicle[first_count:] if m.get_type() == "MISSION_ACK"] == [], i
    up_requests = _vehicle_sent(up, "MISSION_REQUEST_INT")
    return {"trial": i, "upload_s": t_up, "download_s": t_down,
            "re_requests": len(up_requests) - ITEMS,
            "final_acks": len(_vehicle_sent(up, "MISSION_ACK")),
            "download_requests": len(requests)}


def test_passive_gcs_uploads_and_downloads_200_items_through_20_percent_loss(fleet):
    """20 trials side by side, each on its own vehicle and proxy: every upload ACCEPTED (the
    passive GCS heard it), every download identical, every request answered."""
    with ThreadPoolExecutor(TRIALS) as pool:
        results = list(pool.map(lambda i: _trial(fleet, i), range(TRIALS)))
    assert [r["trial"] for r in results] == list(range(TRIALS))
    stats = [p.stats for p in fleet.proxies[:TRIALS]]
    for direction in (TO_GCS, TO_VEHICLE):
        dropped = sum(s[direction].dropped for s in stats)
        received = sum(s[direction].received for s in stats)
        assert 0.17 < dropped / received < 0.23, (direction, dropped, received)
    up = [r["upload_s"] for r in results]
    down = [r["download_s"] for r in results]
    print(f"\n{TRIALS}/{TRIALS} trials passed, {ITEMS} items, 20 % loss each way, passive GCS: "
          f"upload mean {sum(up) / len(up):.1f} s (min {min(up):.1f}, max {max(up):.1f}); "
          f"download mean {sum(down) / len(down):.1f} s; vehicle re-requests per upload "
          f"{sorted(r['re_requests'] for r in results)}; final ACK copies "
          f"{sorted(r['final_acks'] for r in results)}")


def test_passive_gcs_learns_of_the_cancel_through_loss(fleet):
    """A passive GCS that stops answering after 10 requests: 8 s later the vehicle cancels,
    and the GCS, which sends nothing more, still hears OPERATION_CANCELLED through 20 %
    loss (the vehicle repeats it); the old mission stays."""
    def trial(i: int) -> int:
        proxy, tap = fleet.proxies[i], fleet.taps[i]
        gcs = PassiveGcs(proxy.gcs_port, target_system=1 + i)
        try:
            old = make_mission(100 + i, 12)
            assert gcs.upload(old) == M.MAV_MISSION_ACCEPTED
            gcs.download()  # moves on: no more copies of that ACK
            time.sleep(0.2)
            start = tap.mark()
            before = Counter(gcs.sent)
            gcs.requests_received = 0
            assert gcs.upload(make_mission(200 + i, 40), silent_after=10) == \
                M.MAV_MISSION_OPERATION_CANCELLED
            sent = gcs.sent - before
            assert sent["MISSION_ITEM_INT"] == 10 and set(sent) <= {"MISSION_ITEM_INT", "MISSION_COUNT"}
            cancels = [m for m in _vehicle_sent(tap.since(start), "MISSION_ACK")
                       if m.type == M.MAV_MISSION_OPERATION_CANCELLED]
            assert gcs.download() == old
            return len(cancels)
        finally:
            gcs.close()

    with ThreadPoolExecutor(CANCEL_TRIALS) as pool:
        copies = list(pool.map(trial, range(TRIALS, TRIALS + CANCEL_TRIALS)))
    assert all(1 <= n <= 6 for n in copies), copies
    print(f"\ncancel heard in {CANCEL_TRIALS}/{CANCEL_TRIALS} trials; copies sent {copies}")
