"""The TCP server link (``tcpin:HOST:PORT``): many clients, each with its own parser.

At most ``max_clients`` at once (``amsim run --max-tcp-clients``); one more is accepted
and closed at once, and counted. Each :meth:`TcpServer.poll` reads in turns, a chunk at
a time, up to its budget: a client sending without pause is read a little per pass
(TCP holds back the rest, in its buffers and then at the sender), and the others still
get their share.
"""

from __future__ import annotations

import socket
from collections import deque
from dataclasses import dataclass, field

from amsim.mavlink.dialect import Codec, MAVLinkMessage
from amsim.mavlink.link_base import (
    READ_BUDGET,
    LinkError,
    LinkUrl,
    PeerId,
    os_error_reason,
    resolve,
    take_in_turns,
)
from amsim.mavlink.signing import SigningState

__all__ = ["MAX_TCP_CLIENTS", "TcpServer"]

MAX_TCP_CLIENTS = 64
"""Default most clients of one server (``amsim run --max-tcp-clients``)."""
_TCP_CHUNK = 4096  # bytes read from a client at a time: a flood is parsed a little per pass
_MAX_ACCEPTS_PER_POLL = 64


@dataclass
class _TcpClient:
    """One accepted TCP client: its socket, parser, unsent bytes and unread messages."""

    sock: socket.socket
    addr: tuple[str, int]
    codec: Codec
    outbuf: bytearray
    backlog: deque[MAVLinkMessage] = field(default_factory=deque)
    closed: bool = False  # the client closed its side: drop it once its backlog is served


class TcpServer:
    """TCP server with many clients; closed clients are dropped.

    Parameters
    ----------
    host, port : str, int
        Address to listen on (port 0: any free port).
    max_buffer_bytes : int
        Unsent bytes kept per client; frames beyond are dropped whole (a slow
        client loses telemetry rather than stalling the loop).
    max_clients : int
        Clients served at once; one more is accepted and closed at once, and counted in
        ``refused_clients`` (a flood of connections cannot exhaust the process).

    Raises
    ------
    LinkError
        If the address cannot be bound (e.g. already in use).
    """

    signing: SigningState | None = None  # checks received signatures (LinkSet.use_signing)

    def __init__(self, host: str, port: int, max_buffer_bytes: int = 1 << 20,
                 max_clients: int = MAX_TCP_CLIENTS) -> None:
        self.url = LinkUrl("tcpin", host, port)
        self.max_buffer_bytes = max_buffer_bytes
        self.max_clients = max_clients
        self._clients: dict[PeerId, _TcpClient] = {}
        self._turn = 0  # which client reads first, rotating: fair under a flood
        self.dropped_bytes = 0
        self.refused_clients = 0
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.setblocking(False)
            sock.bind(resolve(host, port))
            sock.listen(128)
        except OSError as exc:
            sock.close()
            raise LinkError(f"cannot listen on {self.url}: {os_error_reason(exc)}") from None
        self._sock: socket.socket | None = sock

    @property
    def address(self) -> tuple[str, int]:
        """Local (host, port) of the listening socket."""
        if self._sock is None:
            raise LinkError(f"{self.url} is closed")
        host, port = self._sock.getsockname()[:2]
        return host, port

    def _peer_id(self, addr: tuple[str, int]) -> PeerId:
        return f"{self.url}@{addr[0]}:{addr[1]}"

    def peers(self) -> list[PeerId]:
        """Connected clients."""
        return list(self._clients)

    def sockets(self) -> list[socket.socket]:
        """The listening socket and every client's still open."""
        listening = [] if self._sock is None else [self._sock]
        return listening + [c.sock for c in self._clients.values() if not c.closed]

    def pending(self) -> int:
        """Messages read from clients and not yet returned."""
        return sum(len(c.backlog) for c in self._clients.values())

    def quiet(self) -> bool:
        """Nothing for :meth:`poll` to do unless a socket has input: no backlog, no output
        waiting to be flushed, no client gone (to drop)."""
        return not any(c.backlog or c.outbuf or c.closed for c in self._clients.values())

    def poll(self, budget: int = READ_BUDGET) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Read up to ``budget`` messages in turns (each client with input gets an equal
        share, a client that has less leaves its share to the others), accept new
        clients, flush pending output."""
        out = take_in_turns(list(self._clients), budget, self._turn,
                            lambda peer, n: [(peer, m) for m in self._take(peer, n)])
        self._turn += 1
        self._accept()  # after reading: a client that just left has freed its place
        for peer in list(self._clients):
            self._flush(peer)
        return out

    def _take(self, peer: PeerId, n: int) -> list[MAVLinkMessage]:
        """Up to ``n`` messages of one client, reading at most ``n`` chunks."""
        client = self._clients[peer]
        out: list[MAVLinkMessage] = []
        reads = 0
        while len(out) < n:
            if client.backlog:
                out.append(client.backlog.popleft())
                continue
            if client.closed or reads >= n:
                break
            reads += 1
            try:
                data = client.sock.recv(_TCP_CHUNK)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                data = b""
            if not data:
                client.closed = True
                break
            client.backlog.extend(client.codec.parse(data))
        if client.closed and not client.backlog:
            self._drop(peer)
        return out

    def send(self, data: bytes) -> None:
        """Queue ``data`` for every client and write what the sockets take."""
        for peer in list(self._clients):
            self.send_to(peer, data)

    def send_to(self, peer_id: PeerId, data: bytes) -> bool:
        """Queue ``data`` for one client."""
        client = self._clients.get(peer_id)
        if client is None:
            return False
        if len(client.outbuf) + len(data) > self.max_buffer_bytes:
            self.dropped_bytes += len(data)
        else:
            client.outbuf += data
        self._flush(peer_id)
        return True

    def describe(self) -> str:
        """Start-up line."""
        host, port = self.address
        return f"tcpin:{host}:{port} (TCP server, at most {self.max_clients} clients)"

    def close(self) -> None:
        """Close the clients and the listening socket."""
        for peer in list(self._clients):
            self._drop(peer)
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def _accept(self) -> None:
        if self._sock is None:
            return
        for _ in range(_MAX_ACCEPTS_PER_POLL):
            try:
                conn, addr = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # e.g. out of file descriptors: the client waits in the backlog
            if len(self._clients) >= self.max_clients:
                conn.close()  # full: the client sees the connection closed at once
                self.refused_clients += 1
                continue
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            addr = (addr[0], addr[1])
            self._clients[self._peer_id(addr)] = _TcpClient(conn, addr, Codec(signing=self.signing),
                                                            bytearray())

    def _flush(self, peer: PeerId) -> None:
        client = self._clients[peer]
        while client.outbuf and not client.closed:
            try:
                sent = client.sock.send(client.outbuf)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                client.closed = True  # dropped once what it sent has been served
                return
            del client.outbuf[:sent]

    def _drop(self, peer: PeerId) -> None:
        client = self._clients.pop(peer, None)
        if client is not None:
            client.sock.close()
