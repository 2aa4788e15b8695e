"""COMMAND_LONG / COMMAND_INT normalisation, retransmission dedup, COMMAND_ACK.

https://mavlink.io/en/services/command.html — a GCS that gets no COMMAND_ACK
sends the command again with ``confirmation`` incremented, and a link may deliver a
datagram twice.  The vehicle must not execute either twice, and must never answer a new
command with an old result: :class:`CommandDedup` tells the two apart per sender (link
peer and source ids) and by the frames' place in the sender's MAVLink sequence.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass, field, replace
from enum import Enum

from amsim.mavlink.dialect import MAVLinkMessage, mavlink

__all__ = ["Arrival", "Command", "CommandDedup", "Heard", "Sender", "command_ack"]


@dataclass(frozen=True)
class Command:
    """A command received by COMMAND_LONG or COMMAND_INT.

    Attributes
    ----------
    command : int
        MAV_CMD.
    params : tuple of float
        param1..param7.  For COMMAND_INT, param5/param6 are the integer x/y
        (degE7 in global frames) as floats, exact in double precision.
    frame : int or None
        MAV_FRAME of a COMMAND_INT, None for COMMAND_LONG.
    is_int : bool
        True when it came as COMMAND_INT.
    source_system, source_component : int
        Sender ids (COMMAND_ACK goes back to them).
    target_system, target_component : int
        Addressed ids (0 = broadcast).
    confirmation : int
        Retransmission counter (0 for the first send; always 0 for COMMAND_INT).
    """

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int | None = None
    is_int: bool = False
    source_system: int = 0
    source_component: int = 0
    target_system: int = 0
    target_component: int = 0
    confirmation: int = 0

    @classmethod
    def from_message(cls, msg: MAVLinkMessage) -> Command:
        """Normalise a decoded COMMAND_LONG or COMMAND_INT.

        Raises
        ------
        ValueError
            For any other message type.
        """
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "COMMAND_LONG":
            params = tuple(float(getattr(msg, f"param{i}")) for i in range(1, 8))
            return cls(
                command=int(msg.command),
                params=params,  # type: ignore[arg-type]
                frame=None,
                is_int=False,
                source_system=src[0],
                source_component=src[1],
                target_system=int(msg.target_system),
                target_component=int(msg.target_component),
                confirmation=int(msg.confirmation),
            )
        if kind == "COMMAND_INT":
            params = (
                float(msg.param1),
                float(msg.param2),
                float(msg.param3),
                float(msg.param4),
                float(msg.x),
                float(msg.y),
                float(msg.z),
            )
            return cls(
                command=int(msg.command),
                params=params,
                frame=int(msg.frame),
                is_int=True,
                source_system=src[0],
                source_component=src[1],
                target_system=int(msg.target_system),
                target_component=int(msg.target_component),
                confirmation=0,
            )
        raise ValueError(f"{kind} is not a command message")

    def param(self, n: int) -> float:
        """Parameter ``n`` (1-based, as MAVLink numbers them)."""
        return self.params[n - 1]

    @property
    def param1(self) -> float:
        """param1."""
        return self.params[0]

    @property
    def param2(self) -> float:
        """param2."""
        return self.params[1]

    @property
    def param3(self) -> float:
        """param3."""
        return self.params[2]

    @property
    def param4(self) -> float:
        """param4."""
        return self.params[3]

    @property
    def param5(self) -> float:
        """param5 (x)."""
        return self.params[4]

    @property
    def param6(self) -> float:
        """param6 (y)."""
        return self.params[5]

    @property
    def param7(self) -> float:
        """param7 (z)."""
        return self.params[6]

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (param5; scaled from degE7 for COMMAND_INT)."""
        return self.params[4] * 1e-7 if self.is_int else self.params[4]

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (param6; scaled from degE7 for COMMAND_INT)."""
        return self.params[5] * 1e-7 if self.is_int else self.params[5]

    def is_for(self, system_id: int, component_id: int) -> bool:
        """True when addressed to this vehicle (or broadcast)."""
        return self.target_system in (0, system_id) and self.target_component in (
            0,
            component_id,
        )

    def identity(self) -> tuple[object, ...]:
        """Key that equals for a retransmission (everything but confirmation)."""
        params = tuple("nan" if math.isnan(p) else p for p in self.params)
        return (
            self.source_system,
            self.source_component,
            self.command,
            params,
            self.frame,
            self.is_int,
        )


Sender = tuple[str, int, int]
"""Who sent a frame: the link peer (one TCP connection or one UDP address, the
:data:`amsim.mavlink.links.PeerId`) and the frame's source system and component."""


