"""The ground side of the MAVLink mission protocol, as state machines without I/O.

https://mavlink.io/en/services/mission.html — :class:`Upload` (MISSION_COUNT, the
vehicle requests each item, MISSION_ACK), :class:`Download` (MISSION_REQUEST_LIST,
MISSION_COUNT, the ground requests each item, MISSION_ACK) and :class:`Clear`
(MISSION_CLEAR_ALL, MISSION_ACK), for one mission type each.

No I/O and no clock: each machine has ``start(now)``, ``handle(msg, now)`` and
``tick(now)``, all returning the messages to send as small frozen dataclasses
(:class:`SendCount`, :class:`SendItem`, ...) that the client encodes. ``now`` is any
monotonic clock in seconds (tests drive a fake one). Incoming messages are decoded
MAVLink messages (anything with ``get_type()`` and the field names). Items are
:class:`amsim.mavlink.mission_items.MissionItem`, numbers and names pymavlink's (through
:mod:`amsim.mavlink.dialect`).

On a timeout (:data:`TIMEOUT_S` without an answer) the last message is sent again, up to
:data:`MAX_RETRIES` times; re-requested items are sent again; a MISSION_ACK ends the
transfer with its exact MAV_MISSION_RESULT. A refused upload waits briefly for the
vehicle's STATUSTEXT so that :attr:`Failure.reason` gives the vehicle's words and
:attr:`Failure.item` the item it names.

Examples
--------
>>> up = Upload([], mission_type=0)
>>> up.start(0.0)
[SendCount(count=0, mission_type=0)]
"""

from __future__ import annotations

import enum
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from amsim.mavlink.dialect import enum_name, mavlink
from amsim.mavlink.mission_items import MissionItem

__all__ = [
    "MAX_RETRIES",
    "MISSION_TYPES",
    "TIMEOUT_S",
    "Clear",
    "Download",
    "Failure",
    "Phase",
    "SendAck",
    "SendClearAll",
    "SendCount",
    "SendItem",
    "SendRequest",
    "SendRequestList",
    "Upload",
    "result_name",
]

TIMEOUT_S = 1.5
"""Time without an answer before the last message is sent again (as QGC)."""
MAX_RETRIES = 10  # per step: at 20 % loss each way a step fails 0.36^11 = 1e-5 of the time
"""Re-sends of one message before the transfer fails."""
REASON_WAIT_S = 1.0
"""How long a refused upload waits for the vehicle's STATUSTEXT."""

MAV_MISSION_ACCEPTED = mavlink.MAV_MISSION_ACCEPTED
MAV_MISSION_OPERATION_CANCELLED = mavlink.MAV_MISSION_OPERATION_CANCELLED
#: Results that name the item they are about (UNSUPPORTED_FRAME .. INVALID_PARAM7).
_ITEM_RESULTS = range(mavlink.MAV_MISSION_UNSUPPORTED_FRAME, mavlink.MAV_MISSION_INVALID_PARAM7 + 1)
MISSION_TYPES: dict[int, str] = {
    t: str(enum_name("MAV_MISSION_TYPE", t)).lower()
    for t in (mavlink.MAV_MISSION_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_FENCE,
              mavlink.MAV_MISSION_TYPE_RALLY, mavlink.MAV_MISSION_TYPE_ALL)
}
"""MAV_MISSION_TYPE names in words: mission, fence, rally, all."""

_ITEM_RE = re.compile(r"\bitem #?(\d+)")
_PREFIX_RE = re.compile(r"^\s*(mission )?(upload )?rejected:\s*", re.IGNORECASE)
_REPEAT_RE = re.compile(r"(item \d+: )\1+")
_WARNING = mavlink.MAV_SEVERITY_WARNING  # this or more severe is a refusal reason


def result_name(result: int) -> str:
    """``MAV_MISSION_RESULT`` name of a number without its prefix (``result N`` when unknown)."""
    return enum_name("MAV_MISSION_RESULT", result) or f"result {int(result)}"


# --------------------------------------------------------------------------- outgoing


@dataclass(frozen=True)
class SendCount:
    """MISSION_COUNT."""

    count: int
    mission_type: int


@dataclass(frozen=True)
class SendItem:
    """MISSION_ITEM_INT carrying ``item`` as ``seq`` (``current`` as in the item)."""

    seq: int
    item: MissionItem
    mission_type: int


