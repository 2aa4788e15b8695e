"""The ground station's link to one vehicle: the one amgcs module that imports pymavlink.

:class:`Client` opens a connection by URL (pymavlink's ``mavutil`` spelling:
``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``, a serial device
``/dev/ttyUSB0`` or ``/dev/ttyUSB0,57600`` or ``serial:/dev/ttyUSB0:57600``), speaks
MAVLink 2 (pymavlink's ``all`` dialect, as the vehicle), sends a GCS HEARTBEAT at
1 Hz (MAV_TYPE_GCS, system 255 by default), waits for the heartbeat of the vehicle
(the chosen system id, or the first one heard), keeps a :class:`~amgcs.telemetry.VehicleState`
of it, collects its STATUSTEXTs so that a refusal carries the vehicle's reason, and
offers commands (with retries until COMMAND_ACK), the mission protocol (through the
state machines of :mod:`amgcs.mission_transfer`) and the parameter protocol.

Single-threaded: everything happens inside :meth:`Client.pump`, which reads the link
for a while, processes every message (state, tlog, listeners) and sends the GCS
heartbeat when it is due.

Telemetry logs: :class:`TlogWriter` writes pymavlink's ``.tlog`` format (each frame
prefixed by an 8-byte big-endian microsecond UNIX timestamp), readable by
``mavlogdump.py``; :func:`iter_tlog` reads one back.

Errors a user can cause raise a :class:`GcsError` subclass with a one-line message.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import re
import struct
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

mavutil.set_dialect("all")
from pymavlink.dialects.v20 import all as mavlink  # noqa: E402

from amgcs import mission_transfer as mt  # noqa: E402
from amgcs import shared_port  # noqa: E402
from amgcs.missions import MissionPlan  # noqa: E402
from amgcs.telemetry import (  # noqa: E402
    Fleet,
    StatusTextJoiner,
    VehicleState,
    is_vehicle_heartbeat,
    whole_texts,
)
from amsim.geofence import fence_from_items  # noqa: E402
from amsim.mavlink.mission_items import MissionItem  # noqa: E402
from amsim.mavlink.modes import Mode  # noqa: E402
from amsim.mavlink.signing import SigningState  # noqa: E402

__all__ = [
    "COMMAND_RETRIES",
    "COMMAND_RETRY_S",
    "DEFAULT_URL",
    "PARAM_RETRIES",
    "PARAM_RETRY_S",
    "Client",
    "CommandRefused",
    "CommandTimeout",
    "ConnectionFailed",
    "GcsError",
    "LinkLost",
    "MissionRejected",
    "MissionTimeout",
    "NoHeartbeat",
    "ParamError",
    "TlogError",
    "TlogWriter",
    "UnknownMode",
    "iter_tlog",
    "message_dict",
    "mode_by_name",
    "result_name",
]

DEFAULT_URL = "udpin:127.0.0.1:14550"
COMMAND_RETRY_S = 1.0  # wait for a COMMAND_ACK before re-sending (confirmation + 1)
COMMAND_RETRIES = 6  # re-sends of a command: 7 tries in all
PARAM_RETRY_S = 1.0  # wait for a PARAM_VALUE before re-sending
PARAM_RETRIES = 3  # re-sends of a parameter read or write
GCS_SYSID = 255
GCS_COMPID = 190
MAV_TYPE_GCS = mavlink.MAV_TYPE_GCS
FORCE_MAGIC = 21196
_SCHEMES = ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:", "serial:")
_NO_STATE = VehicleState()
_RESULTS = {
    mavlink.MAV_RESULT_ACCEPTED: "ACCEPTED",
    mavlink.MAV_RESULT_TEMPORARILY_REJECTED: "TEMPORARILY_REJECTED",
    mavlink.MAV_RESULT_DENIED: "DENIED",
    mavlink.MAV_RESULT_UNSUPPORTED: "UNSUPPORTED",
    mavlink.MAV_RESULT_FAILED: "FAILED",
    mavlink.MAV_RESULT_IN_PROGRESS: "IN_PROGRESS",
    6: "CANCELLED",
}


# --------------------------------------------------------------------------- errors


class GcsError(Exception):
    """Something a user can cause went wrong; ``str(err)`` is one line for them."""


class ConnectionFailed(GcsError):  # noqa: N818 (named after what happened)
    """The link cannot be opened (bad URL, port in use, nobody listening)."""


class NoHeartbeat(GcsError):  # noqa: N818 (named after what happened)
    """No heartbeat from the vehicle in time."""


class LinkLost(GcsError):  # noqa: N818 (named after what happened)
    """The vehicle stopped talking."""


class UnknownMode(GcsError):  # noqa: N818 (named after what happened)
    """A mode name the vehicle does not have."""


class CommandTimeout(GcsError):  # noqa: N818 (named after what happened)
    """No COMMAND_ACK after every retry."""


class CommandRefused(GcsError):  # noqa: N818 (named after what happened)
    """The vehicle answered a command with something other than ACCEPTED.

    Attributes
    ----------
    what : str
        The command, in words.
    result : int
        MAV_RESULT.
    reason : str
        The vehicle's STATUSTEXT about it ('' when it said nothing).
    """

    def __init__(self, what: str, result: int, reason: str = "") -> None:
        self.what, self.result, self.reason = what, int(result), reason
        text = f"{what} refused by the vehicle ({result_name(result)})"
        super().__init__(f"{text}: {reason}" if reason else text)


class MissionRejected(GcsError):  # noqa: N818 (named after what happened)
    """The vehicle refused a mission transfer.

    Attributes
    ----------
    item : int or None
        seq of the item concerned (as the vehicle numbers them, from 0).
    result : int or None
        MAV_MISSION_RESULT.
    reason : str
        The vehicle's words.
    """

    def __init__(self, what: str, item: int | None, result: int | None, reason: str) -> None:
        self.item, self.result, self.reason = item, result, reason
        failure = mt.Failure("rejected", result, item, reason)
        super().__init__(f"{what} rejected: {failure}")


class MissionTimeout(GcsError):  # noqa: N818 (named after what happened)
    """A mission transfer got no answer after every retry."""


class ParamError(GcsError):
    """A parameter is unknown, or the vehicle refused its new value."""


class TlogError(GcsError):
    """A telemetry log cannot be written or read."""


def result_name(result: int) -> str:
    """MAV_RESULT name of a number."""
    return _RESULTS.get(int(result), f"result {int(result)}")


def mode_by_name(name: str) -> Mode:
    """The vehicle mode called ``name`` (case-insensitive).

    Raises
    ------
    UnknownMode
        Naming the valid modes.
    """
    mode = Mode.from_name(name)
    if mode is None:
        raise UnknownMode(f"unknown mode {name!r}; valid modes: {', '.join(m.name for m in Mode)}")
    return mode


def message_dict(msg: Any) -> dict[str, Any]:
    """``msg.to_dict()`` plus ``_sysid`` and ``_compid`` (what the live view takes)."""
    out = msg.to_dict()
    out["_sysid"] = msg.get_srcSystem()
    out["_compid"] = msg.get_srcComponent()
    return out


# --------------------------------------------------------------------------- tlog


class TlogWriter:
    """Write received frames as a pymavlink ``.tlog``.

    Each record is an 8-byte big-endian UNIX time in microseconds followed by the
    raw MAVLink frame, as MAVProxy and QGC write them.
    """

    def __init__(self, path: str | os.PathLike[str], clock: Callable[[], float] = time.time) -> None:
        self.path = Path(path)
        self._clock = clock
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115 (closed by close())
        except OSError as exc:
            raise TlogError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        self.frames = 0

    def write(self, msg: Any, when_s: float | None = None) -> None:
        """Append one message (its bytes exactly as received)."""
        usec = int((self._clock() if when_s is None else when_s) * 1e6)
        self._file.write(struct.pack(">Q", usec) + bytes(msg.get_msgbuf()))
        self.frames += 1

    def close(self) -> None:
        """Flush and close."""
        if not self._file.closed:
            self._file.close()


def iter_tlog(path: str | os.PathLike[str]) -> Iterator[Any]:
    """Messages of a ``.tlog`` in order; each has ``_timestamp`` (UNIX seconds).

    Raises
    ------
    TlogError
        If the file cannot be read or holds no MAVLink frame.
    """
    name = os.fspath(path)
    if not os.path.isfile(name):
        raise TlogError(f"{name}: no such file")
    try:
        log = mavutil.mavlogfile(name, robust_parsing=True)
    except OSError as exc:
        raise TlogError(f"{name}: cannot read: {exc.strerror or exc}") from None
    count = 0
    try:
        while True:
            try:
                msg = log.recv_msg()
            except (struct.error, ValueError, IndexError, mavlink.MAVError):
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            count += 1
            yield msg
    finally:
        log.close()
    if count == 0:
        raise TlogError(f"{name}: no MAVLink messages in this file (not a .tlog?)")


# --------------------------------------------------------------------------- the client


def _check_url(url: str) -> str:
    """The device string for mavutil; ConnectionFailed for a URL it cannot use."""
    if url.startswith("serial:"):
        rest = url[len("serial:"):]
        dev, _, baud = rest.rpartition(":") if re.search(r":\d+$", rest) else (rest, "", "")
        return f"{dev},{baud}" if baud else dev
    if url.startswith(_SCHEMES):
        host_port = url.split(":", 1)[1]
        if not re.fullmatch(r"[^:]*:\d{1,5}", host_port):
            raise ConnectionFailed(f"bad connection URL {url!r}: expected SCHEME:HOST:PORT")
        return url
    if url.startswith("/") or url.upper().startswith("COM"):
        return url
    raise ConnectionFailed(
        f"bad connection URL {url!r}: use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
        "or a serial device (/dev/ttyUSB0,57600)"
    )


@dataclass(frozen=True)
class ParamValue:
    """A parameter as the vehicle reported it."""

    name: str
    value: float
    index: int
    count: int


class Client:
    """A MAVLink link to one vehicle.

    Parameters
    ----------
    url : str
        Connection URL (see the module doc); default ``udpin:127.0.0.1:14550``.
    sysid : int, optional
        The vehicle to talk to; default the first one whose heartbeat arrives.
    timeout_s : float
        How long to wait for the vehicle's heartbeat, and for each answer.
    source_system, source_component : int
        Our ids (default 255/190, a GCS).
    tlog : path, optional
        Record every received frame there.
    clock : callable
        Monotonic wall clock (seconds).
    signing_key : bytes, optional
        MAVLink 2 signing key (32 bytes): what we send is signed, and only correctly
        signed messages are accepted (see docs/signing.md); None: no signing.

    Attributes
    ----------
    state : VehicleState
        The vehicle as seen from here, updated by every message from it.
    systems : dict of int to float
        Vehicles heard (system id -> wall time of their last heartbeat).
    listeners : list of callable
        Called with every received message (after the state update).
    on_note : callable
        Called with a line of information for the user (e.g. several vehicles).
    retry_s : float or None
        Re-send timer of the mission, command and parameter exchanges (wall seconds);
        None: their defaults (:data:`amgcs.mission_transfer.TIMEOUT_S` for missions,
        :data:`COMMAND_RETRY_S`, :data:`PARAM_RETRY_S`).
    retries : int or None
        Re-sends of one message before giving up; None: their defaults
        (:data:`amgcs.mission_transfer.MAX_RETRIES`, :data:`COMMAND_RETRIES`,
        :data:`PARAM_RETRIES`).
    """

    retry_s: float | None = None
    retries: int | None = None

    def __init__(self, url: str = DEFAULT_URL, sysid: int | None = None, timeout_s: float = 10.0,
                 source_system: int = GCS_SYSID, source_component: int = GCS_COMPID,
                 tlog: str | os.PathLike[str] | None = None,
                 clock: Callable[[], float] = time.monotonic, signing_key: bytes | None = None) -> None:
        self.url = url
        self.signing = None if signing_key is None else SigningState(signing_key)
        self.unsigned_in = 0  # unsigned frames dropped (with a key)
        self.vehicle_signs = False  # the vehicle's frames carry signatures
        self._sig_checked = False
        self.wanted_sysid = sysid
        self.timeout_s = float(timeout_s)
        self.source_system = source_system
        self.source_component = source_component
        self._clock = clock
        self._tlog_path = tlog
        self.tlog: TlogWriter | None = None
        self.conn: Any = None
        self.target_system: int | None = None
        self.target_component = 1
        self.fleet = Fleet()
        self.systems: dict[int, float] = {}
        self.listeners: list[Callable[[Any], None]] = []
        self.on_note: Callable[[str], None] = lambda _text: None
        self.texts: list[tuple[float, int, str]] = []  # (wall time, severity, text) from the vehicle
        self._texts_in = StatusTextJoiner()  # chunks of long STATUSTEXTs -> whole texts
        self.last_vehicle_message_s: float | None = None
        self._next_heartbeat_s = 0.0
        self._noted_others: set[int] = set()

    @property
    def state(self) -> VehicleState:
        """The vehicle we talk to, as seen from here (empty before it is heard)."""
        return self.fleet.get(self.target_system) or _NO_STATE

    # ------------------------------------------------------------ lifecycle
    def __enter__(self) -> Client:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> Client:
        """Open the link and wait for the vehicle's heartbeat.

        Raises
        ------
        ConnectionFailed, NoHeartbeat
        """
        device = _check_url(self.url)
        address = shared_port.listen_address(self.url)
        if address is not None and shared_port.held_by_another(*address):
            self.on_note(f"warning: another program already listens on UDP {address[0]}:{address[1]}; "
                         f"each datagram from the vehicle reaches only one of you: {shared_port.ADVICE}")
        try:
            self.conn = mavutil.mavlink_connection(
                device, source_system=self.source_system, source_component=self.source_component,
                dialect="all", autoreconnect=False, retries=1, robust_parsing=True)
        except (OSError, ValueError) as exc:
            raise ConnectionFailed(f"cannot open {self.url}: {_os_reason(exc)}") from None
        except Exception as exc:  # pymavlink raises bare Exceptions for serial ports
            raise ConnectionFailed(f"cannot open {self.url}: {exc}") from None
        if isinstance(self.conn, mavutil.mavtcp):
            # pymavlink prints and spins on a closed TCP link; make it an error instead
            def closed() -> None:
                raise ConnectionError("connection closed by the vehicle")

            self.conn.handle_eof = closed
            self.conn.handle_disconnect = closed
        if self.signing is not None:
            self._setup_signing()
        if self._tlog_path is not None:
            self.tlog = TlogWriter(self._tlog_path)
        self.wait_heartbeat()
        return self

    def _setup_signing(self) -> None:
        """Sign what we send; accept only frames signed with our key (the spec's checks)."""
        assert self.signing is not None
        mav = self.conn.mav
        self.conn.setup_signing(self.signing.key, sign_outgoing=True,
                                allow_unsigned_callback=self._unsigned_frame)

        def check(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
            # pymavlink's own check moves a stream's timestamp before checking the signature
            self._sig_checked = True
            ok = self.signing.check(bytes(msgbuf), src_system, src_component) is None
            if ok:
                mav.signing.timestamp = max(mav.signing.timestamp, self.signing.timestamp)
            return ok

        mav.check_signature = check

    def _unsigned_frame(self, _mav: Any, _msg_id: int) -> bool:
        if not self._sig_checked:
            self.unsigned_in += 1
        self._sig_checked = False
        return False

    def signing_hint(self) -> str:
        """Why the vehicle may be ignoring us or we it, as signing goes ('' when not that)."""
        if self.signing is None:
            if self.vehicle_signs:
                return (" (the vehicle signs its messages: it ignores unsigned commands and writes; "
                        "give --signing-key FILE)")
            return ""
        if self.signing.bad_signatures:
            return " (messages arrive signed with another key: wrong --signing-key?)"
        if self.unsigned_in:
            return " (the vehicle's messages are unsigned: is signing off on the vehicle?)"
        return ""

    def close(self) -> None:
        """Close the link and the tlog."""
        if self.conn is not None:
            with contextlib.suppress(OSError):
                self.conn.close()
            self.conn = None
        if self.tlog is not None:
            self.tlog.close()

    def now(self) -> float:
        """The wall clock used for timeouts."""
        return self._clock()

    # ------------------------------------------------------------ receiving
    def _process(self, msg: Any) -> list[Any]:
        """Record ``msg`` and hand it on; a STATUSTEXT chunk only as part of its whole text.

        Returns the messages handed on: ``msg``, or for a STATUSTEXT copies of it, one per
        text it completes (none while chunks are missing), each carrying the whole text.
        """
        if self.tlog is not None:
            self.tlog.write(msg)
        out = whole_texts(msg, self._texts_in)
        for handed in out:
            self._dispatch(handed)
        return out

    def _dispatch(self, msg: Any) -> None:
        src = msg.get_srcSystem()
        if is_vehicle_heartbeat(msg):
            first = src not in self.systems
            self.systems[src] = self.now()
            if self.target_system is None and self.wanted_sysid in (None, src):
                self.target_system = src
                self.target_component = msg.get_srcComponent()
            elif first and self.target_system is not None and src != self.target_system \
                    and src not in self._noted_others:
                self._noted_others.add(src)
                self.on_note(f"several vehicles heard (systems {', '.join(map(str, sorted(self.systems)))}); "
                             f"talking to system {self.target_system} (choose with --sysid)")
        if self.target_system is not None and src == self.target_system:
            self.last_vehicle_message_s = self.now()
            header = getattr(msg, "_header", None)
            if header is not None and header.incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED:
                self.vehicle_signs = True
        self.fleet.feed(msg)
        if self.target_system is not None and src == self.target_system:
            if msg.get_type() == "STATUSTEXT":
                self.texts.append((self.now(), int(msg.severity), self.state.texts[-1].text))
        for listener in self.listeners:
            listener(msg)

    def _heartbeat_if_due(self) -> None:
        now = self.now()
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + 1.0
            self.send(mavlink.MAVLink_heartbeat_message(
                MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3))

    def send(self, msg: Any) -> None:
        """Send one message now."""
        try:
            self.conn.mav.send(msg)
        except OSError as exc:
            raise LinkLost(f"{self.url}: cannot send: {_os_reason(exc)}") from None

    def pump(self, timeout_s: float, until: Callable[[Any], bool] | None = None) -> Any:
        """Receive and process messages for up to ``timeout_s`` seconds.

        Parameters
        ----------
        timeout_s : float
            Longest wait.
        until : callable, optional
            Called with every message; the pump returns as soon as it returns True.

        Returns
        -------
        message or None
            The message ``until`` accepted, or None.
        """
        deadline = self.now() + max(0.0, timeout_s)
        while True:
            self._heartbeat_if_due()
            while True:
                try:
                    msg = self.conn.recv_msg()
                except (OSError, ConnectionError) as exc:
                    raise LinkLost(f"{self.url}: link lost: {_os_reason(exc)}") from None
                if msg is None:
                    break
                if msg.get_type() in ("BAD_DATA", "UNKNOWN"):
                    continue
                for handed in self._process(msg):
                    if until is not None and until(handed):
                        return handed
            remaining = deadline - self.now()
            if remaining <= 0:
                return None
            self.conn.select(max(0.0, min(remaining, self._next_heartbeat_s - self.now(), 0.2)))

    def from_vehicle(self, msg: Any) -> bool:
        """True when ``msg`` comes from the vehicle we talk to."""
        return self.target_system is not None and msg.get_srcSystem() == self.target_system

    def wait_for(self, predicate: Callable[[Any], bool], timeout_s: float | None = None) -> Any:
        """The next message from the vehicle for which ``predicate`` is true, or None on timeout."""
        return self.pump(self.timeout_s if timeout_s is None else timeout_s,
                         lambda m: self.from_vehicle(m) and predicate(m))

    def wait_heartbeat(self) -> None:
        """Wait for the vehicle's heartbeat (``timeout_s``).

        Raises
        ------
        NoHeartbeat
        """
        if self.target_system is None:
            self.pump(self.timeout_s, lambda m: self.target_system is not None
                      and self.from_vehicle(m) and m.get_type() == "HEARTBEAT")
        if self.target_system is None:
            if self.wanted_sysid is not None and self.systems:
                heard = ", ".join(map(str, sorted(self.systems)))
                raise NoHeartbeat(f"no heartbeat from system {self.wanted_sysid} on {self.url} within "
                                  f"{self.timeout_s:g} s (heard systems {heard})")
            raise NoHeartbeat(f"no heartbeat on {self.url} within {self.timeout_s:g} s "
                              + (self.signing_hint().strip() or shared_port.hint(self.url).strip()
                                 or "(is the vehicle running and sending there?)"))

    def check_alive(self, silence_s: float = 5.0) -> None:
        """Raise LinkLost when the vehicle has been silent for ``silence_s`` seconds."""
        last = self.last_vehicle_message_s
        if last is not None and self.now() - last > silence_s:
            raise LinkLost(f"vehicle {self.target_system} silent for {self.now() - last:.0f} s: link lost"
                           + shared_port.hint(self.url, maybe=True))

    def text_mark(self) -> int:
        """Marker for :meth:`texts_since`."""
        return len(self.texts)

    def texts_since(self, mark: int, max_severity: int = mavlink.MAV_SEVERITY_DEBUG) -> list[str]:
        """Texts of the STATUSTEXTs received after ``mark``, at most ``max_severity``."""
        return [t for _, sev, t in self.texts[mark:] if sev <= max_severity]

    def _reason(self, mark: int, wait_s: float = 1.0) -> str:
        """The vehicle's warning since ``mark``, waiting a moment for it."""
        warn = mavlink.MAV_SEVERITY_WARNING
        if not self.texts_since(mark, warn):
            self.pump(wait_s, lambda m: self.from_vehicle(m) and m.get_type() == "STATUSTEXT"
                      and m.severity <= warn)
        found = self.texts_since(mark, warn)
        return "; ".join(dict.fromkeys(found))

    # ------------------------------------------------------------ commands
    def command(self, command: int, params: Sequence[float], what: str, *, frame: int | None = None,
                ack_timeout_s: float | None = None, retries: int | None = None) -> int:
        """Send a command and wait for its COMMAND_ACK; re-send on silence.

        Parameters
        ----------
        command : int
            MAV_CMD.
        params : sequence of 7 float
            param1..param7 (for COMMAND_INT, param5/6 are degE7 integers).
        what : str
            The command in words, for errors.
        frame : int, optional
            Send as COMMAND_INT in this MAV_FRAME (else COMMAND_LONG).
        ack_timeout_s, retries : float, int, optional
            Wait per try and number of re-sends (default :attr:`retry_s` or
            :data:`COMMAND_RETRY_S`, and :attr:`retries` or :data:`COMMAND_RETRIES`).

        Returns
        -------
        int
            MAV_RESULT_ACCEPTED.

        Raises
        ------
        CommandRefused, CommandTimeout
        """
        if ack_timeout_s is None:
            ack_timeout_s = COMMAND_RETRY_S if self.retry_s is None else float(self.retry_s)
        if retries is None:
            retries = COMMAND_RETRIES if self.retries is None else int(self.retries)
        p = [float(v) for v in params]
        mark = self.text_mark()
        ts, tc = self.target_system, self.target_component
        ack = None
        for attempt in range(retries + 1):
            if frame is None:
                msg = mavlink.MAVLink_command_long_message(ts, tc, command, min(attempt, 255), *p)
            else:
                msg = mavlink.MAVLink_command_int_message(ts, tc, frame, command, 0, 0,
                                                          p[0], p[1], p[2], p[3],
                                                          int(p[4]), int(p[5]), p[6])
            self.send(msg)
            ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                                ack_timeout_s)
            if ack is not None:
                break
        if ack is None:
            raise CommandTimeout(f"{what}: no answer from the vehicle after {retries + 1} tries"
                                 + self.signing_hint())
        if ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
            ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command
                                and m.result != mavlink.MAV_RESULT_IN_PROGRESS)
            if ack is None:
                raise CommandTimeout(f"{what}: still in progress after {self.timeout_s:g} s")
        if ack.result != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandRefused(what, ack.result, self._reason(mark))
        return int(ack.result)

    def set_mode(self, name: str | Mode) -> Mode:
        """MAV_CMD_DO_SET_MODE with param1 = custom mode enabled, param2 = main, param3 = sub."""
        mode = name if isinstance(name, Mode) else mode_by_name(name)
        self.command(mavlink.MAV_CMD_DO_SET_MODE,
                     (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode.main, mode.sub, 0, 0, 0, 0),
                     f"mode {mode.name}")
        return mode

    def arm(self, force: bool = False) -> None:
        """Arm and wait until the heartbeat says armed."""
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1, FORCE_MAGIC if force else 0, 0, 0, 0, 0, 0),
                     "arm")
        self._wait_armed(True)

    def disarm(self, force: bool = False) -> None:
        """Disarm (``force``: even in the air) and wait until the heartbeat says so."""
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0, FORCE_MAGIC if force else 0, 0, 0, 0, 0, 0),
                     "disarm")
        self._wait_armed(False)

    def _wait_armed(self, armed: bool) -> None:
        # only a heartbeat sent after the COMMAND_ACK counts: the pump reads in order
        hb = self.wait_for(lambda m: m.get_type() == "HEARTBEAT"
                           and bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) == armed)
        if hb is None:
            word = "armed" if armed else "disarmed"
            raise CommandTimeout(f"the vehicle accepted but its heartbeat never showed it {word}")

    def takeoff(self, alt_m: float) -> None:
        """MAV_CMD_NAV_TAKEOFF to ``alt_m`` above the surface (param7)."""
        self.command(mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, math.nan, math.nan, alt_m),
                     f"takeoff to {alt_m:g} m")

    def land(self) -> None:
        """MAV_CMD_NAV_LAND here."""
        self.command(mavlink.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan, math.nan, math.nan, math.nan), "land")

    def rtl(self) -> None:
        """MAV_CMD_NAV_RETURN_TO_LAUNCH."""
        self.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0,) * 7, "return to launch")

    def hold(self) -> None:
        """Mode HOLD."""
        self.set_mode(Mode.HOLD)

    def goto(self, lat_deg: float, lon_deg: float, alt_m: float | None = None) -> None:
        """MAV_CMD_DO_REPOSITION as COMMAND_INT in GLOBAL_RELATIVE_ALT_INT (alt None: keep)."""
        alt = math.nan if alt_m is None else float(alt_m)
        self.command(mavlink.MAV_CMD_DO_REPOSITION,
                     (-1, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan,
                      round(lat_deg * 1e7), round(lon_deg * 1e7), alt),
                     f"go to {lat_deg:.7f}, {lon_deg:.7f}", frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)

    def mission_start(self, first: int = 0) -> None:
        """MAV_CMD_MISSION_START from item ``first``."""
        self.command(mavlink.MAV_CMD_MISSION_START, (first, 0, 0, 0, 0, 0, 0), "mission start")

    # ------------------------------------------------------------ missions
    def _encode(self, out: mt.Outgoing) -> Any:
        ts, tc = self.target_system, self.target_component
        if isinstance(out, mt.SendCount):
            return mavlink.MAVLink_mission_count_message(ts, tc, out.count, out.mission_type)
        if isinstance(out, mt.SendItem):
            it = out.item
            return mavlink.MAVLink_mission_item_int_message(
                ts, tc, out.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, out.mission_type)
        if isinstance(out, mt.SendRequestList):
            return mavlink.MAVLink_mission_request_list_message(ts, tc, out.mission_type)
        if isinstance(out, mt.SendRequest):
            return mavlink.MAVLink_mission_request_int_message(ts, tc, out.seq, out.mission_type)
        if isinstance(out, mt.SendAck):
            return mavlink.MAVLink_mission_ack_message(ts, tc, out.result, out.mission_type)
        if isinstance(out, mt.SendClearAll):
            return mavlink.MAVLink_mission_clear_all_message(ts, tc, out.mission_type)
        raise TypeError(f"not a mission message: {out!r}")

    def run_transfer(self, machine: Any, progress: Callable[[int, int], None] | None = None) -> Any:
        """Drive a :mod:`amgcs.mission_transfer` machine to its end over the link.

        Returns
        -------
        The machine (finished successfully).

        Raises
        ------
        MissionRejected, MissionTimeout
        """
        for out in machine.start(self.now()):
            self.send(self._encode(out))

        def on_message(msg: Any) -> bool:
            if self.from_vehicle(msg):
                for out in machine.handle(msg, self.now()):
                    self.send(self._encode(out))
            return machine.done

        while not machine.done:
            wait = max(0.0, min(machine.deadline() - self.now(), 0.25))
            self.pump(wait, on_message)
            for out in machine.tick(self.now()):
                self.send(self._encode(out))
            if progress is not None:
                total = machine.count if machine.count is not None else 0
                progress(machine.requested, total)
        if not machine.ok:
            failure = machine.failure
            kind = mt.MISSION_TYPES.get(machine.mission_type, str(machine.mission_type))
            verb = {"Upload": "upload", "Download": "download", "Clear": "clear"}[type(machine).__name__]
            what = f"{kind} {verb}"
            if failure.kind == "timeout":
                raise MissionTimeout(f"{what}: {failure.reason}{self.signing_hint()}")
            raise MissionRejected(what, failure.item, failure.result, failure.reason)
        return machine

    def upload_mission(self, plan: MissionPlan, progress: Callable[[int, int], None] | None = None) -> None:
        """Upload the plan's mission, and its fence and rally points when it has some."""
        self._upload(plan.items, mavlink.MAV_MISSION_TYPE_MISSION, progress)
        fence = plan.fence_mission_items()
        if fence:
            self._upload(fence, mavlink.MAV_MISSION_TYPE_FENCE)
        rally = plan.rally_mission_items()
        if rally:
            self._upload(rally, mavlink.MAV_MISSION_TYPE_RALLY)

    def _timing(self) -> dict[str, Any]:
        """Keyword arguments of a :mod:`amgcs.mission_transfer` machine: the re-send timing."""
        out: dict[str, Any] = {}
        if self.retry_s is not None:
            out["timeout_s"] = float(self.retry_s)
        if self.retries is not None:
            out["max_retries"] = int(self.retries)
        return out

    def _upload(self, items: Sequence[MissionItem], mission_type: int,
                progress: Callable[[int, int], None] | None = None, attempts: int = 3) -> None:
        """One list; an upload the vehicle cancelled (it lost our items) is started again."""
        for attempt in range(attempts):
            try:
                self.run_transfer(mt.Upload(items, mission_type, **self._timing()), progress)
                return
            except MissionRejected as exc:
                if exc.result != mavlink.MAV_MISSION_OPERATION_CANCELLED or attempt == attempts - 1:
                    raise
                self.on_note(f"the vehicle cancelled the upload (items lost); trying again ({attempt + 2} "
                             f"of {attempts})")

    def download_items(self, mission_type: int = 0,
                       progress: Callable[[int, int], None] | None = None) -> list[MissionItem]:
        """Download one list."""
        return list(self.run_transfer(mt.Download(mission_type, **self._timing()), progress).items)

    def download_mission(self, progress: Callable[[int, int], None] | None = None) -> MissionPlan:
        """Download mission, fence and rally points (fence/rally skipped if refused)."""
        items = self.download_items(mavlink.MAV_MISSION_TYPE_MISSION, progress)
        fence: tuple = ()
        rally: list[MissionItem] = []
        try:
            fence_items = self.download_items(mavlink.MAV_MISSION_TYPE_FENCE)
            fence = fence_from_items(fence_items)
            rally = self.download_items(mavlink.MAV_MISSION_TYPE_RALLY)
        except (MissionRejected, ValueError):
            pass
        home = self.state.home
        rally_points = tuple(dataclasses.replace(r, current=0) for r in rally)
        return MissionPlan(items=tuple(items), fence=fence, rally=rally_points,
                           planned_home=home)

    def clear_mission(self, mission_type: int = mavlink.MAV_MISSION_TYPE_ALL) -> None:
        """MISSION_CLEAR_ALL (default: mission, fence and rally)."""
        self.run_transfer(mt.Clear(mission_type, **self._timing()))

    # ------------------------------------------------------------ parameters
    @staticmethod
    def _param_value(msg: Any) -> ParamValue:
        name = msg.param_id
        if isinstance(name, bytes):
            name = name.decode("ascii", errors="replace")
        return ParamValue(name.split("\x00", 1)[0], float(msg.param_value), int(msg.param_index),
                          int(msg.param_count))

    def param_list(self, progress: Callable[[int, int], None] | None = None) -> dict[str, float]:
        """Every parameter (PARAM_REQUEST_LIST, then missing ones by index)."""
        ts, tc = self.target_system, self.target_component
        got: dict[int, ParamValue] = {}
        count: int | None = None

        def on_msg(m: Any) -> bool:
            nonlocal count
            if self.from_vehicle(m) and m.get_type() == "PARAM_VALUE":
                pv = self._param_value(m)
                count = pv.count
                if 0 <= pv.index < pv.count:
                    got[pv.index] = pv
                if progress is not None:
                    progress(len(got), count)
            return count is not None and len(got) >= count

        self.send(mavlink.MAVLink_param_request_list_message(ts, tc))
        deadline = self.now() + self.timeout_s
        while count is None or len(got) < count:
            before = len(got)
            self.pump(1.0 if self.retry_s is None else min(1.0, float(self.retry_s)), on_msg)
            if count is not None and len(got) >= count:
                break
            if self.now() > deadline:
                have = f"{len(got)} of {count}" if count is not None else "none"
                raise ParamError(f"parameter list incomplete after {self.timeout_s:g} s ({have} received)")
            if len(got) == before:
                if count is None:
                    self.send(mavlink.MAVLink_param_request_list_message(ts, tc))
                else:
                    for i in [i for i in range(count) if i not in got][:20]:
                        self.send(mavlink.MAVLink_param_request_read_message(ts, tc, b"", i))
            else:
                deadline = max(deadline, self.now() + self.timeout_s)
        return {got[i].name: got[i].value for i in sorted(got)}

    def _param_exchange(self, name: str, send: Callable[[], None], what: str) -> ParamValue:
        mark = self.text_mark()
        wait_s = PARAM_RETRY_S if self.retry_s is None else float(self.retry_s)
        for _attempt in range((PARAM_RETRIES if self.retries is None else int(self.retries)) + 1):
            send()
            m = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE"
                              and self._param_value(m).name == name, wait_s)
            if m is not None:
                return self._param_value(m)
            refused = [t for t in self.texts_since(mark) if name in t]
            if refused:
                raise ParamError(f"{what}: {refused[-1]}")
        raise ParamError(f"{what}: no answer from the vehicle"
                         + (self.signing_hint() or " (unknown parameter?)"))

    def param_get(self, name: str) -> float:
        """One parameter's value."""
        _check_param_name(name)
        ts, tc = self.target_system, self.target_component
        pv = self._param_exchange(
            name, lambda: self.send(mavlink.MAVLink_param_request_read_message(ts, tc, name.encode(), -1)),
            f"parameter {name}")
        return pv.value

    def param_set(self, name: str, value: float) -> float:
        """Set a parameter; return the value in force.

        Raises
        ------
        ParamError
            Unknown name, or the vehicle kept another value (with its reason).
        """
        _check_param_name(name)
        ts, tc = self.target_system, self.target_component
        mark = self.text_mark()
        pv = self._param_exchange(
            name, lambda: self.send(mavlink.MAVLink_param_set_message(
                ts, tc, name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32)),
            f"set {name}")
        if not _same_f32(pv.value, float(value)):
            reason = self._reason(mark, 0.5)
            raise ParamError(f"set {name} = {value:g} refused by the vehicle (kept {pv.value:g})"
                             + (f": {reason}" if reason else ""))
        return pv.value

    def param_storage(self, write: bool) -> None:
        """MAV_CMD_PREFLIGHT_STORAGE: write (save) or read (load) the vehicle's parameter file."""
        self.command(mavlink.MAV_CMD_PREFLIGHT_STORAGE, (1 if write else 0, 0, 0, 0, 0, 0, 0),
                     "parameter save" if write else "parameter load")


def _check_param_name(name: str) -> None:
    if not name or len(name) > 16 or not name.isascii():
        raise ParamError(f"parameter name {name!r} must be 1-16 ASCII characters")


def _same_f32(a: float, b: float) -> bool:
    fa, fb = (struct.unpack("<f", struct.pack("<f", v))[0] for v in (a, b))
    return fa == fb or abs(fa - fb) <= 1e-6 * max(1.0, abs(fb))


def _os_reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror.lower()
    return str(exc) or type(exc).__name__
