"""Links on real loopback sockets: udpout, udpin, tcpin, LinkSet, errors."""

import socket
import time

import pytest

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.links import (
    LinkError,
    LinkSet,
    LinkUrl,
    TcpServer,
    UdpIn,
    UdpOut,
    open_link,
)

M = mavlink


def free_port(kind=socket.SOCK_DGRAM):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def heartbeat_bytes(codec):
    return codec.encode(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))


def poll_until(link, n=1, timeout_s=2.0):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < n and time.monotonic() < deadline:
        got += link.poll()
        if len(got) < n:
            time.sleep(0.005)
    return got


def recv_msgs(sock, codec, timeout_s=2.0):
    sock.settimeout(timeout_s)
    if sock.type == socket.SOCK_DGRAM:
        data, addr = sock.recvfrom(65535)
        return codec.parse(data, datagram=True), addr
    return codec.parse(sock.recv(65535)), None


def test_url_parsing():
    assert LinkUrl.parse("udpout:127.0.0.1:14550") == LinkUrl("udpout", "127.0.0.1", 14550)
    assert str(LinkUrl.parse("tcpin:127.0.0.1:5760")) == "tcpin:127.0.0.1:5760"
    for bad in (
        "udp:1.2.3.4:5",
        "tcpin:127.0.0.1",
        "udpin:127.0.0.1:x",
        "udpin::5",
        "udpout:127.0.0.1:70000",
    ):
        with pytest.raises(LinkError, match="invalid link URL"):
            LinkUrl.parse(bad)


def test_udpout_sends_to_gcs_and_reads_replies():
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    port = gcs.getsockname()[1]
    link = open_link(f"udpout:127.0.0.1:{port}")
    try:
        assert isinstance(link, UdpOut)
        assert link.address[0] == "127.0.0.1"  # loopback by default
        assert link.describe().startswith(f"udpout:127.0.0.1:{port}")
        assert link.poll() == []  # nothing yet, never blocks
        link.send(heartbeat_bytes(Codec(1, 1)))
        msgs, addr = recv_msgs(gcs, Codec())
        assert [m.get_type() for m in msgs] == ["HEARTBEAT"] and addr == link.address
        gcs.sendto(heartbeat_bytes(Codec(255, 190)), addr)
        ((peer, msg),) = poll_until(link)
        assert msg.get_srcSystem() == 255 and peer in link.peers()
    finally:
        link.close()
        gcs.close()


def test_udpout_without_listener_does_not_raise():
    link = UdpOut("127.0.0.1", free_port())
    try:
        for _ in range(5):
            link.send(heartbeat_bytes(Codec()))
            assert link.poll() == []
    finally:
        link.close()


def test_udpin_replies_to_every_peer():
    link = UdpIn("127.0.0.1", 0)
    host, port = link.address
    peers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
    try:
        for i, s in enumerate(peers):
            s.sendto(heartbeat_bytes(Codec(250 + i, 190)), (host, port))
        got = poll_until(link, 2)
        assert sorted(m.get_srcSystem() for _, m in got) == [250, 251]
        assert len(link.peers()) == 2
        link.send(heartbeat_bytes(Codec(1, 1)))
        for s in peers:
            msgs, _ = recv_msgs(s, Codec())
            assert msgs[0].get_srcSystem() == 1
        target = got[0][0]
        assert link.send_to(target, heartbeat_bytes(Codec(1, 1)))
        assert not link.send_to("udpin:nowhere@1.2.3.4:5", b"x")
    finally:
        link.close()
        for s in peers:
            s.close()


def test_udpin_garbage_then_valid_frame():
    link = UdpIn("127.0.0.1", 0)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.sendto(b"\xfd\xff" + bytes(range(50)), link.address)
        s.sendto(heartbeat_bytes(Codec(255, 190)), link.address)
        got = poll_until(link)
        assert [m.get_type() for _, m in got] == ["HEARTBEAT"]
    finally:
        link.close()
        s.close()


