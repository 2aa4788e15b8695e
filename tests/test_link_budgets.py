"""Read budgets, fairness, the TCP client cap and the socket watcher, on real sockets."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.link_base import take_in_turns
from amsim.mavlink.links import UDP_RECEIVE_BUFFER_BYTES, LinkSet, TcpServer, UdpIn
from amsim.mavlink.sockets import SocketWatcher, raise_open_file_limit
from amsim.sitl import MIN_READS_PER_PASS, READS_PER_PASS, RefusalNotice, reads_per_pass
from tests.helpers.bench import Bench

M = mavlink


def beat(sysid: int, n: int = 1) -> bytes:
    codec = Codec(sysid, 190)
    return b"".join(codec.encode(M.MAVLink_heartbeat_message(6, 8, 0, 0, i % 256, 3)) for i in range(n))


def drain(link, budget: int, want: int, timeout_s: float = 5.0) -> list[list]:
    """Polls of at most ``budget`` until ``want`` messages came; each poll's messages."""
    polls: list[list] = []
    deadline = time.monotonic() + timeout_s
    while sum(map(len, polls)) < want and time.monotonic() < deadline:
        got = link.poll(budget)
        if got:
            polls.append(got)
        else:
            time.sleep(0.002)
    return polls


# ------------------------------------------------------------------ pure helpers
def test_take_in_turns_gives_equal_shares_and_passes_on_what_one_leaves():
    have = {"a": list(range(100)), "b": list(range(3)), "c": list(range(100))}

    def take(name, n):
        got, have[name] = have[name][:n], have[name][n:]
        return [(name, x) for x in got]

    out = take_in_turns(["a", "b", "c"], 30, 0, take)
    assert len(out) == 30
    counts = {k: sum(1 for n, _ in out if n == k) for k in have}
    assert counts["b"] == 3 and abs(counts["a"] - counts["c"]) <= 1  # b's unused share split
    assert take_in_turns(["a", "c"], 7, 1, take)[0][0] == "c"  # turn 1 starts with the second
    assert take_in_turns([], 10, 0, take) == []
    left = sum(map(len, have.values()))
    assert len(take_in_turns(["a", "b", "c"], 1000, 0, take)) == left  # all, when the budget allows


def test_reads_per_pass_and_refusal_notice():
    assert reads_per_pass(1.0) == reads_per_pass(0.0) == reads_per_pass(0.5) == READS_PER_PASS
    assert reads_per_pass(2.0) == READS_PER_PASS // 2
    assert reads_per_pass(1000.0) == MIN_READS_PER_PASS
    notice = RefusalNotice(interval_s=10.0)
    assert notice.due(0, 0.0) == 0
    assert notice.due(3, 1.0) == 3  # the first at once
    assert notice.due(50, 5.0) == 0  # then not before 10 s
    assert notice.due(900, 10.9) == 0
    assert notice.due(901, 11.0) == 898  # one summary of what came since
    assert notice.due(901, 30.0) == 0  # nothing new: nothing to tell


# ------------------------------------------------------------------------- TCP
def test_tcp_server_refuses_clients_beyond_its_cap_and_serves_again_when_one_leaves():
    server = TcpServer("127.0.0.1", 0, max_clients=3)
    clients = [socket.create_connection(server.address, timeout=2) for _ in range(5)]
    try:
        deadline = time.monotonic() + 10  # a guard: the loop ends as soon as it holds
        while server.refused_clients < 2 and time.monotonic() < deadline:
            server.poll()
            time.sleep(0.01)
        assert len(server.peers()) == 3 and server.refused_clients == 2
        server.send(beat(1))
        answers = []
        for c in clients:
            c.settimeout(2)
            try:
                answers.append(len(c.recv(100)) > 0)
            except ConnectionResetError:
                answers.append(False)
        assert sorted(answers) == [False, False, True, True, True]  # two closed at once
        assert "at most 3 clients" in server.describe()
        clients[answers.index(True)].close()
        newcomer = socket.create_connection(server.address, timeout=2)
        clients.append(newcomer)
        newcomer.sendall(beat(77))
        got = [m for polls in drain(server, 64, 1) for _, m in polls]
        assert [m.get_srcSystem() for m in got] == [77] and server.refused_clients == 2
    finally:
        server.close()
        for c in clients:
            c.close()


def test_tcp_flood_is_read_within_the_budget_fairly_and_nothing_is_lost():
    server = TcpServer("127.0.0.1", 0)
    flooder = socket.create_connection(server.address, timeout=2)
    quiet = socket.create_connection(server.address, timeout=2)
    try:
        deadline = time.monotonic() + 10  # a guard: the loop ends as soon as it holds
        while len(server.peers()) < 2 and time.monotonic() < deadline:
            server.poll()
        flooder.sendall(beat(10, 3000))
        quiet.sendall(beat(20, 5))
        time.sleep(0.1)
        polls = drain(server, 64, 3005)
        assert all(len(p) <= 64 for p in polls)
        assert sum(map(len, polls)) == 3005
        assert {m.get_srcSystem() for _, m in polls[0]} == {10, 20}  # the quiet one is not starved
        seqs = [m.get_seq() for p in polls for _, m in p if m.get_srcSystem() == 10]
        assert seqs == [i % 256 for i in range(3000)]  # in order, none lost
        assert server.pending() == 0
    finally:
        server.close()
        flooder.close()
        quiet.close()