@dataclass(frozen=True)
class SendRequestList:
    """MISSION_REQUEST_LIST."""

    mission_type: int


@dataclass(frozen=True)
class SendRequest:
    """MISSION_REQUEST_INT for item ``seq``."""

    seq: int
    mission_type: int


@dataclass(frozen=True)
class SendAck:
    """MISSION_ACK with ``result`` (MAV_MISSION_RESULT)."""

    result: int
    mission_type: int


@dataclass(frozen=True)
class SendClearAll:
    """MISSION_CLEAR_ALL."""

    mission_type: int


Outgoing = SendCount | SendItem | SendRequestList | SendRequest | SendAck | SendClearAll


# --------------------------------------------------------------------------- machines


class Phase(enum.Enum):
    """Where a transfer is."""

    IDLE = "idle"
    RUNNING = "running"
    WAITING_REASON = "waiting for the vehicle's reason"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class Failure:
    """Why a transfer failed.

    Attributes
    ----------
    kind : str
        ``"rejected"`` (the vehicle answered an error MISSION_ACK), ``"timeout"``
        (no answer after every retry) or ``"protocol"`` (the vehicle asked for
        something that does not exist).
    result : int or None
        MAV_MISSION_RESULT of a rejection.
    item : int or None
        seq of the item concerned, when known.
    reason : str
        The vehicle's words (its STATUSTEXT) or what went wrong.
    """

    kind: str
    result: int | None
    item: int | None
    reason: str

    @property
    def result_name(self) -> str:
        """Name of :attr:`result` (empty when None)."""
        return "" if self.result is None else result_name(self.result)

    def __str__(self) -> str:
        named = self.item is None or f"item {self.item}" in self.reason
        where = "" if named else f"item {self.item}: "
        code = f" ({self.result_name})" if self.result is not None else ""
        return f"{where}{self.reason}{code}"


