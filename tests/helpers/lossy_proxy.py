"""A UDP proxy on loopback that loses, repeats, delays and reorders datagrams.

Used by ``tests/test_lossy_links.py`` to put a bad radio link between a ground station
and ``amsim run``::

    GCS(s) --udp--> [gcs_port]  LossyProxy  [vehicle_port] <--udp-- amsim run
                                                            (--out udpout:127.0.0.1:vehicle_port)

The vehicle's ``udpout`` link sends to :attr:`LossyProxy.vehicle_port` and reads replies on
the same socket; the proxy answers it from there.  Every ground station sends to
:attr:`LossyProxy.gcs_port` (e.g. pymavlink ``udpout:127.0.0.1:<gcs_port>``); what the
vehicle sends goes to every GCS address heard so far, each copy impaired on its own.

Each direction has its own :class:`Impairment` and its own ``random.Random`` derived from
``seed``, so a run's decisions are reproducible for the same sequence of datagrams (the
order datagrams arrive in still depends on the machine's timing).  Per datagram, in order:

- ``drop``: lost;
- ``duplicate``: sent twice (each copy then goes through delay and reorder);
- ``delay``: held back for a time drawn from ``delay_s``;
- ``reorder``: held until the next datagram of that direction has gone out (or at most
  ``reorder_hold_s``), so the two swap places.

The proxy never retries on anyone's behalf: a duplicate is only ever made of a datagram
that was not dropped, so no copy stands in for a lost one.

Example
-------
>>> proxy = LossyProxy(Impairment(drop=0.2), Impairment(drop=0.2), seed=7)
>>> with proxy:  # doctest: +SKIP
...     start_vehicle(f"udpout:127.0.0.1:{proxy.vehicle_port}")
...     gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{proxy.gcs_port}")
>>> proxy.stats["to_gcs"].dropped  # doctest: +SKIP
"""

from __future__ import annotations

import heapq
import random
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["DirectionStats", "Impairment", "LossyProxy"]

TO_GCS = "to_gcs"
TO_VEHICLE = "to_vehicle"


@dataclass(frozen=True)
class Impairment:
    """What happens to the datagrams of one direction (probabilities in 0..1).

    Attributes
    ----------
    drop : float
        Probability a datagram is lost.
    duplicate : float
        Probability a datagram is sent twice.
    delay : float
        Probability a datagram (copy) is held back.
    delay_s : tuple of float
        Range of the hold-back time in wall seconds (uniform).
    reorder : float
        Probability a datagram (copy) waits for the next one of its direction.
    reorder_hold_s : float
        Longest wait for that next datagram.
    """

    drop: float = 0.0
    duplicate: float = 0.0
    delay: float = 0.0
    delay_s: tuple[float, float] = (0.001, 0.02)
    reorder: float = 0.0
    reorder_hold_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("drop", "duplicate", "delay", "reorder"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} = {p} is not a probability")


@dataclass
class DirectionStats:
    """Counters of one direction (datagrams)."""

    received: int = 0
    sent: int = 0
    dropped: int = 0
    duplicated: int = 0
    delayed: int = 0
    reordered: int = 0


@dataclass(order=True)
class _Pending:
    due_s: float
    order: int
    direction: str = field(compare=False)
    data: bytes = field(compare=False)
    dest: tuple[str, int] = field(compare=False)