class Arrival(Enum):
    """How a frame stands to what its sender sent before (:meth:`CommandDedup.hear`)."""

    NEW = "new"  # a frame not heard before (a new sender, or a sender that started over)
    REPEAT = "repeat"  # the same frame again, soon after: the link delivered it twice
    LATE = "late"  # older than the newest, in a place nothing filled yet: reordered


@dataclass(frozen=True)
class Heard:
    """One frame as :meth:`CommandDedup.hear` placed it.

    Attributes
    ----------
    sender : Sender
        Its sender.
    arrival : Arrival
        New, a repeat or late.
    seq : int
        Its MAVLink sequence number (0..255).
    count : int
        Its place in the sender's stream (the sequence number unwrapped; restarts at the
        sequence number when the sender starts over).
    """

    sender: Sender
    arrival: Arrival
    seq: int
    count: int


@dataclass(frozen=True)
class _Answer:
    identity: tuple[object, ...]
    result: int
    result_param2: int
    time_s: float
    confirmation: int
    count: int  # the place in its sender's stream of the frame with that confirmation
    execution: int  # CommandDedup's execution counter when it ran
    state: Hashable  # the vehicle's state after it ran


@dataclass
class _Slot:
    count: int
    digest: int
    time_s: float
    answer: tuple[int, int] | None = None


@dataclass
class _SenderLog:
    """What one sender sent lately: the frames of its last 256 sequence numbers, and the
    latest answer per MAV_CMD."""

    newest: int = 0  # the place of its newest frame in its stream
    newest_s: float = -math.inf  # when that frame came
    slots: dict[int, _Slot] = field(default_factory=dict)  # seq -> the last frame heard there
    answers: dict[int, _Answer] = field(default_factory=dict)  # MAV_CMD -> latest executed


