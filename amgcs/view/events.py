"""Failures and manual-input periods, read from a vehicle's STATUSTEXTs. No Rerun here.

The vehicle (or anything else on the link: failure injection, manual control) announces
them in STATUSTEXT with a fixed prefix, so that any ground station shows them and the
view can mark them on the timeline (``docs/viewer.md``, "Events")::

    Failure: <what>               a failure of <what> begins (e.g. "Failure: gps off")
    Failure: <what> cleared       it ends (also "... ended", "... recovered", "... ok")
    Failure: <part> failed (<kind>): <reaction>   the vehicle's own form (docs/failures.md)
    Failure: <part> cleared                        ends it
    Manual: <anything>            manual input begins (the vehicle: "Manual: sticks in
                                  control", "Manual: input regained")
    Manual: off                   it ends: any of the words off, ended, stopped, lost,
                                  released, timeout (the vehicle: "Manual: input lost: …")

The prefixes are matched case-insensitively; the text after the prefix, without the ending
word and before `` failed`` or a colon, names the failure (``gps off`` and ``gps off cleared``
are the same failure, so are ``GPS failed (off): landing`` and ``GPS cleared``). A failure
that ends without having begun ends nothing. :class:`EventState` keeps what is active.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

__all__ = ["FAILURE_PREFIX", "MANUAL_PREFIX", "Event", "EventKind", "EventState", "parse_event"]

FAILURE_PREFIX = "Failure:"
MANUAL_PREFIX = "Manual:"
_FAILURE_ENDS = ("cleared", "ended", "recovered", "ok")
_MANUAL_ENDS = ("off", "ended", "stopped", "lost", "released", "timeout")


class EventKind(enum.Enum):
    """What a marked STATUSTEXT is about."""

    FAILURE = "failure"
    MANUAL = "manual"


@dataclass(frozen=True)
class Event:
    """One marked STATUSTEXT: its kind, whether it begins (True) or ends the period, and
    what it names (a failure's subject; empty for manual input)."""

    kind: EventKind
    begins: bool
    subject: str
    text: str


def _split_end(rest: str, ends: tuple[str, ...]) -> tuple[str, bool]:
    """``rest`` without its ending word, and whether it had one."""
    words = rest.split()
    if words and words[-1].lower().strip(".!") in ends:
        return " ".join(words[:-1]), True
    return rest, False


def _failed_part(subject: str) -> str:
    """The failed part a failure text names: ``rotor A`` of the vehicle's ``rotor A failed
    (off): cannot hold attitude`` (the text before `` failed`` or a colon), so that its
    ``rotor A cleared`` ends it."""
    return subject.split(" failed", 1)[0].split(":", 1)[0].strip()


def _manual_ended(rest: str) -> bool:
    """Manual input ends on any ending word (``input lost: no input for 2 s, sticks
    centred``)."""
    return any(w.lower().strip(".,:!") in _MANUAL_ENDS for w in rest.split())


def parse_event(text: str) -> Event | None:
    """The event a STATUSTEXT announces, or None when it has neither prefix."""
    stripped = text.strip()
    low = stripped.lower()
    for prefix, kind, ends in ((FAILURE_PREFIX, EventKind.FAILURE, _FAILURE_ENDS),
                               (MANUAL_PREFIX, EventKind.MANUAL, _MANUAL_ENDS)):
        if low.startswith(prefix.lower()):
            rest = stripped[len(prefix):].strip()
            if kind is EventKind.MANUAL:
                return Event(kind, not _manual_ended(rest), "", stripped)
            subject, ended = _split_end(rest, ends)
            return Event(kind, not ended, _failed_part(subject).lower(), stripped)
    return None


@dataclass
class EventState:
    """The failures active and whether manual input is, as the events so far say."""

    failures: set[str] = field(default_factory=set)
    manual: bool = False

    def values(self) -> tuple[float, float]:
        """The marker series' values: (number of active failures, manual input 0/1)."""
        return float(len(self.failures)), float(self.manual)

    def apply(self, event: Event) -> bool:
        """Fold ``event`` in; whether the values changed."""
        before = self.values()
        if event.kind is EventKind.MANUAL:
            self.manual = event.begins
        elif event.begins:
            self.failures.add(event.subject)
        else:
            self.failures.discard(event.subject)
        return self.values() != before