class LossyProxy:
    """A seeded, impairing UDP relay between ground stations and one vehicle.

    Parameters
    ----------
    to_gcs : Impairment
        What happens to the vehicle's datagrams on their way to the ground stations.
    to_vehicle : Impairment
        What happens to the ground stations' datagrams on their way to the vehicle.
    seed : int
        Seeds the two directions' random generators.
    host : str
        Loopback address to bind both sockets on.
    vehicle_port : int
        Port the vehicle sends to (0: any free port; a fleet's vehicle i sends to
        ``base + 10 i``).
    tap : callable, optional
        ``tap(direction, data, delivered)`` for every datagram: once as it arrives
        (``delivered`` False) and once per copy sent on (True). Runs in the proxy's thread.

    Attributes
    ----------
    stats : dict of str -> DirectionStats
        ``"to_gcs"`` and ``"to_vehicle"`` counters.
    vehicle_addr : tuple or None
        The vehicle's address, once it has sent something.
    gcs_addrs : list of tuple
        Every ground station heard, in order.
    """

    def __init__(self, to_gcs: Impairment | None = None, to_vehicle: Impairment | None = None,
                 seed: int = 0, host: str = "127.0.0.1", vehicle_port: int = 0,
                 tap: Callable[[str, bytes, bool], None] | None = None) -> None:
        self.impairment = {TO_GCS: to_gcs or Impairment(), TO_VEHICLE: to_vehicle or Impairment()}
        self._rng = {TO_GCS: random.Random(seed * 2 + 1), TO_VEHICLE: random.Random(seed * 2 + 2)}
        self.stats = {TO_GCS: DirectionStats(), TO_VEHICLE: DirectionStats()}
        self._tap = tap
        self._vehicle_sock = self._bind(host, vehicle_port)
        try:
            self._gcs_sock = self._bind(host)
        except OSError:
            self._vehicle_sock.close()
            raise
        self.vehicle_addr: tuple[str, int] | None = None
        self.gcs_addrs: list[tuple[str, int]] = []
        self._pending: list[_Pending] = []
        self._held: dict[str, list[_Pending]] = {TO_GCS: [], TO_VEHICLE: []}
        self._order = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @staticmethod
    def _bind(host: str, port: int = 0) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
            sock.bind((host, port))
        except OSError:
            sock.close()
            raise
        sock.setblocking(False)
        return sock

    # ------------------------------------------------------------------ public
    @property
    def vehicle_port(self) -> int:
        """Port the vehicle sends to (its ``udpout`` destination)."""
        return self._vehicle_sock.getsockname()[1]

    @property
    def gcs_port(self) -> int:
        """Port the ground stations send to."""
        return self._gcs_sock.getsockname()[1]

    def reseed(self, seed: int) -> None:
        """Restart both directions' random generators from ``seed`` (one trial each)."""
        with self._lock:
            self._rng = {TO_GCS: random.Random(seed * 2 + 1), TO_VEHICLE: random.Random(seed * 2 + 2)}

    def set_impairment(self, direction: str, impairment: Impairment) -> None:
        """Change one direction's impairment while running (``"to_gcs"``/``"to_vehicle"``)."""
        with self._lock:
            self.impairment[direction] = impairment

    def start(self) -> LossyProxy:
        """Start relaying in a background thread."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="lossy-proxy", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close both sockets (pending datagrams are discarded)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._vehicle_sock.close()
        self._gcs_sock.close()

    def __enter__(self) -> LossyProxy:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def wait_for_vehicle(self, timeout_s: float = 60.0) -> bool:
        """Block until the vehicle has sent its first datagram."""
        deadline = time.monotonic() + timeout_s
        while self.vehicle_addr is None and time.monotonic() < deadline:
            time.sleep(0.02)
        return self.vehicle_addr is not None

    # ---------------------------------------------------------------- the loop
    def _run(self) -> None:
        socks = [self._vehicle_sock, self._gcs_sock]
        while not self._stop.is_set():
            now = time.monotonic()
            self._release(now)
            timeout = 0.05
            if self._pending:
                timeout = min(timeout, max(self._pending[0].due_s - now, 0.0))
            try:
                ready, _, _ = select.select(socks, [], [], timeout)
            except (OSError, ValueError):
                return  # sockets closed
            for sock in ready:
                self._read(sock)

    def _read(self, sock: socket.socket) -> None:
        for _ in range(256):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # e.g. ICMP port unreachable from an earlier send
            addr = (addr[0], addr[1])
            if sock is self._vehicle_sock:
                self.vehicle_addr = addr
                for gcs in list(self.gcs_addrs):
                    self._impair(TO_GCS, data, gcs)
            else:
                if addr not in self.gcs_addrs:
                    self.gcs_addrs.append(addr)
                if self.vehicle_addr is not None:
                    self._impair(TO_VEHICLE, data, self.vehicle_addr)

    def _impair(self, direction: str, data: bytes, dest: tuple[str, int]) -> None:
        with self._lock:
            imp, rng = self.impairment[direction], self._rng[direction]
        st = self.stats[direction]
        st.received += 1
        if self._tap is not None:
            self._tap(direction, data, False)
        if rng.random() < imp.drop:
            st.dropped += 1
            return
        copies = 1
        if rng.random() < imp.duplicate:
            st.duplicated += 1
            copies = 2
        now = time.monotonic()
        for _ in range(copies):
            due = now
            if rng.random() < imp.delay:
                st.delayed += 1
                due += rng.uniform(*imp.delay_s)
            self._order += 1
            pending = _Pending(due, self._order, direction, data, dest)
            if rng.random() < imp.reorder:
                st.reordered += 1
                pending.due_s = due + imp.reorder_hold_s  # at the latest
                self._held[direction].append(pending)
                heapq.heappush(self._pending, pending)
                continue
            if due > now:
                heapq.heappush(self._pending, pending)
            else:
                self._send(pending)

    def _release(self, now: float) -> None:
        while self._pending and self._pending[0].due_s <= now:
            self._send(heapq.heappop(self._pending))

    def _send(self, p: _Pending) -> None:
        held = self._held[p.direction]
        if p in held:
            held.remove(p)  # its longest hold ran out
        elif held:
            # a datagram goes out: the ones held for reordering follow it
            self._sendto(p)
            for h in list(held):
                held.remove(h)
                self._pending.remove(h)
                self._sendto(h)
            heapq.heapify(self._pending)
            return
        self._sendto(p)

    def _sendto(self, p: _Pending) -> None:
        sock = self._gcs_sock if p.direction == TO_GCS else self._vehicle_sock
        try:
            sock.sendto(p.data, p.dest)
        except OSError:
            return
        self.stats[p.direction].sent += 1
        if self._tap is not None:
            self._tap(p.direction, p.data, True)