def test_tcp_client_that_sends_and_closes_at_once_is_still_heard():
    server = TcpServer("127.0.0.1", 0)
    try:
        with socket.create_connection(server.address, timeout=2) as c:
            c.sendall(beat(33, 500))
        time.sleep(0.1)
        polls = drain(server, 50, 500)
        assert sum(map(len, polls)) == 500
        deadline = time.monotonic() + 10  # a guard: the loop ends as soon as it holds
        while server.peers() and time.monotonic() < deadline:
            server.poll()
        assert server.peers() == []  # dropped once served
    finally:
        server.close()


# ------------------------------------------------------------------------- UDP
def test_udp_socket_asks_for_a_large_buffer_and_reads_a_burst_within_the_budget():
    link = UdpIn("127.0.0.1", 0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert link.rcvbuf_bytes > 0
        assert f"receive buffer {link.rcvbuf_bytes // 1024} KiB" in link.describe()
        rmem_max = Path("/proc/sys/net/core/rmem_max")  # what Linux allows at most
        if rmem_max.exists():
            assert link.rcvbuf_bytes >= min(UDP_RECEIVE_BUFFER_BYTES, int(rmem_max.read_text()))
        for i in range(300):
            sender.sendto(beat(40 + i % 3, 1), link.address)
        polls = drain(link, 100, 300)
        assert [len(p) for p in polls][:3] == [100, 100, 100]
    finally:
        link.close()
        sender.close()


def test_linkset_shares_its_budget_across_links_and_waits_for_a_backlog():
    udp = UdpIn("127.0.0.1", 0)
    tcp = TcpServer("127.0.0.1", 0)
    links = LinkSet([udp, tcp])
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client = socket.create_connection(tcp.address, timeout=2)
    try:
        for _ in range(200):
            sender.sendto(beat(50, 2), udp.address)  # two messages a datagram
        time.sleep(0.05)
        client.sendall(beat(60))
        time.sleep(0.05)
        got = []
        deadline = time.monotonic() + 10  # a guard: the loop ends as soon as it holds
        while not any(m.get_srcSystem() == 60 for _, m in got) and time.monotonic() < deadline:
            got += links.poll_all(32)
        assert len(got) <= 64  # the TCP client's frame came in the first or second poll
        assert links.pending() > 0  # the second message of the last datagram read waits
        assert links.wait(10.0)  # at once: a backlog waits for a poll
    finally:
        links.close()
        sender.close()
        client.close()


# -------------------------------------------------------------------- watcher
def test_socket_watcher_beyond_1024_descriptors_and_reused_numbers():
    soft, _ = raise_open_file_limit()
    if 0 <= soft < 2400:
        pytest.skip(f"open-file limit {soft}")
    pairs = [socket.socketpair() for _ in range(1100)]  # 2 200 descriptors, most above 1024
    watcher = SocketWatcher()
    try:
        watcher.sync("a", [b for _, b in pairs[:600]])
        watcher.sync("b", [b for _, b in pairs[600:]])
        assert watcher.wait(0.0) == set()
        pairs[1099][0].send(b"x")
        assert pairs[1099][1].fileno() > 1024
        assert watcher.wait(1.0) == {"b"}
        pairs[1099][1].recv(1)
        # a socket of "a" closes; its number goes to a new socket of "b"
        fd = pairs[0][1].fileno()
        pairs[0][1].close()
        new = socket.socketpair()
        reused = new[1] if new[1].fileno() == fd else new[0]
        assert fd in (new[0].fileno(), new[1].fileno())
        watcher.sync("b", [*[b for _, b in pairs[600:]], reused])
        watcher.sync("a", [b for _, b in pairs[1:600]])
        (new[0] if reused is new[1] else new[1]).send(b"y")
        assert watcher.wait(1.0) == {"b"}
        new[0].close()
        new[1].close()
    finally:
        watcher.close()
        for a, b in pairs:
            a.close()
            b.close()


# ------------------------------------------------------------ the vehicle loop
def test_a_pass_reads_at_most_its_budget_and_the_rest_waits_for_the_next():
    bench = Bench()
    budget = bench.sitl.read_budget
    cmd = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                         M.MAVLINK_MSG_ID_VFR_HUD, 250000, 0, 0, 0, 0, 0)
    n = budget * 3 + 7
    for _ in range(n):
        bench.feed(bench.gcs.encode(cmd))  # one a datagram: the fake link's budget counts datagrams
    t0 = bench.vehicle.time_s
    acks = []
    for _ in range(5):
        before = bench.sitl.messages_in
        acks.append(sum(1 for m in bench.steps(1) if m.get_type() == "COMMAND_ACK"))
        assert bench.sitl.messages_in - before <= budget
    assert acks == [budget, budget, budget, 7, 0]
    assert bench.vehicle.time_s == pytest.approx(t0 + 5 * 0.02)
    assert bench.sitl.reads_left == budget  # nothing left to read in the last pass
