"""Non-blocking MAVLink links owned by one single-threaded loop.

URLs are spelled as pymavlink spells them:

- ``udpout:HOST:PORT`` — send to a GCS listening there (QGC, MAVProxy, amgcs on
  14550) and read its replies on the same socket;
- ``udpin:HOST:PORT`` — listen there and reply to every peer that sent to it;
- ``tcpin:HOST:PORT`` — TCP server, many clients, each with its own parser
  (:mod:`amsim.mavlink.tcp_server`).

Every link has ``poll(budget) -> list[(peer_id, msg)]`` (never blocks, returns at most
``budget`` messages, keeps the rest for the next call, fair across peers) and
``send(data)`` to all its peers.  Sockets bind to loopback unless a non-loopback
host is given explicitly.  UDP sockets ask for a large receive buffer
(:data:`UDP_RECEIVE_BUFFER_BYTES`) so that a burst waits in the kernel instead of being
lost there; the TCP server takes at most ``max_clients`` clients and refuses the others.
"""

from __future__ import annotations

import contextlib
import socket
from collections import deque
from collections.abc import Iterator

from amsim.mavlink.dialect import Codec, MAVLinkMessage
from amsim.mavlink.link_base import (
    MAX_DATAGRAM,
    READ_BUDGET,
    SCHEMES,
    Link,
    LinkError,
    LinkUrl,
    PeerId,
    is_loopback,
    os_error_reason,
    resolve,
    take_in_turns,
)
from amsim.mavlink.signing import SigningState
from amsim.mavlink.sockets import SocketWatcher
from amsim.mavlink.tcp_server import MAX_TCP_CLIENTS, TcpServer

__all__ = [
    "MAX_TCP_CLIENTS",
    "READ_BUDGET",
    "SCHEMES",
    "UDP_RECEIVE_BUFFER_BYTES",
    "Link",
    "LinkError",
    "LinkSet",
    "LinkUrl",
    "PeerId",
    "TcpServer",
    "UdpIn",
    "UdpOut",
    "is_trusted_peer",
    "open_link",
]

UDP_RECEIVE_BUFFER_BYTES = 4 << 20
"""Receive buffer asked for each UDP socket (the kernel may grant less: ``rcvbuf_bytes``)."""
_MAX_UDP_PEERS = 32


