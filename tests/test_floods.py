"""Floods against a real ``amsim run``: connections, commands on one TCP link, UDP bursts.

Each flood must leave the vehicle flying, its telemetry and command answers flowing to a
legitimate ground station, and every pass of its loop within a bounded read budget. Time
is read from the vehicle's own messages (``time_boot_ms``: sim time); the wall-clock
figures printed are for docs/robustness.md and never asserted.
"""

from __future__ import annotations

import contextlib
import itertools
import re
import selectors
import socket
import threading
import time
from collections.abc import Callable, Iterator

import pytest

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.sockets import raise_open_file_limit
from amsim.sitl import CONTROL_PERIOD_S, READS_PER_PASS
from tests.helpers.sitl import SitlProcess, free_port, start_sitl, stop_sitl

M = mavlink
CONNECTION_ATTEMPTS = 2000
MAX_CLIENTS = 64
FLOOD_COMMANDS = 50_000
WAIT_S = 120.0  # a flood not over by then has failed (no assertion on durations)


class Client:
    """A ground station on one TCP connection: a thread reads and keeps every message."""

    def __init__(self, port: int, sysid: int = 255) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.codec = Codec(sysid, 190)
        self.msgs: list = []
        self._lock = threading.Lock()
        self._closed = False
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        rx = Codec()
        self.sock.settimeout(0.2)
        while not self._closed:
            try:
                data = self.sock.recv(1 << 20)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return
            got = rx.parse(data)
            with self._lock:
                self.msgs.extend(got)

    def send(self, msg) -> None:
        self.sock.sendall(self.codec.encode(msg))

    def snapshot(self) -> list:
        with self._lock:
            return list(self.msgs)

    def wait(self, pred: Callable[[list], object], timeout_s: float = WAIT_S):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            got = pred(self.snapshot())
            if got:
                return got
            time.sleep(0.05)
        raise AssertionError("the vehicle never answered")

    def command(self, cmd: int, *params: float) -> int:
        p = [*params, *[0.0] * (7 - len(params))]
        start = len(self.snapshot())
        self.send(M.MAVLink_command_long_message(1, 1, cmd, 0, *p))
        sysid = self.codec.src_system
        def answer(ms: list) -> tuple[int] | None:  # a 1-tuple: ACCEPTED is 0
            return next(((m.result,) for m in ms[start:] if m.get_type() == "COMMAND_ACK"
                         and m.command == cmd and m.target_system == sysid), None)

        (result,) = self.wait(answer, 60.0)
        return result

    def sim_ms(self) -> int:
        """The vehicle's latest time_boot_ms seen."""
        return next(m.time_boot_ms for m in reversed(self.snapshot()) if hasattr(m, "time_boot_ms"))

    def close(self) -> None:
        self._closed = True
        with contextlib.suppress(OSError):
            self.sock.close()
        self._thread.join(timeout=2)


def _altitude_m(client: Client) -> float:
    return next(m.relative_alt for m in reversed(client.snapshot())
                if m.get_type() == "GLOBAL_POSITION_INT") / 1000.0


def _fly(client: Client, alt_m: float = 5.0) -> None:
    """Arm, take off and wait to be up there."""
    assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                          float("nan"), alt_m) == M.MAV_RESULT_ACCEPTED
    client.wait(lambda ms: any(m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 0.8e3 * alt_m
                               for m in ms[-200:]))


def is_flood_ack(m) -> bool:
    return m.get_type() == "COMMAND_ACK" and m.target_system == 250


@pytest.fixture
def vehicle_1x() -> Iterator[SitlProcess]:
    s = start_sitl(speedup=1.0)
    yield s
    stop_sitl(s)


def _classify(socks: list[socket.socket], timeout_s: float = 30.0) -> tuple[int, int]:
    """(served, refused) among connected sockets: a served one receives telemetry, a refused
    one sees its connection closed."""
    sel = selectors.DefaultSelector()
    for s in socks:
        sel.register(s, selectors.EVENT_READ)
    served = refused = 0
    deadline = time.monotonic() + timeout_s
    while sel.get_map() and time.monotonic() < deadline:
        for key, _ in sel.select(0.5):
            sock = key.fileobj
            try:
                data = sock.recv(4096)
            except OSError:
                data = b""
            sel.unregister(sock)
            if data:
                served += 1
            else:
                refused += 1
    sel.close()
    return served, refused


