"""COMMAND_LONG / COMMAND_INT normalisation, retransmission dedup, COMMAND_ACK.

https://mavlink.io/en/services/command.html — a GCS that gets no COMMAND_ACK
sends the command again with ``confirmation`` incremented.  The vehicle must not
execute it twice: :class:`CommandDedup` answers such a repeat with the result
of the first execution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from amsim.mavlink.dialect import MAVLinkMessage, mavlink

__all__ = ["Command", "CommandDedup", "command_ack"]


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
    link_seq : int or None
        MAVLink sequence number of the frame, when known: a datagram the link repeated
        carries the same one (not part of :meth:`identity`).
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
    link_seq: int | None = None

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


@dataclass(frozen=True)
class _Answer:
    result: int
    result_param2: int
    time_s: float
    confirmation: int = 0
    link_seq: int | None = None


class CommandDedup:
    """Remembers recent command results to answer retransmissions.

    Parameters
    ----------
    window_s : float
        How long a result is reused for a repeat.
    """

    def __init__(self, window_s: float = 3.0) -> None:
        self.window_s = window_s
        self._answers: dict[tuple[object, ...], _Answer] = {}

    def lookup(self, cmd: Command, now_s: float) -> tuple[int, int] | None:
        """Previous ``(result, result_param2)`` when ``cmd`` is a retransmission.

        A command equal to one executed within the window is a repeat when it carries a
        higher ``confirmation`` (a retransmission), the same MAVLink sequence number (the
        link delivered the datagram twice), or a lower confirmation and an earlier sequence
        number (the original, overtaken by its retransmission on a reordering link).  A
        fresh send of the same COMMAND_LONG (confirmation not higher, later sequence number)
        is executed again.  COMMAND_INT has no ``confirmation``: its retransmission is an
        identical message, so an identical COMMAND_INT within the window is a repeat.

        Returns
        -------
        tuple or None
            The earlier answer, or None: execute the command.
        """
        self._expire(now_s)
        answer = self._answers.get(cmd.identity())
        if answer is None:
            return None
        earlier = False
        if cmd.link_seq is not None and answer.link_seq is not None:
            if cmd.link_seq == answer.link_seq:
                return answer.result, answer.result_param2  # the link repeated the datagram
            earlier = (cmd.link_seq - answer.link_seq) % 256 >= 128  # sent before it
        if cmd.is_int:
            return answer.result, answer.result_param2  # no confirmation: identical is a repeat
        if cmd.confirmation > answer.confirmation or (cmd.confirmation < answer.confirmation
                                                      and earlier):
            return answer.result, answer.result_param2
        return None

    def remember(self, cmd: Command, result: int, now_s: float, result_param2: int = 0) -> None:
        """Store the answer given to ``cmd``."""
        self._answers[cmd.identity()] = _Answer(int(result), int(result_param2), now_s,
                                                cmd.confirmation, cmd.link_seq)

    def _expire(self, now_s: float) -> None:
        stale = [k for k, a in self._answers.items() if now_s - a.time_s > self.window_s]
        for key in stale:
            del self._answers[key]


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
