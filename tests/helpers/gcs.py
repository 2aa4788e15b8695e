"""The one test ground station: pymavlink encodes and parses, on one socket.

Two ways to reach the vehicle:

- :meth:`Gcs.tcp`: straight to its TCP server, no re-sends and no reconnects, so when the
  vehicle dies the socket ends (:class:`VehicleGoneError`) and the test knows exactly which
  answers it had received before; an answer not in within ``timeout_s`` fails the test.
- :meth:`Gcs.udp`: a UDP socket (to a :class:`~tests.helpers.lossy_proxy.LossyProxy`),
  re-sending as the MAVLink microservices say: MISSION_COUNT until the first request
  arrives, the last item sent when no new request comes (the vehicle answers a repeated item
  with the request it is waiting for, or repeats its final MISSION_ACK), MISSION_REQUEST_LIST
  and MISSION_REQUEST_INT after a timeout, COMMAND_LONG with ``confirmation`` incremented;
  giving up after ``give_up_s``.

:meth:`Gcs.recv` waits for a kind of message and leaves the others in the inbox;
:meth:`Gcs.wait` drops what it reads until its match (late duplicates of an earlier
transfer must not answer a later one).
"""

from __future__ import annotations

import contextlib
import dataclasses
import select
import socket
import time
from collections import deque
from collections.abc import Callable

from amsim.mavlink.dialect import decode_param_value, mavlink
from amsim.mavlink.mission_items import MissionItem

M = mavlink
MISSION_REPLIES = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
# what a TCP ground station keeps for recv (telemetry is read and dropped)
ANSWERS = frozenset({"PARAM_VALUE", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK",
                     "MISSION_COUNT", "MISSION_ITEM_INT", "STATUSTEXT", "COMMAND_ACK"})


class VehicleGoneError(Exception):
    """The vehicle's TCP connection ended (it was killed or stopped)."""


