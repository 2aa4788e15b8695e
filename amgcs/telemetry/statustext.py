"""Long STATUSTEXTs: the chunks of one text joined again (MAVLink 2 ``id``, ``chunk_seq``)."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

from amsim.mavlink.dialect import STATUSTEXT_LEN, enum_name, mavlink

__all__ = ["SEVERITIES", "StatusText", "StatusTextJoiner", "text_of", "whole_texts"]

#: MAV_SEVERITY names, by value (EMERGENCY .. DEBUG).
SEVERITIES: tuple[str, ...] = tuple(str(enum_name("MAV_SEVERITY", v)) for v in
                                    range(mavlink.MAV_SEVERITY_EMERGENCY, mavlink.MAV_SEVERITY_DEBUG + 1))
_LOST = "..."  # stands for lost chunks in a text handed on incomplete
_KEEP_DONE = 64  # texts remembered after they were handed on (to drop repeated chunks)


def text_of(value: Any) -> str:
    """A MAVLink ``char[]`` field as text (bytes decoded, cut at the first NUL)."""
    if isinstance(value, bytes):
        value = value.decode("ascii", errors="replace")
    return str(value).split("\x00", 1)[0]


@dataclass(frozen=True)
class StatusText:
    """One STATUSTEXT: vehicle time (s, None if unknown), severity, text."""

    time_s: float | None
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        """``WARNING``, ``INFO``, ..."""
        return SEVERITIES[self.severity] if 0 <= self.severity < len(SEVERITIES) else str(self.severity)


class StatusTextJoiner:
    """Joins the chunks of long STATUSTEXTs (MAVLink 2 ``id``, ``chunk_seq``) into whole texts.

    https://mavlink.io/en/messages/common.html#STATUSTEXT: ``id`` 0 is a whole text; a
    longer text comes as chunks of 50 characters sharing a non-zero ``id``, ``chunk_seq``
    from 0, the last one shorter than 50 (a NUL ends it). A text is handed on when its last
    chunk and every chunk before it have arrived. A sender's text that lost chunks is handed
    on with ``...`` where they were missing once another of its texts arrives (a sender
    sends a text's chunks one after the other), or when more than ``max_pending``
    texts wait. A chunk equal to one of a text already handed on (the link repeated it) is
    dropped; another text under a used ``id`` (the vehicle restarted) is not.
    """

    def __init__(self, max_pending: int = 16) -> None:
        self.max_pending = max_pending
        # (sysid, compid, id) -> severity and the chunks received (chunk_seq -> text)
        self._pending: dict[tuple[int, int, int], tuple[int, dict[int, str]]] = {}
        self._done: dict[tuple[int, int, int], dict[int, str]] = {}  # texts handed on lately

    def feed(self, msg: Any) -> list[tuple[int, str]]:
        """One STATUSTEXT in; the ``(severity, text)`` complete now, oldest first."""
        severity, text = int(msg.severity), text_of(msg.text)
        text_id = int(getattr(msg, "id", 0) or 0)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        key = (*src, text_id)
        seq = int(getattr(msg, "chunk_seq", 0) or 0)
        if text_id and self._done.get(key, {}).get(seq) == text:
            return []  # a chunk the link repeated, of a text already handed on
        out = [self._joined(k, complete=False) for k in list(self._pending)
               if k[:2] == src and k != key]
        if text_id == 0:
            return [*out, (severity, text)]
        chunks = self._pending.setdefault(key, (severity, {}))[1]
        chunks[seq] = text
        last = [seq for seq, chunk in chunks.items() if len(chunk) < STATUSTEXT_LEN]
        if last and all(seq in chunks for seq in range(min(last))):
            out.append(self._joined(key, complete=True))
        while len(self._pending) > self.max_pending:
            out.append(self._joined(next(iter(self._pending)), complete=False))
        return out

    def _joined(self, key: tuple[int, int, int], complete: bool) -> tuple[int, str]:
        severity, chunks = self._pending.pop(key)
        self._done[key] = chunks
        while len(self._done) > _KEEP_DONE:
            del self._done[next(iter(self._done))]
        ends = [seq for seq, chunk in chunks.items() if len(chunk) < STATUSTEXT_LEN]
        end = min(ends) if ends else max(chunks)
        parts = [chunks.get(seq, _LOST) for seq in range(end + 1)]
        if not complete and not ends:
            parts.append(_LOST)
        return severity, "".join(parts)


def whole_texts(msg: Any, joiner: StatusTextJoiner) -> list[Any]:
    """``[msg]``; for a STATUSTEXT, a copy of it for each text it completes (none while
    chunks are missing), carrying the whole text (see :class:`StatusTextJoiner`)."""
    if msg.get_type() != "STATUSTEXT":
        return [msg]
    out = []
    for severity, text in joiner.feed(msg):
        whole = copy.copy(msg)
        whole.severity, whole.text, whole.chunk_seq = severity, text, 0
        out.append(whole)
    return out
