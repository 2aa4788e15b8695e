"""What every MAVLink link shares: URLs, errors, peer ids, the read budget.

:mod:`amsim.mavlink.links` (UDP links, :class:`~amsim.mavlink.links.LinkSet`) and
:mod:`amsim.mavlink.tcp_server` build on it; import from :mod:`amsim.mavlink.links`.
"""

from __future__ import annotations

import errno
import ipaddress
import os
import socket
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

from amsim.mavlink.dialect import MAVLinkMessage

__all__ = ["MAX_DATAGRAM", "READ_BUDGET", "SCHEMES", "Link", "LinkError", "LinkUrl", "PeerId",
           "is_loopback", "os_error_reason", "resolve", "take_in_turns"]

PeerId = str
"""Identity of one peer on one link, e.g. ``tcpin:127.0.0.1:5760@127.0.0.1:40122``."""

SCHEMES = ("udpout", "udpin", "tcpin")
READ_BUDGET = 256
"""Default most messages one ``poll`` returns."""
MAX_DATAGRAM = 65535

S = TypeVar("S")
T = TypeVar("T")


def take_in_turns(sources: Sequence[S], budget: int, turn: int,
                  take: Callable[[S, int], list[T]]) -> list[T]:
    """Up to ``budget`` items from ``sources``, fairly: in rounds, starting with source
    ``turn`` (mod their number), each gets an equal share of what is left; one that gives
    less than its share has no more, and leaves the rest to the others.

    ``take(source, n)`` returns at most ``n`` items.
    """
    order = list(sources)
    if order:
        k = turn % len(order)
        order = order[k:] + order[:k]
    out: list[T] = []
    while order and len(out) < budget:
        share = max(1, (budget - len(out)) // len(order))
        more = []
        for source in order:
            got = take(source, min(share, budget - len(out)))
            out.extend(got)
            if len(got) == share:
                more.append(source)  # it may have more
            if len(out) >= budget:
                break
        order = more
    return out


class LinkError(Exception):
    """A link cannot be opened; the message is one line for the user."""


def os_error_reason(exc: OSError) -> str:
    """A few words for the user on why a socket could not be opened."""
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


def resolve(host: str, port: int) -> tuple[str, int]:
    """(IPv4 address, port) of ``host``; raises ``socket.gaierror``."""
    infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    return infos[0][4][0], port


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (a name is not)."""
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

    def poll(self, budget: int = READ_BUDGET) -> list[tuple[PeerId, MAVLinkMessage]]:
        """Up to ``budget`` messages, without blocking (the rest wait for the next call)."""
        ...

    def pending(self) -> int:
        """Messages already read from the sockets and not yet returned by :meth:`poll`."""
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