class Gcs:
    """A ground station on one socket: send a message, wait for an answer.

    Use :meth:`tcp` or :meth:`udp`. ``resend_s`` None: every request is sent once and its
    answer awaited ``timeout_s``; else re-sent every ``resend_s`` until ``give_up_s``.
    """

    def __init__(self, sock: socket.socket, *, sysid: int, compid: int = 190,
                 resend_s: float | None = None, timeout_s: float = 30.0, give_up_s: float = 120.0,
                 keep: frozenset[str] | None = None, vehicle: int | None = None) -> None:
        self.sock, self.sysid, self.compid = sock, sysid, compid
        self.stream = sock.type == socket.SOCK_STREAM
        self.resend_s, self.timeout_s, self.give_up_s = resend_s, timeout_s, give_up_s
        self.keep = keep  # None: every message
        self.vehicle = vehicle  # answers only from this system (None: any)
        self.mav = M.MAVLink(self, srcSystem=sysid, srcComponent=compid)  # writes via self.write
        self.mav.robust_parsing = True
        self._rx = M.MAVLink(None)
        self._rx.robust_parsing = True
        self.inbox: deque = deque(maxlen=2000 if keep is not None else None)
        self.texts: list[str] = []
        self.sent = 0

    @classmethod
    def tcp(cls, port: int, timeout_s: float = 30.0) -> Gcs:
        """To the vehicle's TCP server on loopback, as 250/190, without re-sends."""
        sock = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)
        return cls(sock, sysid=250, timeout_s=timeout_s, keep=ANSWERS)

    @classmethod
    def udp(cls, port: int, sysid: int = 255, compid: int = 190, resend_s: float = 0.01,
            give_up_s: float = 120.0) -> Gcs:
        """A UDP socket connected to ``port`` on loopback, re-sending every ``resend_s``."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        sock.bind(("127.0.0.1", 0))
        sock.connect(("127.0.0.1", port))
        sock.setblocking(False)
        return cls(sock, sysid=sysid, compid=compid, resend_s=resend_s, give_up_s=give_up_s,
                   vehicle=1)

    def close(self) -> None:
        self.sock.close()

    # ------------------------------------------------------------------ the wire
    def write(self, data: bytes) -> None:
        """pymavlink's file interface: the encoded frame goes out."""
        if self.stream:
            try:
                self.sock.sendall(data)
            except OSError as exc:
                raise VehicleGoneError(str(exc)) from None
        else:
            with contextlib.suppress(OSError):  # nobody there yet: a lost datagram
                self.sock.send(data)
        self.sent += 1

    def send(self, msg) -> None:
        self.mav.send(msg)  # stamps and advances the MAVLink sequence number

    def pump(self, timeout_s: float | None = None) -> None:
        """Read what arrives within ``timeout_s`` (default: a TCP GCS its ``timeout_s``,
        a UDP one nothing more than is there); STATUSTEXT also kept in ``texts``."""
        if timeout_s is None:
            timeout_s = self.timeout_s if self.stream else 0.0
        ready, _, _ = select.select([self.sock], [], [], max(timeout_s, 0.0))
        while ready:
            try:
                data = self.sock.recv(65536)
            except (ConnectionResetError, BrokenPipeError) as exc:
                if self.stream:
                    raise VehicleGoneError(str(exc)) from None
                return
            except (BlockingIOError, InterruptedError, ConnectionRefusedError, TimeoutError):
                return
            if self.stream and not data:
                raise VehicleGoneError("EOF")
            for m in self._rx.parse_buffer(data) or []:
                kind = m.get_type()
                if kind == "STATUSTEXT":
                    self.texts.append(m.text)
                if kind != "BAD_DATA" and (self.keep is None or kind in self.keep):
                    self.inbox.append(m)
            if self.stream:
                return  # one read per wait: the socket blocks

    def _from_vehicle(self, m) -> bool:
        return self.vehicle is None or m.get_srcSystem() == self.vehicle

    def recv(self, kind: str | tuple[str, ...], pred: Callable = lambda m: True):
        """The first message of ``kind`` (or one of several kinds) that ``pred`` accepts,
        within ``timeout_s``; the others stay in the inbox."""
        kinds = (kind,) if isinstance(kind, str) else kind
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            for m in list(self.inbox):
                if m.get_type() in kinds and self._from_vehicle(m) and pred(m):
                    self.inbox.remove(m)
                    return m
            self.pump(min(deadline - time.monotonic(), self.timeout_s))
        raise AssertionError(f"no {kind} in {self.timeout_s} s")

    def wait(self, pred: Callable, timeout_s: float):
        """The first message from the vehicle matching ``pred`` within ``timeout_s`` (None:
        none); what it read before is dropped."""
        deadline = time.monotonic() + timeout_s
        while True:
            while self.inbox:
                m = self.inbox.popleft()
                if self._from_vehicle(m) and pred(m):
                    return m
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.pump(left)

    def drain(self, for_s: float = 0.1) -> None:
        """Drop what is in flight (late duplicates of an earlier transfer)."""
        self.wait(lambda m: False, for_s)

    def mine(self, m) -> bool:
        """Addressed to this GCS (or to everyone)."""
        return getattr(m, "target_system", self.sysid) in (0, self.sysid) and \
            getattr(m, "target_component", self.compid) in (0, self.compid)

    def request(self, msg, pred: Callable, what: str | None = None):
        """Send ``msg``; the first answer ``pred`` accepts. Without re-sends: sent once,
        awaited ``timeout_s``; with: re-sent every ``resend_s`` until ``give_up_s``."""
        if self.resend_s is None:
            self.send(msg)
            m = self.wait(pred, self.timeout_s)
            if m is None:
                raise AssertionError(f"no answer to {what or msg.get_type()} in {self.timeout_s} s")
            return m
        deadline = time.monotonic() + self.give_up_s
        while time.monotonic() < deadline:
            self.send(msg)
            m = self.wait(pred, self.resend_s)
            if m is not None:
                return m
        raise AssertionError(f"no answer to {what or msg.get_type()}")

    # ---------------------------------------------------------------- parameters
    def param_set(self, name: str, value: float) -> float:
        msg = M.MAVLink_param_set_message(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)
        return self.request(msg, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name
                            ).param_value

    def param_get(self, name: str) -> float:
        msg = M.MAVLink_param_request_read_message(1, 1, name.encode(), -1)
        return self.request(msg, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name
                            ).param_value

    def param_list(self) -> dict[str, float]:
        """PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for what was lost."""
        seen: dict[int, tuple[str, float]] = {}
        count = None
        self.send(M.MAVLink_param_request_list_message(1, 1))
        deadline = time.monotonic() + self.give_up_s
        while time.monotonic() < deadline:
            m = self.wait(lambda m: m.get_type() == "PARAM_VALUE", 0.2)
            if m is not None:
                count = m.param_count
                seen[m.param_index] = (m.param_id, decode_param_value(m.param_value, m.param_type))
                continue
            if count is None:
                self.send(M.MAVLink_param_request_list_message(1, 1))
                continue
            missing = [i for i in range(count) if i not in seen]
            if not missing:
                return dict(seen.values())
            for i in missing[:10]:  # the stream is over: read the holes, a few at a time
                self.send(M.MAVLink_param_request_read_message(1, 1, b"", i))
        raise AssertionError("parameter list never complete")

    # ------------------------------------------------------------------ missions
    def upload(self, items: list[MissionItem], mission_type: int = 0,
               stop_after: int | None = None) -> int | None:
        """Upload; the final MISSION_ACK type (None when ``stop_after`` items went silent)."""
        n = len(items)
        last = M.MAVLink_mission_count_message(1, 1, n, mission_type)
        self.send(last)
        answered = 0
        timer = self.timeout_s if self.resend_s is None else self.resend_s
        deadline = time.monotonic() + self.give_up_s
        while time.monotonic() < deadline:
            m = self.wait(lambda m: m.get_type() in MISSION_REPLIES and self.mine(m)
                          and m.mission_type == mission_type, timer)
            if m is None:
                if stop_after is not None and answered >= stop_after:
                    return None
                if self.resend_s is None:
                    raise AssertionError(f"no mission request nor ack in {self.timeout_s} s")
                self.send(last)  # COUNT until the first request, then the last item
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            if not 0 <= m.seq < n:
                continue
            if stop_after is not None and answered >= stop_after:
                continue  # gone silent: the vehicle times out
            answered += 1
            item = dataclasses.replace(items[m.seq], seq=m.seq)
            last = (item.to_mission_item(1, 1) if m.get_type() == "MISSION_REQUEST"
                    else item.to_mission_item_int(1, 1))
            self.send(last)
        raise AssertionError("upload never finished")

    def download(self, mission_type: int = 0) -> list[MissionItem]:
        count = self.request(M.MAVLink_mission_request_list_message(1, 1, mission_type),
                             lambda m: m.get_type() == "MISSION_COUNT" and self.mine(m)
                             and m.mission_type == mission_type).count
        items = []
        for seq in range(count):
            m = self.request(M.MAVLink_mission_request_int_message(1, 1, seq, mission_type),
                             lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and self.mine(m)
                             and m.seq == s and m.mission_type == mission_type)
            items.append(MissionItem.from_mission_item_int(m))
        if count or not self.stream:
            self.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mission_type))
        return items

    def clear(self, mission_type: int) -> int:
        """MISSION_CLEAR_ALL; the MISSION_ACK type."""
        return self.request(M.MAVLink_mission_clear_all_message(1, 1, mission_type),
                            lambda m: m.get_type() == "MISSION_ACK"
                            and m.mission_type == mission_type).type

    # ------------------------------------------------------------------ commands
    def command(self, cmd: int, *params: float) -> int:
        """COMMAND_LONG (re-sent with confirmation + 1 until its COMMAND_ACK arrives, with
        re-sends); the result."""
        p = [*params, *[0.0] * (7 - len(params))]
        tries = 1 if self.resend_s is None else 255
        timer = self.timeout_s if self.resend_s is None else self.resend_s
        for confirmation in range(tries):
            self.send(M.MAVLink_command_long_message(1, 1, cmd, confirmation, *p))
            ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd
                            and self.mine(m), timer)
            if ack is not None:
                return ack.result
        raise AssertionError("command never acknowledged")
