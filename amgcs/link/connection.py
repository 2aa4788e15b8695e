"""The ground station's link to vehicles: a MAVLink connection by URL and what it hears.

:class:`Link` opens a connection by URL (pymavlink's ``mavutil`` spelling:
``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``, a serial device
``/dev/ttyUSB0`` or ``/dev/ttyUSB0,57600`` or ``serial:/dev/ttyUSB0:57600``), speaks
MAVLink 2 (pymavlink's ``all`` dialect, as the vehicle), sends a GCS HEARTBEAT at
1 Hz (MAV_TYPE_GCS, system 255 by default), waits for the heartbeat of the vehicle
(the chosen system id, or the first one heard), keeps a
:class:`~amgcs.telemetry.VehicleState` of every vehicle it hears (:class:`~amgcs.telemetry.Fleet`),
collects the target's STATUSTEXTs so that a refusal carries the vehicle's reason, and can
record every frame to a ``.tlog`` (:mod:`amgcs.link.tlog`). The protocols over it --
commands, missions, parameters -- are :mod:`amgcs.link.commands`, :mod:`amgcs.link.missions`
and :mod:`amgcs.link.params`; :class:`amgcs.link.Client` is a link with all three.

Single-threaded: everything happens inside :meth:`Link.pump`, which reads the link for a
while, processes every message (state, tlog, listeners) and sends the GCS heartbeat when it
is due. Errors a user can cause raise a :class:`~amgcs.link.errors.GcsError` subclass with a
one-line message.
"""

from __future__ import annotations

import contextlib
import os
import re
import time
from collections.abc import Callable
from typing import Any

from amgcs.link import shared_port
from amgcs.link.errors import ConnectionFailed, LinkLost, NoHeartbeat
from amgcs.link.mav import mavutil
from amgcs.link.tlog import TlogWriter
from amgcs.telemetry import Fleet, StatusTextJoiner, VehicleState, is_vehicle_heartbeat, whole_texts
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.signing import SigningState

__all__ = ["DEFAULT_URL", "GCS_COMPID", "GCS_SYSID", "Link", "check_url"]

DEFAULT_URL = "udpin:127.0.0.1:14550"
GCS_SYSID = 255
GCS_COMPID = 190
_SCHEMES = ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:", "serial:")
_NO_STATE = VehicleState()


def check_url(url: str) -> str:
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


#: messages read between two looks at the clock while input keeps coming (a vehicle at a
#: high --speedup on a loaded machine sends faster than a pump reads: it must still end)
PUMP_BURST = 64
#: how long past its deadline a wait for an answer reads on while input keeps coming (the
#: answer may be behind the telemetry), at least; then it gives up like a plain pump, so a
#: flood cannot hold a command's retries, a transfer's re-requests or a heartbeat wait for
#: ever (``status --sysid 7 --timeout 2`` ran 120 s between two vehicles in CI)
ANSWER_GRACE_S = 2.0


