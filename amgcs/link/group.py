"""Several links followed at once (``amgcs watch``/``status`` with ``--connect`` repeated).

A swarm started by ``amsim run --count N`` has a port per vehicle and, past 255 vehicles,
several MAVLink networks in which the same sysid is another vehicle (docs/swarms.md). So a
:class:`LinkGroup` keeps a :class:`~amgcs.link.connection.Link` per URL, each with a
:class:`~amgcs.telemetry.Fleet` of its own: a vehicle is (link, sysid). The links are opened
without waiting for each one's heartbeat in turn; :meth:`LinkGroup.pump` reads every link
and waits on all their sockets together (``selectors``: no limit on their number).
"""

from __future__ import annotations

import contextlib
import selectors
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from amgcs.link.connection import Link
from amgcs.link.errors import LinkLost, NoHeartbeat
from amgcs.telemetry import VehicleState

__all__ = ["LinkGroup", "expand_urls"]


#: ``amsim run --count``'s vehicles are this many ports apart (``amsim.swarm.PORT_STEP``, the
#: vehicle's rule; amgcs imports only the shared vocabulary of amsim: tests/test_vocabulary.py)
PORT_STEP = 10


def expand_urls(urls: Sequence[str], count: int, step: int = PORT_STEP) -> list[str]:
    """Each URL and its ``count - 1`` successors ``step`` ports up (the ports of ``amsim run
    --count``'s vehicles); serial devices as given."""
    out: list[str] = []
    for url in urls:
        head, sep, port = url.rpartition(":")
        if count <= 1 or not sep or not port.isdigit():
            out.append(url)
            continue
        out += [f"{head}:{int(port) + step * i}" for i in range(count)]
    return out


class LinkGroup:
    """Links to several URLs, each folding what it hears into its own fleet.

    Parameters
    ----------
    links : sequence of Link
        Not yet opened; :meth:`open` opens them.
    clock : callable
        Monotonic wall clock (seconds), shared with the links.
    """

    def __init__(self, links: Sequence[Link], clock: Callable[[], float] = time.monotonic) -> None:
        self.links = list(links)
        self._clock = clock
        self._selector: selectors.BaseSelector | None = None
        self.lost: dict[str, str] = {}  # URL -> why, for the links lost while pumping

    def now(self) -> float:
        return self._clock()

    def open(self, timeout_s: float) -> LinkGroup:
        """Open every link, then wait up to ``timeout_s`` until each has heard its vehicle.

        Raises
        ------
        NoHeartbeat
            When not one link heard a vehicle (a link that did not yet is watched on).
        ConnectionFailed
            When a link cannot be opened (the ones opened are closed).
        """
        try:
            for link in self.links:
                link.open(wait=False)
        except Exception:
            self.close()
            raise
        self._selector = selectors.DefaultSelector()
        for k, link in enumerate(self.links):
            fd = getattr(link.conn, "fd", None)
            if fd is not None:
                self._selector.register(fd, selectors.EVENT_READ, k)
        deadline = self.now() + timeout_s
        while self.now() < deadline and not all(link.target_system is not None for link in self.links):
            self.pump(min(0.2, max(0.0, deadline - self.now())))
        if not any(link.target_system is not None for link in self.links):
            self.close()
            raise NoHeartbeat(f"no heartbeat on any of {len(self.links)} links within {timeout_s:g} s "
                              f"({', '.join(link.url for link in self.links[:3])}"
                              f"{', ...' if len(self.links) > 3 else ''})")
        return self

    def close(self) -> None:
        if self._selector is not None:
            self._selector.close()
            self._selector = None
        for link in self.links:
            link.close()

    def pump(self, timeout_s: float) -> None:
        """Read every link for up to ``timeout_s`` seconds (each link's GCS heartbeat on time)."""
        deadline = self.now() + max(0.0, timeout_s)
        while True:
            for link in self.links:
                if link.conn is not None:
                    self._pump_one(link)
            if all(link.conn is None for link in self.links):
                raise LinkLost("every link lost: " + "; ".join(self.lost.values()))
            remaining = deadline - self.now()
            if remaining <= 0:
                return
            if self._selector is None or not self._selector.get_map():
                time.sleep(min(remaining, 0.05))
            else:
                self._selector.select(min(remaining, 0.2))

    def _pump_one(self, link: Link) -> None:
        """Read what ``link`` has; a link that is lost (its TCP peer gone) is closed and
        remembered in :attr:`lost`, the others go on."""
        try:
            link.pump(0.0)
        except LinkLost as exc:
            fd = getattr(link.conn, "fd", None)
            if self._selector is not None and fd is not None:
                with contextlib.suppress(KeyError, ValueError):
                    self._selector.unregister(fd)
            link.close()
            self.lost[link.url] = str(exc)

    def vehicles(self) -> Iterator[tuple[int, Link, VehicleState]]:
        """Every vehicle heard: (link index, link, its state), links in order, sysids sorted."""
        for k, link in enumerate(self.links):
            for sysid in sorted(link.fleet.sysids):
                state = link.fleet.get(sysid)
                if state is not None:
                    yield k, link, state

    def silent(self) -> list[Link]:
        """The links whose vehicle has not been heard yet."""
        return [link for link in self.links if link.target_system is None]

    def check_alive(self, silence_s: float) -> None:
        """LinkLost when every link's vehicle has been silent ``silence_s`` seconds."""
        lasts = [link.last_vehicle_message_s for link in self.links
                 if link.last_vehicle_message_s is not None]
        if lasts and self.now() - max(lasts) > silence_s:
            raise LinkLost(f"every vehicle silent for {self.now() - max(lasts):.0f} s: links lost")

    def add_listener(self, listener: Callable[[int, Link, Any], None]) -> None:
        """``listener(k, link, msg)`` with every message of every link."""
        for k, link in enumerate(self.links):
            link.listeners.append(lambda msg, k=k, link=link: listener(k, link, msg))