class CommandDedup:
    """Tells a command to execute from a repeat of one already answered.

    A repeat is answered with the earlier result and not executed again. Only these are
    repeats, and only from the same sender (:data:`Sender`: same link peer, same source
    ids):

    - the same frame again (same sequence number, same bytes) within ``repeat_window_s``:
      the link delivered the datagram twice;
    - a COMMAND_LONG equal to the sender's latest execution of that command but with a
      higher ``confirmation``, within ``retransmit_window_s``: the GCS re-sent it after
      missing the COMMAND_ACK (https://mavlink.io/en/services/command.html), or, with a
      lower confirmation and an earlier place in the stream, its original, overtaken;
    - a COMMAND_INT (it has no ``confirmation``: a GCS re-sends it unchanged) identical
      to the last command the vehicle executed (from anyone), from this sender, while the
      vehicle's ``state`` (its mode, say) is what that command left, within
      ``retransmit_window_s``.

    A sender that starts over is never repeating itself: a frame that takes a place in its
    stream already filled by another frame (or by the same one, later than the repeat
    window), or one behind the newest frame when that came longer ago than the repeat window
    (so it was not overtaken on the way), means a new connection or a new process (each
    starts its sequence at 0), and everything learnt from the sender is forgotten. A new
    TCP connection or UDP address is a new sender anyway. What a new process on the same UDP
    address cannot be told from is a duplicated datagram: its first frame equal, byte for
    byte, to the last process's at the same sequence number, within ``repeat_window_s``.

    Parameters
    ----------
    repeat_window_s : float
        How long after a frame the same frame is a link duplicate (wall seconds).
    retransmit_window_s : float
        How long a result is reused for a GCS retransmission (covers amgcs's 7 tries 1 s
        apart).
    max_senders : int
        Senders remembered (the least recently heard are forgotten first).
    """

    def __init__(self, repeat_window_s: float = 0.5, retransmit_window_s: float = 10.0,
                 max_senders: int = 64) -> None:
        self.repeat_window_s = repeat_window_s
        self.retransmit_window_s = retransmit_window_s
        self.max_senders = max_senders
        self._senders: dict[Sender, _SenderLog] = {}
        self._executions = 0

    def hear(self, sender: Sender, seq: int, frame: bytes, now_s: float) -> Heard:
        """Place one received frame (any message) in its sender's stream.

        Parameters
        ----------
        sender : Sender
            Link peer, source system, source component.
        seq : int
            The frame's MAVLink sequence number.
        frame : bytes
            The frame as received (a duplicated datagram has the same bytes).
        now_s : float
            Wall clock.
        """
        log = self._senders.pop(sender, None)
        self._senders[sender] = log = log if log is not None else _SenderLog(newest=seq - 1)
        while len(self._senders) > self.max_senders:
            del self._senders[next(iter(self._senders))]
        seq &= 0xFF
        digest = hash(frame)
        ahead = (seq - log.newest) % 256
        if 0 < ahead < 128:
            count, arrival = log.newest + ahead, Arrival.NEW
        else:
            count, arrival = log.newest - (log.newest - seq) % 256, Arrival.LATE
            slot = log.slots.get(seq)
            taken = slot is not None and slot.count == count
            if taken and slot.digest == digest and now_s - slot.time_s <= self.repeat_window_s:
                return Heard(sender, Arrival.REPEAT, seq, count)
            if taken or now_s - log.newest_s > self.repeat_window_s:
                # another frame in its place (or the same one much later), or behind frames
                # that are not recent (not overtaken on the way): the sender started over
                log.answers.clear()
                log.slots.clear()
                count, arrival = seq, Arrival.NEW
        if arrival is Arrival.NEW:
            log.newest, log.newest_s = count, now_s
        log.slots[seq] = _Slot(count, digest, now_s)
        return Heard(sender, arrival, seq, count)

    def lookup(self, cmd: Command, heard: Heard, now_s: float,
               state: Hashable = None) -> tuple[int, int] | None:
        """The earlier ``(result, result_param2)`` when ``cmd`` (the frame ``heard``) is a
        repeat; None: execute it.

        Parameters
        ----------
        cmd : Command
            The command.
        heard : Heard
            What :meth:`hear` said of its frame.
        now_s : float
            Wall clock.
        state : hashable
            The vehicle's state now (compared with the state a COMMAND_INT left).
        """
        log = self._senders.get(heard.sender)
        if log is None:
            return None
        if heard.arrival is Arrival.REPEAT:
            slot = log.slots.get(heard.seq)
            return slot.answer if slot is not None else None
        prev = log.answers.get(cmd.command)
        if prev is None or prev.identity != cmd.identity() \
                or now_s - prev.time_s > self.retransmit_window_s:
            return None
        if cmd.is_int:
            repeat = prev.execution == self._executions and prev.state == state
        else:
            repeat = cmd.confirmation > prev.confirmation or (
                cmd.confirmation < prev.confirmation and heard.count < prev.count)
        if not repeat:
            return None
        if cmd.confirmation > prev.confirmation:
            # the latest retransmission: a lower confirmation sent before it is a repeat too,
            # one sent after it (with a confirmation not above its) a fresh send
            log.answers[cmd.command] = replace(prev, confirmation=cmd.confirmation,
                                               count=heard.count)
        answer = (prev.result, prev.result_param2)
        self._note(log, heard, answer)
        return answer

    def remember(self, cmd: Command, heard: Heard, result: int, now_s: float,
                 result_param2: int = 0, state: Hashable = None) -> None:
        """Store the answer given to ``cmd`` (the frame ``heard``), just executed;
        ``state``: the vehicle's state it left."""
        log = self._senders.get(heard.sender)
        if log is None:
            return
        self._executions += 1
        answer = (int(result), int(result_param2))
        log.answers[cmd.command] = _Answer(cmd.identity(), answer[0], answer[1], now_s,
                                           cmd.confirmation, heard.count, self._executions,
                                           state)
        self._note(log, heard, answer)

    @staticmethod
    def _note(log: _SenderLog, heard: Heard, answer: tuple[int, int]) -> None:
        slot = log.slots.get(heard.seq)
        if slot is not None and slot.count == heard.count:
            slot.answer = answer


def command_ack(cmd: Command, result: int, result_param2: int = 0, progress: int = 0) -> MAVLinkMessage:
    """COMMAND_ACK answering ``cmd``, addressed to its sender.

    Parameters
    ----------
    cmd : Command
        The command being answered.
    result : int
        MAV_RESULT.
    result_param2 : int
        Extra result information (command specific).
    progress : int
        Progress percentage for MAV_RESULT_IN_PROGRESS (255 = unknown).
    """
    return mavlink.MAVLink_command_ack_message(
        command=cmd.command,
        result=result,
        progress=progress,
        result_param2=result_param2,
        target_system=cmd.source_system,
        target_component=cmd.source_component,
    )