def test_tcp_server_many_clients_and_drops_closed():
    server = TcpServer("127.0.0.1", 0)
    clients = []
    try:
        for i in range(3):
            c = socket.create_connection(server.address, timeout=2)
            c.sendall(heartbeat_bytes(Codec(240 + i, 190)))
            clients.append(c)
        got = poll_until(server, 3)
        assert sorted(m.get_srcSystem() for _, m in got) == [240, 241, 242]
        assert len({p for p, _ in got}) == 3 and len(server.peers()) == 3
        # a frame split across TCP segments
        frame = heartbeat_bytes(Codec(243, 190))
        clients[0].sendall(frame[:4])
        time.sleep(0.02)
        assert server.poll() == []
        clients[0].sendall(frame[4:])
        ((_, msg),) = poll_until(server)
        assert msg.get_srcSystem() == 243
        server.send(heartbeat_bytes(Codec(1, 1)))
        for c in clients:
            msgs, _ = recv_msgs(c, Codec())
            assert msgs[0].get_srcSystem() == 1
        clients[1].close()
        deadline = time.monotonic() + 10  # a guard: the loop ends as soon as it holds
        while len(server.peers()) == 3 and time.monotonic() < deadline:
            server.poll()
            time.sleep(0.01)
        assert len(server.peers()) == 2
        server.send(heartbeat_bytes(Codec(1, 1)))  # no error for the others
    finally:
        server.close()
        for c in clients:
            c.close()


def test_tcp_port_in_use_message():
    holder = TcpServer("127.0.0.1", 0)
    port = holder.address[1]
    try:
        with pytest.raises(LinkError) as info:
            open_link(f"tcpin:127.0.0.1:{port}")
        assert str(info.value) == (f"cannot listen on tcpin:127.0.0.1:{port}: address already in use")
    finally:
        holder.close()


def test_udp_port_in_use_message():
    holder = UdpIn("127.0.0.1", 0)
    port = holder.address[1]
    try:
        with pytest.raises(
            LinkError, match=f"^cannot listen on udpin:127.0.0.1:{port}: address already in use$"
        ):
            UdpIn("127.0.0.1", port)
    finally:
        holder.close()


def test_linkset_polls_and_broadcasts():
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    tcp_port = free_port(socket.SOCK_STREAM)
    links = LinkSet.from_urls([f"udpout:127.0.0.1:{gcs.getsockname()[1]}", f"tcpin:127.0.0.1:{tcp_port}"])
    client = None
    try:
        assert len(links) == 2 and len(links.describe()) == 2
        assert "tcpin:127.0.0.1" in links.describe()[1]
        client = socket.create_connection(("127.0.0.1", tcp_port), timeout=2)
        client.sendall(heartbeat_bytes(Codec(200, 190)))
        got = []
        deadline = time.monotonic() + 10  # a guard: the loop ends as soon as it holds
        while not got and time.monotonic() < deadline:
            got = links.poll_all()
            time.sleep(0.005)
        ((peer, msg),) = got
        assert msg.get_srcSystem() == 200 and peer.startswith("tcpin:")
        links.broadcast(heartbeat_bytes(Codec(1, 1)))
        assert recv_msgs(gcs, Codec())[0][0].get_srcSystem() == 1
        assert recv_msgs(client, Codec())[0][0].get_srcSystem() == 1
        assert links.send_to(peer, heartbeat_bytes(Codec(1, 1)))
        assert not links.send_to("nobody", b"")
    finally:
        links.close()
        gcs.close()
        if client is not None:
            client.close()


def test_linkset_from_urls_closes_opened_on_failure():
    holder = TcpServer("127.0.0.1", 0)
    udp_port = free_port()
    try:
        with pytest.raises(LinkError, match="address already in use"):
            LinkSet.from_urls([f"udpin:127.0.0.1:{udp_port}", f"tcpin:127.0.0.1:{holder.address[1]}"])
        UdpIn("127.0.0.1", udp_port).close()  # was released
    finally:
        holder.close()
