"""Server side of the MAVLink mission protocol, as a pure state machine.

https://mavlink.io/en/services/mission.html — upload (MISSION_COUNT, then the
vehicle requests every item with MISSION_REQUEST_INT and answers MISSION_ACK),
download (MISSION_REQUEST_LIST, MISSION_COUNT, the GCS requests items, MISSION_ACK),
and MISSION_CLEAR_ALL, for the three mission types MISSION, FENCE and RALLY, each
with its own stored list.

No I/O and no clock: :meth:`MissionServer.handle` and :meth:`MissionServer.tick`
take ``now_s`` (wall time for re-request timers) and return the messages to send.
A stored list is replaced only when an upload is complete and valid.

Over a lossy link the vehicle does not rely on the ground station re-sending: it
re-requests the item it waits for every ``retry_interval_s`` (0.5 s) until
``timeout_s`` (8 s, ArduPilot's ``upload_timeout_ms``) pass without a new item, and
after an upload that saw loss it repeats its final MISSION_ACK (the result or the
cancellation) a few times, until the ground station moves on.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, replace

from amsim.mavlink.dialect import MAVLinkMessage, mavlink
from amsim.mavlink.mission_items import MissionItem, ValidationResult, validate_items

__all__ = [
    "MISSION_TYPES",
    "MissionServer",
    "TransferState",
    "Validator",
    "mission_current_message",
    "mission_item_reached_message",
]

MISSION_TYPES = (
    mavlink.MAV_MISSION_TYPE_MISSION,
    mavlink.MAV_MISSION_TYPE_FENCE,
    mavlink.MAV_MISSION_TYPE_RALLY,
)
"""Mission types served, each with its own list."""

Validator = Callable[[Sequence[MissionItem], int], ValidationResult]
"""``validate(items, mission_type) -> (MAV_MISSION_RESULT, bad_index, reason)``."""

ChangedCallback = Callable[[int, tuple[MissionItem, ...]], None]

PersistCallback = Callable[[dict[int, tuple[MissionItem, ...]]], bool]
"""``persist(lists) -> durable``: make the new lists of every type durable before they are
acknowledged; False (it could not) answers MAV_MISSION_ERROR and keeps the old lists."""

_MISSION_MESSAGES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_ACK",
        "MISSION_CLEAR_ALL",
    }
)


class TransferState(enum.Enum):
    """State of the upload slot of one mission type."""

    IDLE = "idle"
    RECEIVING = "receiving"


@dataclass(frozen=True)
class _Upload:
    """An upload in progress for one mission type."""

    sender: Hashable
    target_system: int
    target_component: int
    mission_type: int
    count: int
    items: tuple[MissionItem, ...]
    last_request_s: float
    progress_s: float  # when the upload started or last got a new item
    legacy: bool
    lossy: bool = False  # re-requested, or an item out of order came: the link loses

    @property
    def next_seq(self) -> int:
        return len(self.items)


@dataclass(frozen=True)
class _LastAck:
    """What the last finished upload answered, to repeat it if the ACK was lost.

    Items ``retry_from``..``last_seq`` are the ones a ground station that missed the ACK
    re-sends (the last item of a complete upload; for a cancelled one, the item the
    vehicle was waiting for and the one before): the same sender sending one of them gets
    this answer again at once. An earlier item gets it from its second copy on
    (``stray_seq``), so that one late duplicate is not answered.

    ``repeats_left`` more copies are sent unasked, one per re-request interval after
    ``sent_s``, to ``target``. Any other mission message from the sender ends all that.
    """

    sender: Hashable
    target: tuple[int, int]
    last_seq: int
    result: int
    retry_from: int
    sent_s: float = 0.0
    repeats_left: int = 0
    stray_seq: int | None = None


def mission_current_message(
    seq: int, total: int, mission_state: int = mavlink.MISSION_STATE_UNKNOWN, mission_mode: int = 0
) -> MAVLinkMessage:
    """MISSION_CURRENT (42).

    Parameters
    ----------
    seq : int
        Current item.
    total : int
        Number of items in the mission.
    mission_state : int
        MISSION_STATE (0 unknown, 1 no mission, 2 not started, 3 active, 4 paused,
        5 complete).
    mission_mode : int
        1 when the vehicle is executing the mission (AUTO).
    """
    return mavlink.MAVLink_mission_current_message(
        seq=seq, total=total, mission_state=mission_state, mission_mode=mission_mode
    )


def mission_item_reached_message(seq: int) -> MAVLinkMessage:
    """MISSION_ITEM_REACHED (46)."""
    return mavlink.MAVLink_mission_item_reached_message(seq=seq)


class MissionServer:
    """Stores the mission, fence and rally lists and runs their transfers.

    Parameters
    ----------
    validate : callable, optional
        ``validate(items, mission_type) -> (MAV_MISSION_RESULT, bad_index, reason)``;
        default :func:`amsim.mavlink.mission_items.validate_items`.
    on_changed : callable, optional
        ``on_changed(mission_type, items)`` after a list was replaced or cleared.
    persist : callable, optional
        ``persist(lists) -> bool``, called with every type's list as it would be after an
        accepted upload or clear, before the MISSION_ACK; False (not stored) answers
        MAV_MISSION_ERROR and nothing changes (the callback reports why).
    system_id, component_id : int
        The vehicle's ids; messages addressed elsewhere are ignored.
    max_items : int
        Largest accepted MISSION_COUNT (more answers MAV_MISSION_NO_SPACE).
    retry_interval_s : float
        Time without the requested item before it is requested again (0.5 s, MAVSDK's
        mission timeout; ArduPilot re-requests after 1 s).
    timeout_s : float
        Time without a new item before the upload is cancelled (OPERATION_CANCELLED);
        8 s, as ArduPilot's ``upload_timeout_ms``. Re-requests go on until then.
    ack_repeats : int
        Copies of the final MISSION_ACK sent unasked after an upload that saw loss, one
        per ``retry_interval_s``, until the ground station sends another mission message:
        a ground station that never re-sends still learns the result (or the cancel).

    Attributes
    ----------
    last_rejection : tuple or None
        ``(mission_type, result, bad_index, reason)`` of the last upload refused by
        validation, for a STATUSTEXT.
    """

    def __init__(
        self,
        validate: Validator = validate_items,
        on_changed: ChangedCallback | None = None,
        system_id: int = 1,
        component_id: int = 1,
        max_items: int = 10000,
        retry_interval_s: float = 0.5,
        timeout_s: float = 8.0,
        ack_repeats: int = 5,
        persist: PersistCallback | None = None,
    ) -> None:
        self._validate = validate
        self._on_changed = on_changed
        self._persist = persist
        self.system_id = system_id
        self.component_id = component_id
        self.max_items = max_items
        self.retry_interval_s = retry_interval_s
        self.timeout_s = timeout_s
        self.ack_repeats = ack_repeats
        self._lists: dict[int, tuple[MissionItem, ...]] = {t: () for t in MISSION_TYPES}
        self._uploads: dict[int, _Upload] = {}
        self._last_acks: dict[int, _LastAck] = {}
        self.last_rejection: tuple[int, int, int | None, str] | None = None

    # ------------------------------------------------------------------ queries
    def items(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> tuple[MissionItem, ...]:
        """The stored list of ``mission_type``."""
        return self._lists[mission_type]

    def state(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> TransferState:
        """Whether an upload of ``mission_type`` is in progress."""
        return TransferState.RECEIVING if mission_type in self._uploads else TransferState.IDLE

    # ------------------------------------------------------------ local changes
    def replace(self, mission_type: int, items: Sequence[MissionItem]) -> ValidationResult:
        """Replace a list locally (e.g. from a file at start-up), if valid.

        Items are renumbered 0..n-1 and given ``mission_type``.

        Returns
        -------
        tuple
            The validation result; the list changes only when ACCEPTED.
        """
        fixed = tuple(replace(item, seq=i, mission_type=mission_type) for i, item in enumerate(items))
        result = self._validate(fixed, mission_type)
        if result[0] == mavlink.MAV_MISSION_ACCEPTED:
            self._store(mission_type, fixed)
        return result

    # ----------------------------------------------------------------- protocol
    def handle(
        self, msg: MAVLinkMessage, now_s: float, sender: Hashable | None = None
    ) -> list[MAVLinkMessage]:
        """Process one received message.

        Parameters
        ----------
        msg : MAVLinkMessage
            A decoded message (non-mission messages are ignored).
        now_s : float
            Current time for the re-request timer.
        sender : hashable, optional
            Identity of the peer (default: the message's system and component id).

        Returns
        -------
        list of MAVLinkMessage
            Replies, addressed to the sender.
        """
        kind = msg.get_type()
        if kind not in _MISSION_MESSAGES or not self._is_for_me(msg):
            return []
        if sender is None:
            sender = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = int(getattr(msg, "mission_type", mavlink.MAV_MISSION_TYPE_MISSION))
        reply_to = (msg.get_srcSystem(), msg.get_srcComponent())
        self._forget_finished(sender, None if kind not in ("MISSION_ITEM_INT", "MISSION_ITEM")
                              else mission_type)
        if kind == "MISSION_CLEAR_ALL":
            return self._on_clear_all(mission_type, sender, reply_to)
        if kind == "MISSION_ACK":
            return self._on_gcs_ack(msg, mission_type, sender)
        if mission_type not in MISSION_TYPES:
            return [self._ack(reply_to, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)]
        if kind == "MISSION_COUNT":
            return self._on_count(msg, mission_type, now_s, sender, reply_to)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(msg, mission_type, now_s, sender, reply_to)
        if kind == "MISSION_REQUEST_LIST":
            count = len(self._lists[mission_type])
            return [mavlink.MAVLink_mission_count_message(*reply_to, count, mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_request(msg, mission_type, reply_to)
        return []

    @property
    def idle(self) -> bool:
        """Whether :meth:`tick` has nothing to do until a message comes (no upload, no ACK
        to repeat)."""
        return not self._uploads and not self._last_acks

    def tick(self, now_s: float) -> list[MAVLinkMessage]:
        """Re-request overdue items, cancel uploads without progress for ``timeout_s``,
        repeat final ACKs after lossy uploads.

        Parameters
        ----------
        now_s : float
            Current time (same clock as :meth:`handle`).

        Returns
        -------
        list of MAVLinkMessage
            Re-requests, cancellation ACKs and repeated final ACKs.
        """
        if not self._uploads and not self._last_acks:
            return []  # (every control period of a vehicle nobody uploads to)
        out: list[MAVLinkMessage] = []
        for mission_type, up in list(self._uploads.items()):
            if now_s - up.progress_s >= self.timeout_s:
                del self._uploads[mission_type]
                cancelled = mavlink.MAV_MISSION_OPERATION_CANCELLED
                target = (up.target_system, up.target_component)
                last_seq = min(up.next_seq, up.count - 1)
                self._last_acks[mission_type] = _LastAck(
                    up.sender, target, last_seq, cancelled, retry_from=max(up.next_seq - 1, 0),
                    sent_s=now_s, repeats_left=self.ack_repeats)
                out.append(self._ack(target, cancelled, mission_type))
            elif now_s - up.last_request_s >= self.retry_interval_s:
                self._uploads[mission_type] = replace(up, last_request_s=now_s, lossy=True)
                out.append(self._request(self._uploads[mission_type]))
        for mission_type, last in list(self._last_acks.items()):
            if last.repeats_left > 0 and now_s - last.sent_s >= self.retry_interval_s:
                self._last_acks[mission_type] = replace(last, sent_s=now_s,
                                                        repeats_left=last.repeats_left - 1)
                out.append(self._ack(last.target, last.result, mission_type))
        return out

    # ---------------------------------------------------------------- handlers
    def _on_count(
        self,
        msg: MAVLinkMessage,
        mission_type: int,
        now_s: float,
        sender: Hashable,
        reply_to: tuple[int, int],
    ) -> list[MAVLinkMessage]:
        busy = self._uploads.get(mission_type)
        if busy is not None and busy.sender != sender:
            return [self._ack(reply_to, mavlink.MAV_MISSION_DENIED, mission_type)]
        self._uploads.pop(mission_type, None)
        count = int(msg.count)
        if count > self.max_items:
            return [self._ack(reply_to, mavlink.MAV_MISSION_NO_SPACE, mission_type)]
        if count == 0:
            return [self._finish(mission_type, (), sender, reply_to, last_seq=-1, now_s=now_s)]
        up = _Upload(
            sender=sender,
            target_system=reply_to[0],
            target_component=reply_to[1],
            mission_type=mission_type,
            count=count,
            items=(),
            last_request_s=now_s,
            progress_s=now_s,
            legacy=False,
        )
        self._uploads[mission_type] = up
        self._last_acks.pop(mission_type, None)  # that transfer is over for good
        return [self._request(up)]

    def _on_item(
        self,
        msg: MAVLinkMessage,
        mission_type: int,
        now_s: float,
        sender: Hashable,
        reply_to: tuple[int, int],
    ) -> list[MAVLinkMessage]:
        up = self._uploads.get(mission_type)
        seq = int(msg.seq)
        if up is None:
            # a GCS still sending items of a finished (or timed-out) upload missed our final
            # ACK: repeat it. An earlier item (which a late duplicate request made it send)
            # is answered when it comes again: a GCS retrying, not one late duplicate
            last = self._last_acks.get(mission_type)
            if last is None or last.sender != sender or not 0 <= seq <= last.last_seq:
                return []
            if seq >= last.retry_from or seq == last.stray_seq:
                return [self._ack(reply_to, last.result, mission_type)]
            self._last_acks[mission_type] = replace(last, stray_seq=seq)
            return []
        if up.sender != sender:
            return []
        legacy = msg.get_type() == "MISSION_ITEM"
        if seq != up.next_seq:
            up = replace(up, last_request_s=now_s, legacy=legacy, lossy=True)
            self._uploads[mission_type] = up
            return [self._request(up)]
        item = replace(MissionItem.from_message(msg), seq=seq, mission_type=mission_type)
        up = replace(up, items=(*up.items, item), last_request_s=now_s, progress_s=now_s,
                     legacy=legacy)
        if up.next_seq < up.count:
            self._uploads[mission_type] = up
            return [self._request(up)]
        del self._uploads[mission_type]
        return [self._finish(mission_type, up.items, sender, reply_to, last_seq=seq,
                             now_s=now_s, repeats=self.ack_repeats if up.lossy else 0)]

    def _finish(
        self,
        mission_type: int,
        items: tuple[MissionItem, ...],
        sender: Hashable,
        reply_to: tuple[int, int],
        last_seq: int,
        now_s: float,
        repeats: int = 0,
    ) -> MAVLinkMessage:
        result, bad_index, reason = self._validate(items, mission_type)
        if result == mavlink.MAV_MISSION_ACCEPTED and not self._durable({mission_type: items}):
            result = mavlink.MAV_MISSION_ERROR  # not stored: the old list stays
        elif result == mavlink.MAV_MISSION_ACCEPTED:
            self._store(mission_type, items)
        else:
            self.last_rejection = (mission_type, result, bad_index, reason)
        self._last_acks[mission_type] = _LastAck(sender, reply_to, last_seq, result,
                                                 retry_from=last_seq, sent_s=now_s,
                                                 repeats_left=repeats)
        return self._ack(reply_to, result, mission_type)

    def _on_request(
        self, msg: MAVLinkMessage, mission_type: int, reply_to: tuple[int, int]
    ) -> list[MAVLinkMessage]:
        stored = self._lists[mission_type]
        seq = int(msg.seq)
        if not 0 <= seq < len(stored):
            return [self._ack(reply_to, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
        item = stored[seq]
        if msg.get_type() == "MISSION_REQUEST":
            return [item.to_mission_item(*reply_to)]
        return [item.to_mission_item_int(*reply_to)]

    def _on_gcs_ack(self, msg: MAVLinkMessage, mission_type: int,
                    sender: Hashable) -> list[MAVLinkMessage]:
        """A ground station's MISSION_ACK: with an error it cancels its upload; ACCEPTED ends
        a download, which holds no state here (a late copy must not end an upload)."""
        up = self._uploads.get(mission_type)
        if up is not None and up.sender == sender and msg.type != mavlink.MAV_MISSION_ACCEPTED:
            del self._uploads[mission_type]  # the GCS cancelled its upload
        return []

    def _forget_finished(self, sender: Hashable, item_type: int | None) -> None:
        """``sender`` sent a mission message: unless it is an item of a finished upload of
        ``item_type``, it has moved on (it got the final ACK, or gave up), so its finished
        uploads get no more copies of their ACK, asked (a late duplicate item) or not."""
        for mission_type, last in list(self._last_acks.items()):
            if last.sender == sender and mission_type != item_type:
                del self._last_acks[mission_type]

    def _on_clear_all(
        self, mission_type: int, sender: Hashable, reply_to: tuple[int, int]
    ) -> list[MAVLinkMessage]:
        if mission_type == mavlink.MAV_MISSION_TYPE_ALL:
            types: tuple[int, ...] = MISSION_TYPES
        elif mission_type in MISSION_TYPES:
            types = (mission_type,)
        else:
            return [self._ack(reply_to, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)]
        if any(t in self._uploads and self._uploads[t].sender != sender for t in types):
            return [self._ack(reply_to, mavlink.MAV_MISSION_DENIED, mission_type)]
        if not self._durable(dict.fromkeys(types, ())):
            return [self._ack(reply_to, mavlink.MAV_MISSION_ERROR, mission_type)]
        for t in types:
            self._uploads.pop(t, None)
            self._store(t, ())
        return [self._ack(reply_to, mavlink.MAV_MISSION_ACCEPTED, mission_type)]

    # ----------------------------------------------------------------- helpers
    def _durable(self, changes: dict[int, tuple[MissionItem, ...]]) -> bool:
        """Whether the lists with ``changes`` were made durable (always, without ``persist``)."""
        return self._persist is None or self._persist({**self._lists, **changes})

    def _store(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        self._lists[mission_type] = items
        if self._on_changed is not None:
            self._on_changed(mission_type, items)

    def _is_for_me(self, msg: MAVLinkMessage) -> bool:
        target_system = getattr(msg, "target_system", 0)
        target_component = getattr(msg, "target_component", 0)
        return target_system in (0, self.system_id) and target_component in (
            0,
            self.component_id,
        )

    @staticmethod
    def _ack(target: tuple[int, int], result: int, mission_type: int) -> MAVLinkMessage:
        return mavlink.MAVLink_mission_ack_message(target[0], target[1], result, mission_type)

    @staticmethod
    def _request(up: _Upload) -> MAVLinkMessage:
        cls = (
            mavlink.MAVLink_mission_request_message
            if up.legacy
            else (mavlink.MAVLink_mission_request_int_message)
        )
        return cls(up.target_system, up.target_component, up.next_seq, up.mission_type)