def test_2000_tcp_connection_attempts_vehicle_flies_on_and_refuses_beyond_the_cap():
    """Until now 1 028 idle clients ended the process (select() and fd 1024). With 2 000
    attempts, 64 clients are served, the others' connections are closed at once; the
    vehicle stays in the air; the first client keeps telemetry and command answers; the
    refusals are told in a few rate-limited lines and STATUSTEXTs; freed slots serve new
    clients."""
    soft, _hard = raise_open_file_limit()  # this test process holds 2 000 sockets
    if 0 <= soft < CONNECTION_ATTEMPTS + 200:
        pytest.skip(f"open-file limit {soft} is below what the test needs")
    sitl = start_sitl(speedup=5.0)
    legit = Client(sitl.tcp_port)
    flood: list[socket.socket] = []
    failed = 0
    try:
        _fly(legit)
        t0_ms, t0_wall = legit.sim_ms(), time.monotonic()
        for _ in range(CONNECTION_ATTEMPTS):
            try:
                flood.append(socket.create_connection(("127.0.0.1", sitl.tcp_port), timeout=10))
            except OSError:
                failed += 1  # not even connected (a full accept queue): refused as well
        served, refused = _classify(flood)
        assert sitl.proc.poll() is None, sitl.proc.stderr.read()
        assert (served, refused + failed) == (MAX_CLIENTS - 1, CONNECTION_ATTEMPTS - MAX_CLIENTS + 1)
        # the first client: telemetry goes on, commands are answered, still flying
        before = legit.sim_ms()
        assert legit.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == \
            M.MAV_RESULT_ACCEPTED
        legit.wait(lambda ms: legit.sim_ms() >= before + 2000)
        assert _altitude_m(legit) > 4.0
        texts = [m.text for m in legit.snapshot() if m.get_type() == "STATUSTEXT"
                 and m.text.startswith("TCP full")]
        assert texts and texts[0].startswith(f"TCP full ({MAX_CLIENTS} clients): refused ")
        wall_s = time.monotonic() - t0_wall
        sim_s = (legit.sim_ms() - t0_ms) / 1000.0
        # idle clients gone: their slots serve new clients again
        for s in flood:
            s.close()
        flood.clear()
        late = Client(sitl.tcp_port, sysid=254)
        try:
            late.wait(lambda ms: any(m.get_type() == "HEARTBEAT" for m in ms))
        finally:
            late.close()
        assert sitl.proc.poll() is None
    finally:
        for s in flood:
            s.close()
        legit.close()
        stop_sitl(sitl)
    log = [line for line in sitl.proc.stderr.read().splitlines() if "refused" in line]
    assert log and re.search(rf"refused \d+ TCP client\(s\): {MAX_CLIENTS} connected", log[0])
    assert len(log) <= 2 + wall_s / 10.0  # rate-limited: one line per 10 s at most
    assert len(texts) <= len(log)
    print(f"\n{CONNECTION_ATTEMPTS} connection attempts: {served} served (+1 first client), "
          f"{refused} refused by the vehicle, {failed} not connected; vehicle alive and flying, "
          f"{sim_s:.1f} s sim in {wall_s:.1f} s wall; {len(log)} log lines, {len(texts)} STATUSTEXTs")


