"""MAVLink FTP (FILE_TRANSFER_PROTOCOL), read-only, without I/O on the link.

The vehicle's files as a small read-only tree::

    /                      D logs
    /logs/                 F 00000001.BIN, …, F LASTLOG.TXT  (the onboard logs)
    @PARAM/param.pck       every parameter, ArduPilot's packed format (not listed)

:class:`FtpServer` answers each request (the 12-byte header + data of the FTP spec,
https://mavlink.io/en/services/ftp.html) and streams BurstReadFile from :meth:`tick`
within a budget (packets per wall second, a cap per call).

- Sessions are chosen by the client (ArduPilot's scheme, which MAVProxy uses; a PX4-style
  client that sends session 0 gets session 0), at most :data:`MAX_SESSIONS` per vehicle; an
  idle one is reused after :data:`SESSION_IDLE_S`, else NAK NoSessionsAvailable.
- Every reply has seq = request seq + 1; a request that comes again with the same seq
  (its reply was lost) gets the same reply again, without doing it twice.
- Supported: None, TerminateSession, ResetSessions, ListDirectory, OpenFileRO, ReadFile,
  BurstReadFile, CalcFileCRC32 (ArduPilot's and PX4's CRC32: zero seed, no final xor).
  Every write (CreateFile, WriteFile, RemoveFile, CreateDirectory, RemoveDirectory,
  OpenFileWO, TruncateFile, Rename) is answered NAK FileProtected; any other opcode NAK
  UnknownCommand: never silence.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum

from amsim.mavlink.dialect import MAVLinkMessage, mavlink
from amsim.onboard_log.folder import LogFolder

M = mavlink
HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst_complete, pad, offset
MAX_DATA = 239
MAX_SESSIONS = 5
SESSION_IDLE_S = 3.0  # an idle session may be taken over (ArduPilot: 3 s)
SESSION_KILL_S = 20.0  # an idle session is closed (ArduPilot: 20 s)
BURST_PACKETS = 2000  # packets of one burst, then burst_complete (ArduPilot's)
RATE_PACKETS_S = 1000.0  # burst packets per wall second (239 kB/s)
MAX_PER_TICK = 32
PARAM_PCK = "@PARAM/param.pck"


class Op(IntEnum):
    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class Err(IntEnum):
    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


WRITE_OPS = frozenset({Op.CREATE_FILE, Op.WRITE_FILE, Op.REMOVE_FILE, Op.CREATE_DIRECTORY,
                       Op.REMOVE_DIRECTORY, Op.OPEN_FILE_WO, Op.TRUNCATE_FILE, Op.RENAME})


@dataclass(frozen=True)
class Packet:
    """One FTP payload (header fields and data)."""

    seq: int
    session: int
    opcode: int
    req_opcode: int = 0
    offset: int = 0
    data: bytes = b""
    burst_complete: bool = False

    @classmethod
    def parse(cls, payload: bytes) -> Packet:
        seq, session, opcode, size, req, burst, _pad, offset = HEADER.unpack_from(payload.ljust(12, b"\0"))
        return cls(seq, session, opcode, req, offset, bytes(payload[12:12 + min(size, MAX_DATA)]),
                   bool(burst))

    def pack(self) -> bytes:
        head = HEADER.pack(self.seq & 0xFFFF, self.session, self.opcode, len(self.data),
                           self.req_opcode, int(self.burst_complete), 0, self.offset & 0xFFFFFFFF)
        return (head + self.data).ljust(12 + MAX_DATA, b"\0")


def ardupilot_crc32(data: bytes, crc: int = 0) -> int:
    """ArduPilot's and PX4's ``crc_crc32`` (reflected CRC32 table, seed 0, no final xor)."""
    return zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF


@dataclass
class _Session:
    key: tuple
    last_s: float
    content: Callable[[int, int], bytes] | None = None  # read(offset, n) of the open file
    size: int = 0
    last_request: tuple[int, int] | None = None  # (seq, opcode) of the last request answered
    last_reply: bytes | None = None
    burst: tuple[int, int, int, int] | None = None  # (next seq, offset, chunk, packets left)


@dataclass
class _Node:
    """A file of the tree: its size and a reader, or a folder's entries."""

    size: int = 0
    read: Callable[[int, int], bytes] | None = None
    entries: list[str] = field(default_factory=list)  # 'F<name>\t<size>' / 'D<name>'


