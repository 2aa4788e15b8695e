"""MAVLink 2 message signing without I/O: the key file, the shared signing state, the policy.

https://mavlink.io/en/guide/message_signing.html — a signed frame carries a link id, a
48-bit timestamp (10 µs units since 2015-01-01 GMT) and the first 48 bits of
``SHA-256(key + frame up to the timestamp)``.

- :func:`read_key` reads ``--signing-key FILE`` for ``amsim`` and ``amgcs`` alike.
- :class:`SigningState` is the key, our timestamp, the last timestamp of every stream
  ``(link id, system, component)`` and the counters, shared by every codec of a process,
  so a frame replayed from another socket or link is still a replay.
- :func:`unsigned_allowed` is the vehicle's rule for unsigned messages while signing is on
  (docs/signing.md): read-only requests only; everything else is rejected and counted.

No pymavlink here (:mod:`amsim.mavlink.dialect` owns it).

Examples
--------
>>> state = SigningState(bytes(range(32)), clock=lambda: 1.7e9)
>>> state.active, state.next_timestamp() < state.next_timestamp()
(True, True)
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable
from pathlib import Path

from amsim.mavlink.dialect import mavlink

__all__ = [
    "EPOCH_UNIX_S",
    "REPLAY_WINDOW",
    "SigningKeyError",
    "SigningState",
    "key_from_text",
    "read_key",
    "unsigned_allowed",
]

EPOCH_UNIX_S = 1420070400
"""2015-01-01 00:00:00 GMT, the zero of signing timestamps."""
TICKS_PER_S = 100_000
REPLAY_WINDOW = 60 * TICKS_PER_S
"""A signed frame more than one minute older than our timestamp is rejected (the spec's 6,000,000)."""
SIGNATURE_BLOCK_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN
_HEADER_AND_CRC_LEN = mavlink.HEADER_LEN_V2 + 2
WARNING_INTERVAL_S = 10.0

# read-only requests an unsigned peer may still make while signing is on: they change
# nothing on the vehicle (telemetry itself is broadcast and needs no request)
UNSIGNED_MESSAGES = frozenset({
    "RADIO_STATUS",  # as the spec suggests, for telemetry radios
    "TIMESYNC",
    "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ",
    "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST",
})
# read-only commands (COMMAND_LONG / COMMAND_INT)
UNSIGNED_COMMANDS = frozenset({
    mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, mavlink.MAV_CMD_REQUEST_MESSAGE,
    mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
})


class SigningKeyError(Exception):
    """The key file cannot be used; the message is one line for the user."""


def key_from_text(text: str) -> bytes:
    """The 32-byte key of a passphrase or of 64 hex digits.

    A passphrase becomes the SHA-256 of its stripped UTF-8, as MAVProxy's
    ``signing setup PASSPHRASE`` makes it.

    Raises
    ------
    SigningKeyError
        For empty text.

    Examples
    --------
    >>> key_from_text("00" * 31 + "ff")[-1]
    255
    >>> key_from_text("secret\\n").hex()[:8]
    '2bb80d53'
    """
    stripped = text.strip()
    if not stripped:
        raise SigningKeyError("the signing key is empty")
    if len(stripped) == 64:
        try:
            return bytes.fromhex(stripped)
        except ValueError:
            pass
    return hashlib.sha256(stripped.encode("utf-8")).digest()


def read_key(path: str | Path) -> bytes:
    """Read a signing key file: 32 raw bytes, 64 hex digits, or a passphrase.

    Raises
    ------
    SigningKeyError
        Missing, unreadable or empty file, text that is not UTF-8, or the all-zero key
        (which SETUP_SIGNING uses to mean "signing off").
    """
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise SigningKeyError(f"signing key {name}: no such file") from None
    except IsADirectoryError:
        raise SigningKeyError(f"signing key {name}: is a directory") from None
    except OSError as exc:
        raise SigningKeyError(f"signing key {name}: cannot read: {exc.strerror or exc}") from None
    if len(data) == 32:
        key = data
    else:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise SigningKeyError(f"signing key {name}: neither 32 bytes, 64 hex digits nor UTF-8 "
                                  "text") from None
        try:
            key = key_from_text(text)
        except SigningKeyError:
            raise SigningKeyError(f"signing key {name}: the file is empty") from None
    if not any(key):
        raise SigningKeyError(f"signing key {name}: the all-zero key means 'signing off'")
    return key


def wall_timestamp(unix_s: float) -> int:
    """Signing timestamp (10 µs units since 2015) of a UNIX time."""
    return max(0, int((unix_s - EPOCH_UNIX_S) * TICKS_PER_S))


def unsigned_allowed(kind: str, command: int | None = None) -> bool:
    """Whether the vehicle acts on an unsigned ``kind`` message while signing is on.

    Parameters
    ----------
    kind : str
        Message type name.
    command : int, optional
        MAV_CMD of a COMMAND_LONG / COMMAND_INT.
    """
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        return command in UNSIGNED_COMMANDS
    return kind in UNSIGNED_MESSAGES


class SigningState:
    """Signing key, timestamps and counters shared by every codec of one process.

    Parameters
    ----------
    key : bytes, optional
        32-byte secret; None: signing off (frames are neither signed nor checked).
    clock : callable
        UNIX wall time in seconds (timestamps follow the wall clock, never sim time).

    Attributes
    ----------
    timestamp : int
        The newest timestamp used or accepted (10 µs units since 2015).
    streams : dict
        Last accepted timestamp of each ``(link id, system, component)``.
    bad_signatures, replays, unsigned_rejected, setup_refused : int
        Frames dropped for a wrong signature; correctly signed frames with an old
        timestamp; unsigned messages the vehicle refused to act on; SETUP_SIGNING refused.
    """

    def __init__(self, key: bytes | None = None, clock: Callable[[], float] = time.time) -> None:
        if key is not None and len(key) != 32:
            raise ValueError("a signing key is 32 bytes")
        self.key = key
        self._clock = clock
        self.timestamp = wall_timestamp(clock())
        self.streams: dict[tuple[int, int, int], int] = {}
        self.bad_signatures = 0
        self.replays = 0
        self.unsigned_rejected = 0
        self.setup_refused = 0
        self._warned_total = 0
        self._warned_at = -math.inf

    @property
    def active(self) -> bool:
        """Whether signing is on."""
        return self.key is not None

    @property
    def rejected(self) -> int:
        """Every message rejected for want of a good signature."""
        return self.bad_signatures + self.replays + self.unsigned_rejected + self.setup_refused

    def now(self) -> int:
        """Our current timestamp: the wall clock, never behind one already used or accepted."""
        self.timestamp = max(self.timestamp, wall_timestamp(self._clock()))
        return self.timestamp

    def next_timestamp(self) -> int:
        """Timestamp for the next outgoing frame: strictly increasing, at least the wall clock."""
        self.timestamp = max(self.timestamp + 1, wall_timestamp(self._clock()))
        return self.timestamp

    def set_key(self, key: bytes | None, initial_timestamp: int = 0) -> None:
        """Install a key (None or all zeros: signing off) and advance to ``initial_timestamp``."""
        self.key = key if key is not None and any(key) else None
        self.timestamp = max(self.timestamp, int(initial_timestamp))

    def sign(self, frame_with_link_and_timestamp: bytes) -> bytes:
        """The 6-byte signature of a frame that ends with its link id and timestamp."""
        assert self.key is not None
        return hashlib.sha256(self.key + frame_with_link_and_timestamp).digest()[:6]

    def check(self, frame: bytes, src_system: int, src_component: int) -> str | None:
        """Check a signed frame as the spec says; None when it is accepted.

        The signature is checked first, and a stream's timestamp moves only for a
        correctly signed frame (pymavlink 2.4's own check moves it before, so one forged
        frame with a far-future timestamp would lock the stream out).

        Returns
        -------
        str or None
            ``"bad signature"`` or ``"replay"`` (counted), or None.
        """
        if self.key is None:
            return None
        if len(frame) < SIGNATURE_BLOCK_LEN + _HEADER_AND_CRC_LEN or self.sign(frame[:-6]) != frame[-6:]:
            self.bad_signatures += 1
            return "bad signature"
        link_id = frame[-13]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, src_system, src_component)
        last = self.streams.get(stream)
        if (last is not None and stamp <= last) or stamp + REPLAY_WINDOW < self.now():
            self.replays += 1
            return "replay"
        self.streams[stream] = stamp
        self.timestamp = max(self.timestamp, stamp)
        return None

    def warning(self, now_s: float) -> str | None:
        """A STATUSTEXT about new rejections, at most once per 10 s of ``now_s`` (wall seconds)."""
        new = self.rejected - self._warned_total
        if new <= 0 or now_s - self._warned_at < WARNING_INTERVAL_S:
            return None
        self._warned_total, self._warned_at = self.rejected, now_s
        return f"Rejected {new} unsigned/badly signed messages"

    def describe(self) -> str:
        """Counters for the end-of-run summary."""
        return (f"signing {'on' if self.active else 'off'}: rejected {self.unsigned_rejected} unsigned, "
                f"{self.bad_signatures} badly signed, {self.replays} replayed, "
                f"{self.setup_refused} SETUP_SIGNING")