class _UdpBase:
    """Shared datagram reading for both UDP links."""

    signing: SigningState | None = None  # checks received signatures (LinkSet.use_signing)

    def __init__(self, url: LinkUrl) -> None:
        self.url = url
        self._sock: socket.socket | None = None
        self._codecs: dict[tuple[str, int], Codec] = {}
        self._backlog: deque[tuple[PeerId, MAVLinkMessage]] = deque()
        self.bytes_out = 0
        self.bytes_in = 0
        self.dropped_datagrams = 0  # the socket buffer was full: lost on our side
        self.rcvbuf_bytes = 0  # receive buffer the kernel granted

    def _peer_id(self, addr: tuple[str, int]) -> PeerId:
        return f"{self.url}@{addr[0]}:{addr[1]}"

    def _use(self, sock: socket.socket) -> None:
        """Adopt the bound socket: non-blocking, with a large receive buffer."""
        sock.setblocking(False)
        with contextlib.suppress(OSError):  # else the kernel's default
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)
        self.rcvbuf_bytes = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        self._sock = sock

    def _buffer_note(self) -> str:
        return f"receive buffer {self.rcvbuf_bytes // 1024} KiB"

    @property
    def address(self) -> tuple[str, int]:
        """Local (host, port) of the socket."""
        if self._sock is None:
            raise LinkError(f"{self.url} is closed")
        host, port = self._sock.getsockname()[:2]
        return host, port

    def pending(self) -> int:
        """Messages read and not yet returned."""
        return len(self._backlog)

    def quiet(self) -> bool:
        """Nothing for :meth:`poll` to do unless the socket has input (no backlog)."""
        return not self._backlog

    def poll(self, budget: int = READ_BUDGET) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Up to ``budget`` messages from at most ``budget`` datagrams; one parser per
        source address. What is not read waits in the socket's (large) buffer."""
        out: list[tuple[PeerId, MAVLinkMessage]] = []
        reads = 0
        while len(out) < budget:
            if self._backlog:
                out.append(self._backlog.popleft())
                continue
            if self._sock is None or reads >= budget:
                break
            reads += 1
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # ICMP port unreachable from an earlier send
            except OSError:
                break
            addr = (addr[0], addr[1])
            self.bytes_in += len(data)
            peer = self._peer_id(addr)
            self._backlog.extend((peer, m) for m in self._codec_for(addr).parse(data, datagram=True))
        return out

    def _codec_for(self, addr: tuple[str, int]) -> Codec:
        codec = self._codecs.get(addr)
        if codec is None:
            if len(self._codecs) >= _MAX_UDP_PEERS:
                del self._codecs[next(iter(self._codecs))]
            codec = self._codecs[addr] = Codec(signing=self.signing)
        return codec

    def _sendto(self, data: bytes, addr: tuple[str, int]) -> None:
        if self._sock is None:
            return
        try:
            self.bytes_out += self._sock.sendto(data, addr)
        except (BlockingIOError, InterruptedError):
            self.dropped_datagrams += 1  # a full socket buffer drops the datagram
        except ConnectionRefusedError:
            pass  # nobody listens there (yet): UDP telemetry is best effort
        except OSError:
            pass  # e.g. network unreachable; UDP telemetry is best effort

    def sockets(self) -> list[socket.socket]:
        """The socket to watch for input."""
        return [] if self._sock is None else [self._sock]

    def send_to(self, peer_id: PeerId, data: bytes) -> bool:
        """Send to one peer that has sent to this link."""
        for addr in self._codecs:
            if self._peer_id(addr) == peer_id:
                self._sendto(data, addr)
                return True
        return False

    def close(self) -> None:
        """Close the socket."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class UdpOut(_UdpBase):
    """Send to a fixed address and read replies on the same socket.

    Like ArduPilot's and pymavlink's ``udpout``.  The socket binds to an
    ephemeral port on loopback when the destination is loopback.

    Parameters
    ----------
    host, port : str, int
        Destination (a GCS listening with ``udpin``).

    Raises
    ------
    LinkError
        If the host does not resolve or the socket cannot be opened.
    """

    def __init__(self, host: str, port: int) -> None:
        super().__init__(LinkUrl("udpout", host, port))
        try:
            self._dest = resolve(host, port)
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind(("127.0.0.1" if is_loopback(self._dest[0]) else "0.0.0.0", 0))
        except OSError as exc:
            raise LinkError(f"cannot send to {self.url}: {os_error_reason(exc)}") from None
        self._use(sock)

    def send(self, data: bytes) -> None:
        """Send to the destination (also the peer that replies)."""
        self._sendto(data, self._dest)

    def peers(self) -> list[PeerId]:
        """The destination."""
        return [self._peer_id(self._dest)]

    def send_to(self, peer_id: PeerId, data: bytes) -> bool:
        """Send to the destination or to another address that replied."""
        if peer_id == self._peer_id(self._dest):
            self._sendto(data, self._dest)
            return True
        return super().send_to(peer_id, data)

    def describe(self) -> str:
        """Start-up line."""
        return f"{self.url} (sending telemetry to {self._dest[0]}:{self._dest[1]}, {self._buffer_note()})"


class UdpIn(_UdpBase):
    """Listen on a UDP port and reply to every peer that sent to it.

    Parameters
    ----------
    host, port : str, int
        Address to bind (port 0: any free port).

    Raises
    ------
    LinkError
        If the address cannot be bound (e.g. already in use).
    """

    def __init__(self, host: str, port: int) -> None:
        super().__init__(LinkUrl("udpin", host, port))
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(resolve(host, port))
        except OSError as exc:
            sock.close()
            raise LinkError(f"cannot listen on {self.url}: {os_error_reason(exc)}") from None
        self._use(sock)

    def send(self, data: bytes) -> None:
        """Send to every peer heard so far."""
        for addr in list(self._codecs):
            self._sendto(data, addr)

    def peers(self) -> list[PeerId]:
        """Peers that have sent to this port."""
        return [self._peer_id(a) for a in self._codecs]

    def describe(self) -> str:
        """Start-up line."""
        host, port = self.address
        return f"udpin:{host}:{port} (listening for UDP, {self._buffer_note()})"


def is_trusted_peer(peer_id: PeerId) -> bool:
    """Whether a peer may send SETUP_SIGNING: a TCP client connected from loopback.

    The SITL's stand-in for the USB port over which ArduPilot and the MAVLink spec
    share a signing key; never UDP, whose source address anyone can forge.
    """
    url, _, addr = peer_id.partition("@")
    return url.startswith("tcpin:") and is_loopback(addr.rpartition(":")[0])


def open_link(url: str, max_tcp_clients: int = MAX_TCP_CLIENTS) -> Link:
    """Open the link named by a pymavlink-style URL (a TCP server takes at most
    ``max_tcp_clients`` clients).

    Raises
    ------
    LinkError
        For a malformed URL or a socket that cannot be opened.
    """
    parsed = LinkUrl.parse(url)
    if parsed.scheme == "udpout":
        return UdpOut(parsed.host, parsed.port)
    if parsed.scheme == "udpin":
        return UdpIn(parsed.host, parsed.port)
    return TcpServer(parsed.host, parsed.port, max_clients=max_tcp_clients)


class LinkSet:
    """All links of the vehicle: poll them together, broadcast to all.

    Parameters
    ----------
    links : iterable of Link, optional
        Initial links.
    """

    def __init__(self, links: list[Link] | None = None) -> None:
        self._links: list[Link] = list(links or [])
        self._watcher = SocketWatcher()
        self._turn = 0
        self._quiet = [getattr(link, "quiet", None) for link in self._links]  # (per pass)

    @classmethod
    def from_urls(cls, urls: list[str], max_tcp_clients: int = MAX_TCP_CLIENTS) -> LinkSet:
        """Open every URL; on failure close those already open and re-raise."""
        opened: list[Link] = []
        try:
            for url in urls:
                opened.append(open_link(url, max_tcp_clients))
        except LinkError:
            for link in opened:
                link.close()
            raise
        return cls(opened)

    def add(self, link: Link) -> None:
        """Add a link."""
        self._links.append(link)
        self._quiet.append(getattr(link, "quiet", None))

    def use_signing(self, state: SigningState) -> None:
        """Check received signatures with ``state`` on every link (before any peer arrives)."""
        for link in self._links:
            link.signing = state  # type: ignore[attr-defined]

    def __iter__(self) -> Iterator[Link]:
        return iter(self._links)

    def __len__(self) -> int:
        return len(self._links)

    def poll_all(self, budget: int = READ_BUDGET) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Up to ``budget`` messages from all links, in turns as :meth:`TcpServer.poll`
        shares among its clients: a flood on one link leaves the others their share."""
        out = take_in_turns(self._links, budget, self._turn, lambda link, n: link.poll(n))
        self._turn += 1
        return out

    def pending(self) -> int:
        """Messages read from the sockets that a poll has not returned yet."""
        return sum(link.pending() for link in self._links)

    def quiet(self) -> bool:
        """Whether a poll would do nothing unless a socket has input: every link says so
        (``quiet()``: no backlog, no TCP output to flush, no client gone); a link without
        ``quiet`` is never quiet (it is polled every control period)."""
        for quiet in self._quiet:  # noqa: SIM110 (each pass: a plain loop, no generator)
            if quiet is None or not quiet():
                return False
        return True

    def sockets(self) -> list[socket.socket]:
        """Every socket of every link."""
        return [s for link in self._links for s in link.sockets()]

    def wait(self, timeout_s: float) -> bool:
        """Block until any link has input or ``timeout_s`` passes; True if input came
        (at once when messages already read wait for a poll)."""
        if self.pending():
            return True
        self._watcher.sync(None, self.sockets())
        return bool(self._watcher.wait(timeout_s))

    def refused_clients(self) -> int:
        """TCP clients refused so far because a server was full."""
        return sum(getattr(link, "refused_clients", 0) for link in self._links)

    def broadcast(self, data: bytes) -> None:
        """Send ``data`` to every peer of every link."""
        for link in self._links:
            link.send(data)

    def send_to(self, peer_id: PeerId, data: bytes) -> bool:
        """Send to one peer, wherever it is; False if unknown."""
        return any(link.send_to(peer_id, data) for link in self._links)

    def dropped(self) -> tuple[int, int]:
        """What the vehicle side lost: (UDP datagrams, TCP bytes) it could not send."""
        udp = sum(getattr(link, "dropped_datagrams", 0) for link in self._links)
        tcp = sum(getattr(link, "dropped_bytes", 0) for link in self._links)
        return udp, tcp

    def describe(self) -> list[str]:
        """One start-up line per link."""
        return [link.describe() for link in self._links]

    def close(self) -> None:
        """Close every link."""
        for link in self._links:
            link.close()
        self._watcher.close()

    def __enter__(self) -> LinkSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