class FtpServer:
    """Read-only MAVLink FTP over a vehicle's log folder (and its parameters).

    Parameters
    ----------
    folder : LogFolder
        Served as ``/logs``.
    system_id : int
        This vehicle.
    param_pack : callable, optional
        The bytes of ``@PARAM/param.pck`` now, given whether the defaults were asked for
        (``?withdefaults=1``); None: not served (NAK FileNotFound).
    before_read : callable
        Called before a log is opened (flush the one being written).
    """

    def __init__(self, folder: LogFolder, system_id: int = 1,
                 param_pack: Callable[[bool], bytes] | None = None,
                 before_read: Callable[[], None] = lambda: None,
                 rate_packets_s: float = RATE_PACKETS_S, max_per_tick: int = MAX_PER_TICK) -> None:
        self.folder = folder
        self.system_id = system_id
        self._param_pack = param_pack
        self._before_read = before_read
        self.rate_packets_s = rate_packets_s
        self.max_per_tick = max_per_tick
        self._sessions: dict[tuple, _Session] = {}
        self._tokens = float(max_per_tick)
        self._last_tick_s: float | None = None
        self.naks: dict[int, int] = {}  # error code -> count (for tests and the summary)

    # ------------------------------------------------------------------ the tree
    def _lookup(self, path: str) -> _Node | None:
        p, _, query = path.partition("?")
        p = p.strip().rstrip("/")
        if p in ("", "/", "."):
            return _Node(entries=["Dlogs"])
        if p == PARAM_PCK and self._param_pack is not None:
            data = self._param_pack("withdefaults=1" in query)
            return _Node(len(data), lambda o, n: data[o:o + n])
        p = p.lstrip("/")
        if p == "logs":
            files = [f"F{f.path.name}\t{f.size}" for f in self.folder.logs()]
            lastlog = self.folder.path / "LASTLOG.TXT"
            if lastlog.is_file():
                files.append(f"FLASTLOG.TXT\t{lastlog.stat().st_size}")
            return _Node(entries=files)
        if p.startswith("logs/") and "/" not in p[5:] and p[5:] not in ("", ".", ".."):
            f = self.folder.path / p[5:]
            if not f.is_file():
                return None
            self._before_read()
            return _Node(f.stat().st_size, _file_reader(f))
        return None

    # ------------------------------------------------------------------ inbound
    def handle(self, msg: MAVLinkMessage, peer: object, now_s: float) -> list[MAVLinkMessage]:
        """Answer one FILE_TRANSFER_PROTOCOL message from link peer ``peer``."""
        if msg.target_system not in (0, self.system_id) or msg.target_component not in (0, 1):
            return []
        req = Packet.parse(bytes(msg.payload))
        if req.opcode in (Op.ACK, Op.NAK):
            return []  # replies are not requests
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        self._expire(now_s)
        if req.opcode == Op.RESET_SESSIONS:
            for key in [k for k in self._sessions if k[:2] == (peer, src)]:
                del self._sessions[key]
            return [self._reply(msg, _ack(req))]
        session = self._session((peer, src, req.session), now_s)
        if session is None:
            return [self._reply(msg, self._nak(req, Err.NO_SESSIONS_AVAILABLE))]
        session.last_s = now_s
        if session.last_request == (req.seq, req.opcode) and session.last_reply is not None \
                and req.opcode != Op.BURST_READ_FILE:
            return [self._reply(msg, None, session.last_reply)]  # a re-sent request
        reply = self._dispatch(req, session, src)
        session.last_request = (req.seq, req.opcode)
        if reply is None:  # a burst: tick sends it
            session.last_reply = None
            return []
        session.last_reply = reply.pack()
        return [self._reply(msg, None, session.last_reply)]

    def _session(self, key: tuple, now_s: float) -> _Session | None:
        s = self._sessions.get(key)
        if s is not None:
            return s
        if len(self._sessions) >= MAX_SESSIONS:
            idle = min(self._sessions.values(), key=lambda x: x.last_s)
            if now_s - idle.last_s < SESSION_IDLE_S:
                return None
            del self._sessions[idle.key]
        s = self._sessions[key] = _Session(key, now_s)
        return s

    def _expire(self, now_s: float) -> None:
        for key in [k for k, s in self._sessions.items() if now_s - s.last_s > SESSION_KILL_S]:
            del self._sessions[key]

    def _dispatch(self, req: Packet, s: _Session, src: tuple) -> Packet | None:
        op = req.opcode
        if op == Op.NONE:
            return _ack(req)
        if op == Op.TERMINATE_SESSION:
            s.content, s.burst = None, None
            return _ack(req)
        if op in WRITE_OPS:
            return self._nak(req, Err.FILE_PROTECTED)
        handler = {Op.LIST_DIRECTORY: self._list, Op.OPEN_FILE_RO: self._open,
                   Op.READ_FILE: self._read, Op.BURST_READ_FILE: self._burst,
                   Op.CALC_FILE_CRC32: self._crc}.get(op)
        if handler is None:
            return self._nak(req, Err.UNKNOWN_COMMAND)
        return handler(req, s)

    def _nak(self, req: Packet, err: Err) -> Packet:
        self.naks[int(err)] = self.naks.get(int(err), 0) + 1
        return Packet(req.seq + 1, req.session, Op.NAK, req.opcode, req.offset, bytes((err,)))

    @staticmethod
    def _path(req: Packet) -> str | None:
        name = req.data.split(b"\0", 1)[0]
        if not name:
            return None
        return name.decode("ascii", "replace")

    def _list(self, req: Packet, s: _Session) -> Packet:
        path = self._path(req)
        if path is None:
            return self._nak(req, Err.INVALID_DATA_SIZE)
        node = self._lookup(path)
        if node is None or node.read is not None:
            return self._nak(req, Err.FILE_NOT_FOUND)
        data = b""
        for entry in node.entries[req.offset:]:
            item = entry.encode("ascii", "replace") + b"\0"
            if len(data) + len(item) > MAX_DATA:
                break
            data += item
        if not data:
            return self._nak(req, Err.EOF)
        return Packet(req.seq + 1, req.session, Op.ACK, req.opcode, req.offset, data)

    def _open(self, req: Packet, s: _Session) -> Packet:
        path = self._path(req)
        if path is None:
            return self._nak(req, Err.INVALID_DATA_SIZE)
        if s.content is not None:
            return self._nak(req, Err.FAIL)  # one open file per session
        node = self._lookup(path)
        if node is None:
            return self._nak(req, Err.FILE_NOT_FOUND)
        if node.read is None:
            return self._nak(req, Err.FAIL)  # a folder
        s.content, s.size = node.read, node.size
        return Packet(req.seq + 1, req.session, Op.ACK, req.opcode, 0,
                      struct.pack("<I", node.size))

    def _read(self, req: Packet, s: _Session) -> Packet:
        if s.content is None:
            return self._nak(req, Err.INVALID_SESSION)
        n = _size(req) or MAX_DATA
        data = s.content(req.offset, n) if req.offset < s.size else b""
        if not data:
            return self._nak(req, Err.EOF)
        return Packet(req.seq + 1, req.session, Op.ACK, req.opcode, req.offset, data)

    def _burst(self, req: Packet, s: _Session) -> Packet | None:
        if s.content is None:
            return self._nak(req, Err.INVALID_SESSION)
        if req.offset >= s.size:
            return self._nak(req, Err.EOF)
        chunk = _size(req) or MAX_DATA
        s.burst = (req.seq + 1, req.offset, chunk, BURST_PACKETS)
        return None

    def _crc(self, req: Packet, s: _Session) -> Packet:
        path = self._path(req)
        if path is None:
            return self._nak(req, Err.INVALID_DATA_SIZE)
        node = self._lookup(path)
        if node is None or node.read is None:
            return self._nak(req, Err.FILE_NOT_FOUND)
        crc, ofs = 0, 0
        while ofs < node.size:
            block = node.read(ofs, 65536)
            if not block:
                break
            crc = ardupilot_crc32(block, crc)
            ofs += len(block)
        return Packet(req.seq + 1, req.session, Op.ACK, req.opcode, 0, struct.pack("<I", crc))

    # ----------------------------------------------------------------- outbound
    @property
    def idle(self) -> bool:
        """Whether :meth:`tick` has nothing to do until a message comes (no session, a full
        budget: ticks skipped meanwhile change nothing)."""
        return not self._sessions and self._tokens == self.max_per_tick

    def tick(self, now_s: float) -> list[MAVLinkMessage]:
        """The burst packets the budget allows now."""
        if not self._sessions and self._tokens == self.max_per_tick:
            self._last_tick_s = now_s  # (a full budget stays full: what the update gives)
            return []
        if self._last_tick_s is not None:
            self._tokens = min(float(self.max_per_tick),
                               self._tokens + max(0.0, now_s - self._last_tick_s) * self.rate_packets_s)
        self._last_tick_s = now_s
        out: list[MAVLinkMessage] = []
        for s in list(self._sessions.values()):
            while s.burst is not None and self._tokens >= 1.0:
                out.append(self._burst_packet(s, now_s))
                self._tokens -= 1.0
        return out

    def _burst_packet(self, s: _Session, now_s: float) -> MAVLinkMessage:
        assert s.burst is not None and s.content is not None
        seq, ofs, chunk, left = s.burst
        _peer, (sysid, compid), session = s.key
        s.last_s = now_s
        data = s.content(ofs, chunk) if ofs < s.size else b""
        if not data:
            s.burst = None
            pkt = Packet(seq, session, Op.NAK, Op.BURST_READ_FILE, ofs, bytes((Err.EOF,)))
        else:
            # a short chunk is the end of the file: burst complete, then NAK EOF (as ArduPilot)
            done = len(data) < chunk or left <= 1
            pkt = Packet(seq, session, Op.ACK, Op.BURST_READ_FILE, ofs, data, burst_complete=done)
            s.burst = None if left <= 1 else (seq + 1, ofs + len(data), chunk, left - 1)
        return M.MAVLink_file_transfer_protocol_message(0, sysid, compid, pkt.pack())

    @staticmethod
    def _reply(msg: MAVLinkMessage, pkt: Packet | None, raw: bytes | None = None) -> MAVLinkMessage:
        payload = raw if raw is not None else pkt.pack()  # type: ignore[union-attr]
        return M.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(),
                                                        msg.get_srcComponent(), payload)