class Link:
    """A MAVLink link to one vehicle (and whatever else it hears).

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
        Record every received frame there (:class:`~amgcs.link.tlog.TlogWriter`).
    clock : callable
        Monotonic wall clock (seconds).
    signing_key : bytes, optional
        MAVLink 2 signing key (32 bytes): what we send is signed, and only correctly
        signed messages are accepted (see docs/signing.md); None: no signing.
    fleet : Fleet, optional
        Where the vehicles heard are kept (give several links one fleet to follow the
        vehicles of all of them; a vehicle heard on two of them is folded in twice); default
        a new one.

    Attributes
    ----------
    state : VehicleState
        The vehicle as seen from here, updated by every message from it.
    fleet : Fleet
        Every vehicle heard on the link (the target among them).
    tlog : TlogWriter or None
        Where received frames are recorded (``tlog.frames`` counts them).
    systems : dict of int to float
        Vehicles heard (system id -> wall time of their last heartbeat).
    listeners : list of callable
        Called with every received message (after the state update).
    on_note : callable
        Called with a line of information for the user (e.g. several vehicles).
    retry_s : float or None
        Re-send timer of the mission, command and parameter exchanges (wall seconds);
        None: their defaults (:data:`amgcs.link.mission_transfer.TIMEOUT_S` for missions,
        :data:`amgcs.link.commands.COMMAND_RETRY_S`, :data:`amgcs.link.params.PARAM_RETRY_S`).
    retries : int or None
        Re-sends of one message before giving up; None: their defaults
        (:data:`amgcs.link.mission_transfer.MAX_RETRIES`, :data:`amgcs.link.commands.COMMAND_RETRIES`,
        :data:`amgcs.link.params.PARAM_RETRIES`).
    """

    retry_s: float | None = None
    retries: int | None = None

    def __init__(self, url: str = DEFAULT_URL, sysid: int | None = None, timeout_s: float = 10.0,
                 source_system: int = GCS_SYSID, source_component: int = GCS_COMPID,
                 tlog: str | os.PathLike[str] | None = None,
                 clock: Callable[[], float] = time.monotonic, signing_key: bytes | None = None,
                 fleet: Fleet | None = None) -> None:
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
        self.fleet = Fleet() if fleet is None else fleet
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
    def __enter__(self) -> Link:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self, wait: bool = True) -> Link:
        """Open the link and wait for the vehicle's heartbeat (``wait=False``: do not wait;
        the first vehicle heard later becomes the target).

        Raises
        ------
        ConnectionFailed, NoHeartbeat
        """
        device = check_url(self.url)
        address = shared_port.listen_address(self.url)
        if address is not None and shared_port.held_by_another(*address):
            self.on_note(f"warning: another program already listens on UDP {address[0]}:{address[1]}; "
                         f"each datagram from the vehicle reaches only one of you: {shared_port.ADVICE}")
        try:
            self.conn = mavutil.mavlink_connection(
                device, source_system=self.source_system, source_component=self.source_component,
                dialect="all", autoreconnect=False, retries=1, robust_parsing=True)
        except (OSError, ValueError) as exc:
            raise ConnectionFailed(f"cannot open {self.url}: {os_reason(exc)}") from None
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
        if wait:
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
        if self.target_system is not None and src == self.target_system and msg.get_type() == "STATUSTEXT":
                self.texts.append((self.now(), int(msg.severity), self.state.texts[-1].text))
        for listener in self.listeners:
            listener(msg)

    def _heartbeat_if_due(self) -> None:
        now = self.now()
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + 1.0
            self.send(mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3))

    def send(self, msg: Any) -> None:
        """Send one message now."""
        try:
            self.conn.mav.send(msg)
        except OSError as exc:
            raise LinkLost(f"{self.url}: cannot send: {os_reason(exc)}") from None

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

        Without ``until`` the pump ends at its deadline even while input keeps coming (it
        looks at the clock every :data:`PUMP_BURST` messages); waiting for an answer, it reads
        on while input keeps coming, since the answer may be in what is queued, for at most
        ``max(timeout_s, ANSWER_GRACE_S)`` past its deadline.
        """
        deadline = self.now() + max(0.0, timeout_s)
        last_look = deadline if until is None else deadline + max(timeout_s, ANSWER_GRACE_S)
        while True:
            self._heartbeat_if_due()
            read = 0
            while True:
                try:
                    msg = self.conn.recv_msg()
                except (OSError, ConnectionError) as exc:
                    raise LinkLost(f"{self.url}: link lost: {os_reason(exc)}") from None
                if msg is None:
                    break
                kind = msg.get_type()
                if kind != "BAD_DATA" and not kind.startswith("UNKNOWN"):
                    for handed in self._process(msg):
                        if until is not None and until(handed):
                            return handed
                read += 1
                if read % PUMP_BURST == 0:  # input faster than we read: the GCS heartbeat on
                    self._heartbeat_if_due()  # time, and a plain pump ends at its deadline (a
                    if self.now() >= last_look:  # wait for an answer reads on a while: the
                        return None  # answer may be in what is queued)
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


def os_reason(exc: BaseException) -> str:
    """An OS error's reason in lower case (or the exception's text)."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror.lower()
    return str(exc) or type(exc).__name__
