"""Non-blocking MAVLink links owned by one single-threaded loop.

URLs are spelled as pymavlink spells them:

- ``udpout:HOST:PORT`` — send to a GCS listening there (QGC, MAVProxy, amgcs on
  14550) and read its replies on the same socket;
- ``udpin:HOST:PORT`` — listen there and reply to every peer that sent to it;
- ``tcpin:HOST:PORT`` — TCP server, many clients, each with its own parser.

Every link has ``poll() -> list[(peer_id, msg)]`` (never blocks) and
``send(data)`` to all its peers.  Sockets bind to loopback unless a non-loopback
host is given explicitly.
"""

from __future__ import annotations

import errno
import ipaddress
import os
import select
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

from amsim.mavlink.dialect import Codec, MAVLinkMessage
from amsim.mavlink.signing import SigningState

__all__ = [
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

PeerId = str
"""Identity of one peer on one link, e.g. ``tcpin:127.0.0.1:5760@127.0.0.1:40122``."""

SCHEMES = ("udpout", "udpin", "tcpin")
_MAX_DATAGRAM = 65535
_MAX_READS_PER_POLL = 512
_MAX_UDP_PEERS = 32


class LinkError(Exception):
    """A link cannot be opened; the message is one line for the user."""


def _reason(exc: OSError) -> str:
    if isinstance(exc, socket.gaierror):
        return "cannot resolve host"
    if exc.errno == errno.EADDRINUSE:
        return "address already in use"
    if exc.errno == errno.EADDRNOTAVAIL:
        return "address not available on this machine"
    if exc.errno == errno.EACCES:
        return "permission denied"
    if exc.errno is not None:
        return os.strerror(exc.errno).lower()
    return str(exc)


def _resolve(host: str, port: int) -> tuple[str, int]:
    infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    return infos[0][4][0], port


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class LinkUrl:
    """A parsed link URL.

    Attributes
    ----------
    scheme : str
        ``udpout``, ``udpin`` or ``tcpin``.
    host : str
        Host name or address.
    port : int
        Port (0 lets the OS choose, for listening links).
    """

    scheme: str
    host: str
    port: int

    @classmethod
    def parse(cls, url: str) -> LinkUrl:
        """Parse ``SCHEME:HOST:PORT``.

        Raises
        ------
        LinkError
            For anything else.
        """
        expected = "expected udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT"
        parts = url.strip().split(":")
        if len(parts) != 3 or parts[0] not in SCHEMES or not parts[1]:
            raise LinkError(f"invalid link URL {url!r}: {expected}")
        try:
            port = int(parts[2])
        except ValueError:
            raise LinkError(f"invalid link URL {url!r}: port must be a number") from None
        if not 0 <= port <= 65535:
            raise LinkError(f"invalid link URL {url!r}: port out of range")
        return cls(parts[0], parts[1], port)

    def __str__(self) -> str:
        return f"{self.scheme}:{self.host}:{self.port}"


class Link(Protocol):
    """What the loop needs from a link."""

    url: LinkUrl

    def poll(self) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Read everything available without blocking."""
        ...

    def send(self, data: bytes) -> None:
        """Send ``data`` to every peer."""
        ...

    def send_to(self, peer_id: PeerId, data: bytes) -> bool:
        """Send ``data`` to one peer; False if it is not on this link."""
        ...

    def peers(self) -> list[PeerId]:
        """Known peers."""
        ...

    def describe(self) -> str:
        """One line for the start-up banner."""
        ...

    def sockets(self) -> list[socket.socket]:
        """Sockets to watch for input (for :meth:`LinkSet.wait`)."""
        ...

    def close(self) -> None:
        """Release the sockets."""
        ...


class _UdpBase:
    """Shared datagram reading for both UDP links."""

    signing: SigningState | None = None  # checks received signatures (LinkSet.use_signing)

    def __init__(self, url: LinkUrl) -> None:
        self.url = url
        self._sock: socket.socket | None = None
        self._codecs: dict[tuple[str, int], Codec] = {}
        self.bytes_out = 0
        self.bytes_in = 0
        self.dropped_datagrams = 0  # the socket buffer was full: lost on our side

    def _peer_id(self, addr: tuple[str, int]) -> PeerId:
        return f"{self.url}@{addr[0]}:{addr[1]}"

    @property
    def address(self) -> tuple[str, int]:
        """Local (host, port) of the socket."""
        if self._sock is None:
            raise LinkError(f"{self.url} is closed")
        host, port = self._sock.getsockname()[:2]
        return host, port

    def poll(self) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Read all pending datagrams; one parser per source address."""
        out: list[tuple[PeerId, MAVLinkMessage]] = []
        if self._sock is None:
            return out
        for _ in range(_MAX_READS_PER_POLL):
            try:
                data, addr = self._sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # ICMP port unreachable from an earlier send
            except OSError:
                break
            addr = (addr[0], addr[1])
            self.bytes_in += len(data)
            codec = self._codec_for(addr)
            peer = self._peer_id(addr)
            out.extend((peer, m) for m in codec.parse(data, datagram=True))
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
            self._dest = _resolve(host, port)
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setblocking(False)
            sock.bind(("127.0.0.1" if _is_loopback(self._dest[0]) else "0.0.0.0", 0))
        except OSError as exc:
            raise LinkError(f"cannot send to {self.url}: {_reason(exc)}") from None
        self._sock = sock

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
        return f"{self.url} (sending telemetry to {self._dest[0]}:{self._dest[1]})"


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
            sock.setblocking(False)
            sock.bind(_resolve(host, port))
        except OSError as exc:
            sock.close()
            raise LinkError(f"cannot listen on {self.url}: {_reason(exc)}") from None
        self._sock = sock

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
        return f"udpin:{host}:{port} (listening for UDP)"


@dataclass
class _TcpClient:
    """One accepted TCP client: its socket, parser and unsent bytes."""

    sock: socket.socket
    addr: tuple[str, int]
    codec: Codec
    outbuf: bytearray


class TcpServer:
    """TCP server with many clients; closed clients are dropped.

    Parameters
    ----------
    host, port : str, int
        Address to listen on (port 0: any free port).
    max_buffer_bytes : int
        Unsent bytes kept per client; frames beyond are dropped whole (a slow
        client loses telemetry rather than stalling the loop).

    Raises
    ------
    LinkError
        If the address cannot be bound (e.g. already in use).
    """

    signing: SigningState | None = None  # checks received signatures (LinkSet.use_signing)

    def __init__(self, host: str, port: int, max_buffer_bytes: int = 1 << 20) -> None:
        self.url = LinkUrl("tcpin", host, port)
        self.max_buffer_bytes = max_buffer_bytes
        self._clients: dict[PeerId, _TcpClient] = {}
        self.dropped_bytes = 0
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.setblocking(False)
            sock.bind(_resolve(host, port))
            sock.listen(8)
        except OSError as exc:
            sock.close()
            raise LinkError(f"cannot listen on {self.url}: {_reason(exc)}") from None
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
        """The listening socket and every client's."""
        listening = [] if self._sock is None else [self._sock]
        return listening + [c.sock for c in self._clients.values()]

    def poll(self) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Accept new clients, read from all, flush pending output."""
        self._accept()
        out: list[tuple[PeerId, MAVLinkMessage]] = []
        for peer, client in list(self._clients.items()):
            for _ in range(_MAX_READS_PER_POLL):
                try:
                    data = client.sock.recv(_MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    self._drop(peer)
                    break
                if not data:
                    self._drop(peer)
                    break
                out.extend((peer, m) for m in client.codec.parse(data))
            if peer in self._clients:
                self._flush(peer)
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
        return f"tcpin:{host}:{port} (TCP server)"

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
        while True:
            try:
                conn, addr = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            addr = (addr[0], addr[1])
            self._clients[self._peer_id(addr)] = _TcpClient(conn, addr, Codec(signing=self.signing),
                                                            bytearray())

    def _flush(self, peer: PeerId) -> None:
        client = self._clients[peer]
        while client.outbuf:
            try:
                sent = client.sock.send(client.outbuf)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self._drop(peer)
                return
            del client.outbuf[:sent]

    def _drop(self, peer: PeerId) -> None:
        client = self._clients.pop(peer, None)
        if client is not None:
            client.sock.close()


def is_trusted_peer(peer_id: PeerId) -> bool:
    """Whether a peer may send SETUP_SIGNING: a TCP client connected from loopback.

    The SITL's stand-in for the USB port over which ArduPilot and the MAVLink spec
    share a signing key; never UDP, whose source address anyone can forge.
    """
    url, _, addr = peer_id.partition("@")
    return url.startswith("tcpin:") and _is_loopback(addr.rpartition(":")[0])


def open_link(url: str) -> Link:
    """Open the link named by a pymavlink-style URL.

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
    return TcpServer(parsed.host, parsed.port)


class LinkSet:
    """All links of the vehicle: poll them together, broadcast to all.

    Parameters
    ----------
    links : iterable of Link, optional
        Initial links.
    """

    def __init__(self, links: list[Link] | None = None) -> None:
        self._links: list[Link] = list(links or [])

    @classmethod
    def from_urls(cls, urls: list[str]) -> LinkSet:
        """Open every URL; on failure close those already open and re-raise."""
        opened: list[Link] = []
        try:
            for url in urls:
                opened.append(open_link(url))
        except LinkError:
            for link in opened:
                link.close()
            raise
        return cls(opened)

    def add(self, link: Link) -> None:
        """Add a link."""
        self._links.append(link)

    def use_signing(self, state: SigningState) -> None:
        """Check received signatures with ``state`` on every link (before any peer arrives)."""
        for link in self._links:
            link.signing = state  # type: ignore[attr-defined]

    def __iter__(self) -> Iterator[Link]:
        return iter(self._links)

    def __len__(self) -> int:
        return len(self._links)

    def poll_all(self) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Messages from every link, link by link."""
        out: list[tuple[PeerId, MAVLinkMessage]] = []
        for link in self._links:
            out.extend(link.poll())
        return out

    def wait(self, timeout_s: float) -> bool:
        """Block until any link has input or ``timeout_s`` passes; True if input came."""
        socks = [s for link in self._links for s in link.sockets()]
        if not socks:
            time.sleep(max(timeout_s, 0.0))
            return False
        ready, _, _ = select.select(socks, [], [], max(timeout_s, 0.0))
        return bool(ready)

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

    def __enter__(self) -> LinkSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