PCK_MAGIC, PCK_MAGIC_DEFAULTS = 0x671B, 0x671C
_PCK_INT32, _PCK_FLOAT = 3, 4


def param_pack(values: dict[str, float], defaults: dict[str, float] | None = None,
               ints: frozenset[str] = frozenset()) -> bytes:
    """``@PARAM/param.pck``: every parameter in ArduPilot's packed format (names sorted,
    each stored as the length it shares with the previous name plus the rest; REAL32, or
    INT32 for the names in ``ints``, as PARAM_VALUE sends them). With ``defaults``
    (``?withdefaults=1``) a parameter whose
    value differs from its default carries the default too."""
    out = bytearray(struct.pack("<HHH", PCK_MAGIC if defaults is None else PCK_MAGIC_DEFAULTS,
                                len(values), len(values)))
    last = b""
    for name in sorted(values):
        raw = name.encode("ascii")[:16]
        common = 0
        while common < min(len(raw) - 1, len(last), 15) and raw[common] == last[common]:
            common += 1
        suffix = raw[common:]
        value = float(values[name])
        default = None if defaults is None else defaults.get(name, value)
        flags = 1 if default is not None and default != value else 0
        kind, fmt = (_PCK_INT32, "<i") if name in ints else (_PCK_FLOAT, "<f")
        out += bytes((kind | (flags << 4), ((len(suffix) - 1) << 4) | common)) + suffix
        out += struct.pack(fmt, round(value) if kind == _PCK_INT32 else value)
        if flags:
            d = float(default)  # type: ignore[arg-type]
            out += struct.pack(fmt, round(d) if kind == _PCK_INT32 else d)
        last = raw
    return bytes(out)


def _ack(req: Packet) -> Packet:
    return Packet(req.seq + 1, req.session, Op.ACK, req.opcode, req.offset)


def _size(req: Packet) -> int:
    """The size field of a read request, at most :data:`MAX_DATA` (a read request carries no
    data: its ``data`` is the zeros of its size field's length, as parsed)."""
    return len(req.data)


def _file_reader(path) -> Callable[[int, int], bytes]:
    def read(offset: int, n: int) -> bytes:
        try:
            with open(path, "rb") as f:
                f.seek(offset)
                return f.read(n)
        except OSError:
            return b""
    return read