def test_50000_commands_on_one_tcp_connection_leave_every_pass_its_budget(vehicle_1x):
    """50 000 COMMAND_LONGs sent at once on one connection: they are read at most
    READS_PER_PASS per control period (in sim time, between telemetry stamps), so the
    physics and the heartbeat keep their rate; every one is answered, in order; another
    client's command is answered while the flood is still being read."""
    monitor = Client(vehicle_1x.tcp_port)
    flooder = Client(vehicle_1x.tcp_port, sysid=250)
    try:
        monitor.wait(lambda ms: any(hasattr(m, "time_boot_ms") for m in ms))
        cmd = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                             M.MAVLINK_MSG_ID_VFR_HUD, 250000, 0, 0, 0, 0, 0)
        blob = b"".join(flooder.codec.encode(cmd) for _ in range(FLOOD_COMMANDS))
        sender = threading.Thread(target=flooder.sock.sendall, args=(blob,), daemon=True)
        sender.start()

        def flood_acks(ms) -> list:
            return [m for m in ms if is_flood_ack(m)]

        monitor.wait(lambda ms: flood_acks(ms))
        assert monitor.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == \
            M.MAV_RESULT_ACCEPTED
        answered_during = len(flood_acks(monitor.snapshot()))
        monitor.wait(lambda ms: len(flood_acks(ms)) >= FLOOD_COMMANDS)
        sender.join(timeout=10)
        assert vehicle_1x.proc.poll() is None
    finally:
        flooder.close()
        monitor.close()
    msgs = monitor.snapshot()
    acks = flood_acks(msgs)
    assert len(acks) == FLOOD_COMMANDS and {m.result for m in acks} == {M.MAV_RESULT_ACCEPTED}
    assert answered_during < FLOOD_COMMANDS  # the other client did not wait for the flood
    # between two telemetry stamps t1 < t2, at most READS_PER_PASS per control period
    stamped = [(k, m.time_boot_ms) for k, m in enumerate(msgs) if hasattr(m, "time_boot_ms")]
    first = next(k for k, m in enumerate(msgs) if is_flood_ack(m))
    last = max(k for k, m in enumerate(msgs) if is_flood_ack(m))
    period_ms = CONTROL_PERIOD_S * 1000.0
    worst = 0.0
    for (k1, t1), (k2, t2) in itertools.pairwise(stamped):
        if k2 < first or k1 > last:
            continue
        between = sum(1 for m in msgs[k1:k2] if is_flood_ack(m))
        passes = round((t2 - t1) / period_ms) + 1
        assert between <= READS_PER_PASS * passes, (t1, t2, between)
        worst = max(worst, between / passes)
    during = [t for k, t in stamped if first <= k <= last]
    beats = sum(1 for m in msgs[first:last] if m.get_type() == "HEARTBEAT")
    span_s = (during[-1] - during[0]) / 1000.0
    assert span_s >= FLOOD_COMMANDS / READS_PER_PASS * CONTROL_PERIOD_S - 1.0
    assert beats >= int(span_s) - 1  # one a sim second throughout
    times = [(m.time_unix_usec, m.time_boot_ms) for m in msgs[first:last] if m.get_type() == "SYSTEM_TIME"]
    wall_s = (times[-1][0] - times[0][0]) / 1e6 if len(times) > 1 else float("nan")
    sim_s = (times[-1][1] - times[0][1]) / 1e3 if len(times) > 1 else float("nan")
    print(f"\n{FLOOD_COMMANDS} commands answered over {span_s:.1f} s of sim time, {beats} heartbeats; "
          f"at most {worst:.0f} per pass; the vehicle's clocks over the flood: {sim_s:.1f} s sim in "
          f"{wall_s:.1f} s wall")


def test_unpaced_udp_burst_is_mostly_answered():
    """A burst of commands sent without pause over UDP waits in the vehicle's large
    receive buffer (it was lost there, 85 % of 5 000): nearly all are answered."""
    port = free_port(socket.SOCK_DGRAM)
    sitl = start_sitl("--out", f"udpin:127.0.0.1:{port}", speedup=1.0)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        banner = [sitl.proc.stdout.readline() for _ in range(3)]
        granted = int(next(re.search(r"udpin:\S+ \(listening for UDP, receive buffer (\d+) KiB",
                                     line).group(1) for line in banner if "udpin" in line)) * 1024
        # a small datagram takes about 800 bytes of kernel buffer: a burst that fits twice
        burst = max(200, min(5000, granted // 2048))
        gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        gcs.bind(("127.0.0.1", 0))
        gcs.connect(("127.0.0.1", port))
        codec, rx = Codec(255, 190), Codec()
        acks = []
        stop = threading.Event()

        def read() -> None:
            gcs.settimeout(0.2)
            while not stop.is_set():
                try:
                    data = gcs.recv(65535)
                except TimeoutError:
                    continue
                except OSError:
                    return
                acks.extend(m for m in rx.parse(data, datagram=True) if m.get_type() == "COMMAND_ACK")

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        gcs.send(codec.encode(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)))
        cmd = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                             M.MAVLINK_MSG_ID_VFR_HUD, 250000, 0, 0, 0, 0, 0)
        frames = [codec.encode(cmd) for _ in range(burst)]
        for frame in frames:
            gcs.send(frame)
        deadline = time.monotonic() + 30.0
        last, still = -1, 0
        while time.monotonic() < deadline and still < 20:  # until 1 s without a new answer
            time.sleep(0.05)
            still = still + 1 if len(acks) == last else 0
            last = len(acks)
        stop.set()
        reader.join(timeout=2)
        assert sitl.proc.poll() is None
    finally:
        gcs.close()
        stop_sitl(sitl)
    assert len(acks) >= 0.9 * burst, (len(acks), burst, granted)
    print(f"\nUDP burst of {burst} commands: {len(acks)} answered; receive buffer granted "
          f"{granted // 1024} KiB")
