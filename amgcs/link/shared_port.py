"""Two ground stations listening on one UDP port: tell the user, who otherwise sees a link
that is lost for no reason.

``amgcs``'s default link, ``udpin:127.0.0.1:14550``, binds the port with ``SO_REUSEADDR``
(pymavlink does), so a second ``amgcs`` (or QGC, MAVProxy) may bind it too. The kernel then
gives each datagram from the vehicle to one of them only (on Linux, all of them to the one
that bound last): each loses telemetry and answers, and the first one's link goes silent.
Use TCP (``tcp:127.0.0.1:5760``, one connection per ground station) or a router
(``mavproxy.py --out udp:127.0.0.1:14551 ...``) that gives each its own port.

:func:`held_by_another` (before we bind) and :func:`listeners` (while we hold the port)
find out; :func:`hint` words it.
"""

from __future__ import annotations

import errno
import socket
from pathlib import Path

__all__ = ["ADVICE", "held_by_another", "hint", "listen_address", "listeners"]

ADVICE = ("use tcp:127.0.0.1:5760 (one connection each) or a router "
          "(mavproxy.py --out) that gives each ground station its own port")
_PROC_TABLES = ("/proc/net/udp", "/proc/net/udp6")


def listen_address(url: str) -> tuple[str, int] | None:
    """(host, port) a ``udpin:`` (or ``udp:``, the same) URL listens on; None for others."""
    scheme, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if scheme not in ("udpin", "udp") or not port.isdigit():
        return None
    return host, int(port)


def held_by_another(host: str, port: int) -> bool:
    """Whether some socket already holds UDP ``host:port`` (checked by binding it without
    ``SO_REUSEADDR``, before we bind it ourselves)."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind((host, port))
    except OSError as exc:
        return exc.errno == errno.EADDRINUSE
    finally:
        probe.close()
    return False


def listeners(port: int, tables: tuple[str, ...] = _PROC_TABLES) -> int | None:
    """UDP sockets bound to ``port`` on this machine (any address), from Linux's
    ``/proc/net/udp``; None where that cannot be read."""
    count, read = 0, False
    for table in tables:
        try:
            lines = Path(table).read_text(encoding="ascii").splitlines()[1:]
        except OSError:
            continue
        read = True
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and fields[1].rpartition(":")[2] == f"{port:04X}":
                count += 1
    return count if read else None


def hint(url: str, ours: bool = True, maybe: bool = False) -> str:
    """Words to add to "no heartbeat" or "link lost" on ``url`` ('' when not a UDP listen).

    Parameters
    ----------
    url : str
        Our link.
    ours : bool
        Whether we hold the port now (then one listener is us).
    maybe : bool
        Where the listeners cannot be counted, say that it may be the cause.
    """
    address = listen_address(url)
    if address is None:
        return ""
    port = address[1]
    count = listeners(port)
    if count is None:
        return (f" (if another program listens on UDP port {port} too, the two take each "
                f"other's datagrams: {ADVICE})") if maybe else ""
    if count > (1 if ours else 0):
        return (f" (another program listens on UDP port {port} too, a second amgcs or a ground "
                f"station, and takes the vehicle's datagrams: {ADVICE})")
    return ""