class _Transfer:
    """Shared timer, retry and ending logic."""

    def __init__(self, mission_type: int, timeout_s: float, max_retries: int, reason_wait_s: float) -> None:
        self.mission_type = int(mission_type)
        self.timeout_s = timeout_s
        self.max_retries = max_retries
        self.reason_wait_s = reason_wait_s
        self.phase = Phase.IDLE
        self.failure: Failure | None = None
        self.result: int | None = None
        self.retries_used = 0  # total re-sends over the transfer
        self._last: list[Outgoing] = []
        self._sent_at = 0.0
        self._retries = 0
        self._reason_until = 0.0
        self._pending: tuple[int, int | None] | None = None  # (result, item) awaiting a reason
        self._texts: list[str] = []

    # -- state
    @property
    def done(self) -> bool:
        """True when finished, successfully or not."""
        return self.phase in (Phase.DONE, Phase.FAILED)

    @property
    def ok(self) -> bool:
        """True when finished successfully."""
        return self.phase is Phase.DONE

    def deadline(self) -> float:
        """When :meth:`tick` next has something to do (inf when done)."""
        if self.phase is Phase.RUNNING:
            return self._sent_at + self.timeout_s
        if self.phase is Phase.WAITING_REASON:
            return self._reason_until
        return math.inf

    # -- helpers
    def _send(self, out: list[Outgoing], now: float) -> list[Outgoing]:
        self._last, self._sent_at, self._retries = out, now, 0
        return out

    def _finish(self, result: int | None = MAV_MISSION_ACCEPTED) -> None:
        self.result = result
        self.phase = Phase.DONE

    def _fail(self, kind: str, reason: str, result: int | None = None, item: int | None = None) -> None:
        self.failure = Failure(kind, result, item, reason)
        self.result = result
        self.phase = Phase.FAILED

    def _reject(self, result: int, item: int | None, now: float) -> None:
        """An error ACK: wait a moment for the STATUSTEXT that says why."""
        for text in reversed(self._texts):
            if "reject" in text.lower():
                self._fail_with_text(result, item, text)
                return
        self._pending = (result, item)
        self._reason_until = now + self.reason_wait_s
        self.phase = Phase.WAITING_REASON

    def _fail_with_text(self, result: int, item: int | None, text: str) -> None:
        text = _PREFIX_RE.sub("", text)
        text = _REPEAT_RE.sub(r"\1", text).strip() or text
        found = _ITEM_RE.search(text)
        if found:
            item = int(found.group(1))
        self._fail("rejected", text, result, item)

    def _matches(self, msg: Any) -> bool:
        return int(getattr(msg, "mission_type", 0)) == self.mission_type

    def _on_text(self, msg: Any) -> None:
        text = msg.text
        if isinstance(text, bytes):
            text = text.decode("ascii", errors="replace")
        text = str(text).split("\x00", 1)[0]
        if int(msg.severity) > _WARNING:
            return
        self._texts.append(text)
        if self.phase is Phase.WAITING_REASON and self._pending is not None:
            self._fail_with_text(self._pending[0], self._pending[1], text)

    # -- driving
    def handle(self, msg: Any, now: float) -> list[Outgoing]:
        """Process one received message; return what to send."""
        if self.done or self.phase is Phase.IDLE:
            return []
        if msg.get_type() == "STATUSTEXT":
            self._on_text(msg)
            return []
        if self.phase is Phase.WAITING_REASON:
            return []
        return self._handle(msg, now)

    def _handle(self, msg: Any, now: float) -> list[Outgoing]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _what(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def tick(self, now: float) -> list[Outgoing]:
        """Re-send on timeout, give up after the retries; return what to send."""
        if self.phase is Phase.WAITING_REASON and now >= self._reason_until:
            result, item = self._pending or (None, None)
            self._fail("rejected", "refused by the vehicle", result, item)
            return []
        if self.phase is not Phase.RUNNING or now - self._sent_at < self.timeout_s:
            return []
        if self._retries >= self.max_retries:
            tries = self._retries + 1
            self._fail("timeout", f"no answer from the vehicle {self._what()} after {tries} tries")
            return []
        self._retries += 1
        self.retries_used += 1
        self._sent_at = now
        return list(self._last)


class Upload(_Transfer):
    """Send a list of items to the vehicle.

    Parameters
    ----------
    items : sequence of MissionItem
        The list, seq 0 first.
    mission_type : int
        MAV_MISSION_TYPE (0 mission, 1 fence, 2 rally).
    timeout_s, max_retries, reason_wait_s : float, int, float
        Protocol timing (defaults :data:`TIMEOUT_S`, :data:`MAX_RETRIES`, :data:`REASON_WAIT_S`).

    Attributes
    ----------
    requested : int
        Highest item seq requested so far + 1 (progress: ``requested`` of ``count``).
    """

    def __init__(self, items: Sequence[MissionItem], mission_type: int = 0, timeout_s: float = TIMEOUT_S,
                 max_retries: int = MAX_RETRIES, reason_wait_s: float = REASON_WAIT_S) -> None:
        super().__init__(mission_type, timeout_s, max_retries, reason_wait_s)
        self.items = tuple(items)
        self.requested = 0
        self._last_seq: int | None = None
        self._asked = False  # a request of this upload has come
        self._sent_last = False  # the last item has gone out at least once

    @property
    def count(self) -> int:
        """Number of items."""
        return len(self.items)

    def start(self, now: float) -> list[Outgoing]:
        """Begin: MISSION_COUNT."""
        self.phase = Phase.RUNNING
        return self._send([SendCount(self.count, self.mission_type)], now)

    def _what(self) -> str:
        if self._last_seq is None:
            return "to MISSION_COUNT"
        return f"after item {self._last_seq}"

    def _handle(self, msg: Any, now: float) -> list[Outgoing]:
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and self._matches(msg):
            seq = int(msg.seq)
            if not 0 <= seq < self.count:
                if not self._asked:
                    return []  # a late request of an earlier, longer upload
                self._fail("protocol", f"the vehicle asked for item {seq} of {self.count}", item=seq)
                return [SendAck(mavlink.MAV_MISSION_INVALID_SEQUENCE, self.mission_type)]
            self._asked = True
            self._sent_last = self._sent_last or seq == self.count - 1
            self.requested = max(self.requested, seq + 1)
            self._last_seq = seq
            return self._send([SendItem(seq, self.items[seq], self.mission_type)], now)
        if kind == "MISSION_ACK" and self._matches(msg):
            result = int(msg.type)
            if not self._ack_is_ours(result):
                return []
            if result == MAV_MISSION_ACCEPTED:
                self.requested = self.count
                self._finish()
            else:
                self._reject(result, self._last_seq if result in _ITEM_RESULTS else None, now)
        return []


    def _ack_is_ours(self, result: int) -> bool:
        """A MISSION_ACK does not say which upload it ends: a late one of an earlier upload
        (the vehicle repeats its final ACK for each repeated last item) is no answer to this
        one.  ACCEPTED can only be ours once our last item has gone out (or for an empty
        list); OPERATION_CANCELLED only once the vehicle has asked us for an item.  Other
        errors can answer MISSION_COUNT (NO_SPACE, DENIED, ...) and are always taken."""
        if result == MAV_MISSION_ACCEPTED:
            return self.count == 0 or self._sent_last
        if result == MAV_MISSION_OPERATION_CANCELLED:
            return self._asked
        return True


class Download(_Transfer):
    """Read the vehicle's list of one mission type.

    Attributes
    ----------
    count : int or None
        Number of items the vehicle announced.
    items : list of MissionItem
        Items received so far, in seq order.
    """

    def __init__(self, mission_type: int = 0, timeout_s: float = TIMEOUT_S,
                 max_retries: int = MAX_RETRIES, reason_wait_s: float = REASON_WAIT_S) -> None:
        super().__init__(mission_type, timeout_s, max_retries, reason_wait_s)
        self.count: int | None = None
        self.items: list[MissionItem] = []

    @property
    def requested(self) -> int:
        """Items received (progress)."""
        return len(self.items)

    def start(self, now: float) -> list[Outgoing]:
        """Begin: MISSION_REQUEST_LIST."""
        self.phase = Phase.RUNNING
        return self._send([SendRequestList(self.mission_type)], now)

    def _what(self) -> str:
        if self.count is None:
            return "to MISSION_REQUEST_LIST"
        return f"to the request for item {len(self.items)}"

    def _handle(self, msg: Any, now: float) -> list[Outgoing]:
        kind = msg.get_type()
        if not self._matches(msg):
            return []
        if kind == "MISSION_COUNT":
            if self.count is not None:
                return []  # a repeat answering our re-sent REQUEST_LIST
            self.count = int(msg.count)
            return self._next(now)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.count is not None:
            if int(msg.seq) != len(self.items):
                return []  # a duplicate or out of order: the timer re-requests
            self.items.append(MissionItem.from_message(msg))
            return self._next(now)
        # OPERATION_CANCELLED ends uploads, never a download: a late repeat of an earlier
        # upload's cancel (the vehicle repeats it over a lossy link) is no answer to us
        if kind == "MISSION_ACK" and int(msg.type) not in (MAV_MISSION_ACCEPTED,
                                                           MAV_MISSION_OPERATION_CANCELLED):
            self._fail("rejected", "download refused by the vehicle", int(msg.type),
                       len(self.items) if self.count else None)
        return []

    def _next(self, now: float) -> list[Outgoing]:
        assert self.count is not None
        if len(self.items) >= self.count:
            self._finish()
            return [SendAck(MAV_MISSION_ACCEPTED, self.mission_type)]
        return self._send([SendRequest(len(self.items), self.mission_type)], now)


class Clear(_Transfer):
    """Clear the vehicle's list of one mission type (255 = all)."""

    def start(self, now: float) -> list[Outgoing]:
        """Begin: MISSION_CLEAR_ALL."""
        self.phase = Phase.RUNNING
        return self._send([SendClearAll(self.mission_type)], now)

    def __init__(self, mission_type: int = 0, timeout_s: float = TIMEOUT_S,
                 max_retries: int = MAX_RETRIES, reason_wait_s: float = REASON_WAIT_S) -> None:
        super().__init__(mission_type, timeout_s, max_retries, reason_wait_s)

    def _what(self) -> str:
        return "to MISSION_CLEAR_ALL"

    def _handle(self, msg: Any, now: float) -> list[Outgoing]:
        if msg.get_type() == "MISSION_ACK" and self._matches(msg):
            result = int(msg.type)
            if result == MAV_MISSION_ACCEPTED:
                self._finish()
            else:
                self._fail("rejected", "clear refused by the vehicle", result)
        return []
