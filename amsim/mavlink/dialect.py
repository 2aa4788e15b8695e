"""The one module that imports pymavlink.

Uses the ``all`` dialect (MAVLink 2), which carries the standard-modes messages
AVAILABLE_MODES (435), CURRENT_MODE (436) and AVAILABLE_MODES_MONITOR (437).

Only pymavlink's public interface is used. Received bytes are framed here (start byte and
length) and every frame is decoded by pymavlink's ``MAVLink.decode`` (CRC, signature,
payload), so a rejected frame can be rescanned without touching the parser's private state.
Sending, :class:`Codec` packs generated messages itself from the dialect's field tables
(1.4 µs against 3.2 µs for ``msg.pack`` per telemetry message, byte for byte the same frame),
only on the pymavlink releases it was checked against (:data:`PACKER_CHECKED`, the bound in
``pyproject.toml``) and with pymavlink's C CRC; otherwise, and when signing, pymavlink packs.

Examples
--------
>>> from amsim.mavlink.dialect import Codec, mavlink
>>> gcs, vehicle = Codec(255, 190), Codec(1, 1)
>>> data = gcs.encode(mavlink.MAVLink_param_request_list_message(1, 1))
>>> [m.get_type() for m in vehicle.parse(data)]
['PARAM_REQUEST_LIST']
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import operator
import re
import struct
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import all as mavlink

if TYPE_CHECKING:  # the signing module imports this one
    from amsim.mavlink.signing import SigningState

__all__ = ["ARM_FORCE_MAGIC", "FAST_PACKER", "MAV_RESULT_CANCELLED", "STATUSTEXT_LEN", "Codec",
           "MAVLinkMessage", "ProtocolVersionMessage", "decode_param_value", "encode_int32",
           "encode_text", "enum_name", "mavlink", "roundtrip", "statustext_messages"]

MAVLinkMessage = mavlink.MAVLink_message
"""Base class of every decoded or built message."""

MSG_ID_PROTOCOL_VERSION = 300


class ProtocolVersionMessage(mavlink.MAVLink_message):
    """PROTOCOL_VERSION (300) of minimal.xml, which pymavlink 2.4.50's ``all`` dialect lacks.

    Laid out as the generated classes are (22-byte payload, CRC extra 217, as in the
    MAVLink C headers) and registered in the dialect's ``mavlink_map`` so it also parses.
    """

    id = MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ("version", "min_version", "max_version", "spec_version_hash",
                  "library_version_hash")
    ordered_fieldnames = fieldnames
    fieldtypes = ("uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t")
    fielddisplays_by_name: dict[str, str] = {}  # noqa: RUF012 (pymavlink's class layout)
    fieldenums_by_name: dict[str, str] = {}  # noqa: RUF012
    fieldunits_by_name: dict[str, str] = {}  # noqa: RUF012
    native_format = bytearray(b"<HHHBB")
    orders = (0, 1, 2, 3, 4)
    lengths = (1, 1, 1, 8, 8)
    array_lengths = (0, 0, 0, 8, 8)
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int,
                 spec_version_hash: Iterable[int], library_version_hash: Iterable[int]) -> None:
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = None
        self._instance_offset = -1
        self.version = version
        self.min_version = min_version
        self.max_version = max_version
        self.spec_version_hash = list(spec_version_hash)
        self.library_version_hash = list(library_version_hash)

    def pack(self, mav: mavlink.MAVLink, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self.unpacker.pack(
            self.version, self.min_version, self.max_version, *self.spec_version_hash,
            *self.library_version_hash), force_mavlink1=force_mavlink1)


mavlink.mavlink_map.setdefault(MSG_ID_PROTOCOL_VERSION, ProtocolVersionMessage)


# --- Names both sides use that pymavlink lacks, and its enums by value -----------------------

ARM_FORCE_MAGIC = 21196
"""``MAV_CMD_COMPONENT_ARM_DISARM`` param2 that skips the arming checks (ArduPilot's and
PX4's number, not a MAVLink enum entry): the vehicle honours it, ``amgcs arm --force`` sends it."""

MAV_RESULT_CANCELLED = 6
"""``MAV_RESULT_CANCELLED`` of common.xml, which pymavlink 2.4.50's ``all`` dialect lacks."""

_MISSING_ENTRIES: dict[tuple[str, int], str] = {("MAV_RESULT", MAV_RESULT_CANCELLED): "CANCELLED"}


@functools.cache
def _enum_prefix(enum: str) -> str:
    """What the names of ``enum``'s entries share, up to an underscore (``MAV_MISSION_`` for
    MAV_MISSION_RESULT, whose entries are ``MAV_MISSION_ACCEPTED``, ...)."""
    names = [e.name for e in mavlink.enums.get(enum, {}).values() if not e.name.endswith("_ENUM_END")]
    if not names:
        return ""
    first, last = min(names), max(names)
    end = next((i for i, (a, b) in enumerate(zip(first, last, strict=False)) if a != b), len(first))
    common = first[:end]
    return common[: common.rfind("_") + 1]


def enum_name(enum: str, value: int) -> str | None:
    """The name of ``value`` in pymavlink's enum ``enum``, without the prefix its entries share.

    Parameters
    ----------
    enum : str
        The enum's name in the dialect, e.g. ``"MAV_RESULT"``, ``"MAV_CMD"``, ``"MAV_FRAME"``.
    value : int
        The number.

    Returns
    -------
    str or None
        E.g. ``enum_name("MAV_RESULT", 2) == "DENIED"``, ``enum_name("MAV_MISSION_RESULT", 15) ==
        "OPERATION_CANCELLED"``, ``enum_name("MAV_CMD", 16) == "NAV_WAYPOINT"``; None for a value
        the enum has not.

    Examples
    --------
    >>> enum_name("MISSION_STATE", mavlink.MISSION_STATE_NOT_STARTED)
    'NOT_STARTED'
    """
    missing = _MISSING_ENTRIES.get((enum, int(value)))
    if missing is not None:
        return missing
    entry = mavlink.enums.get(enum, {}).get(int(value))
    if entry is None or entry.name.endswith("_ENUM_END"):
        return None
    return entry.name[len(_enum_prefix(enum)):]

_HEADER_V2 = struct.Struct("<BBBBBBBHB")
_HEADER_AFTER_STX = struct.Struct("<BBBBBBHB")  # the header without its start byte: what the CRC covers
_LINK_TIMESTAMP = struct.Struct("<BQ")


def _frame_of(kind: Any, args: tuple, mav: mavlink.MAVLink, flags: int) -> bytes:
    """Header, payload and CRC of ``(kind, args)`` with ``mav``'s ids and sequence number."""
    payload = kind.pack_payload(args)
    msg_id = kind.msg_id
    body = _HEADER_AFTER_STX.pack(len(payload), flags, 0, mav.seq, mav.srcSystem,
                                  mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16) + payload
    crc = _mcrf4xx(body + kind.crc_byte, 0xFFFF)
    return _STX_V2_BYTE + body + crc.to_bytes(2, "little")
_mcrf4xx = getattr(mavlink, "mcrf4xx", None)  # pymavlink's C CRC (fastcrc), when installed
_fast_fields: dict[type, Callable[[MAVLinkMessage], tuple] | None] = {}  # a cache per class

#: pymavlink releases whose generated classes the fast packer was checked against
#: (tests/test_mavlink_encode.py packs every message of the dialect both ways); pyproject.toml
#: bounds pymavlink to them. Outside, or without pymavlink's C CRC, frames are pymavlink's own.
PACKER_CHECKED = ((2, 4, 41), (2, 5, 0))  # [from, to)


def _pymavlink_version() -> tuple[int, ...]:
    try:
        text = importlib.metadata.version("pymavlink")
    except importlib.metadata.PackageNotFoundError:
        return ()
    return tuple(int(p) for p in re.findall(r"\d+", text)[:3])


FAST_PACKER = (_mcrf4xx is not None
               and PACKER_CHECKED[0] <= _pymavlink_version() < PACKER_CHECKED[1])
"""Whether :class:`Codec` packs generated messages itself (about twice as fast as
``msg.pack``, the same bytes) rather than through pymavlink's ``pack``."""


def _field_values(cls: type) -> Callable[[MAVLinkMessage], tuple] | None:
    """A function giving a generated message's values in the order its own ``pack`` hands
    them to ``unpacker.pack`` (wire order; char arrays as their raw bytes, other arrays
    element by element), or None for a class that packs itself otherwise (hand-written ones,
    like :class:`ProtocolVersionMessage`) and for every class when the fast packer is off
    (:data:`FAST_PACKER`). Built once per class from the dialect's own field tables."""
    if cls in _fast_fields:
        return _fast_fields[cls]
    fn = None
    if FAST_PACKER and getattr(cls.pack, "__module__", None) == mavlink.__name__ \
            and cls is not mavlink.MAVLink_message:
        fn = _values_getter(cls)
    _fast_fields[cls] = fn
    return fn


def _values_getter(cls: type) -> Callable[[MAVLinkMessage], tuple]:
    char = {n for n, t in zip(cls.fieldnames, cls.fieldtypes, strict=True) if t == "char"}
    names = [f"_{n}_raw" if n in char else n for n in cls.ordered_fieldnames]
    lengths = [0 if name in char else n
               for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True)]
    if len(names) == 1:  # attrgetter of one name gives the value, not a tuple
        one = operator.attrgetter(names[0])
        get: Callable[[MAVLinkMessage], tuple] = lambda m: (one(m),)  # noqa: E731
    else:
        get = operator.attrgetter(*names)
    if not any(lengths):
        return get  # the scalars, in wire order

    def values(m: MAVLinkMessage) -> tuple:
        out: list = []
        for v, n in zip(get(m), lengths, strict=True):
            if n:
                out.extend(v[i] for i in range(n))  # a short array raises IndexError, as pack does
            else:
                out.append(v)
        return tuple(out)
    return values


def _accept_unsigned(_mav: object, _msg_id: int) -> bool:
    return True  # unsigned frames parse; the vehicle's policy decides what they may do


class _CheckedMAVLink(mavlink.MAVLink):
    """pymavlink's parser with the signature checked by a shared :class:`SigningState`.

    pymavlink decides, our check fills in why a signed frame failed (``_sig_verdict`` on
    the decoded message): the codec drops those and keeps unsigned ones, marked unsigned.
    """

    def __init__(self, state: SigningState, src_system: int, src_component: int) -> None:
        super().__init__(None, srcSystem=src_system, srcComponent=src_component)
        self.state = state
        self.verdict: str | None = None
        self.signing.allow_unsigned_callback = _accept_unsigned

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        self.verdict = self.state.check(bytes(msgbuf), srcSystem, srcComponent)
        return self.verdict is None

    def decode(self, msgbuf: bytearray) -> mavlink.MAVLink_message:
        self.verdict = None
        self.signing.secret_key = self.state.key
        msg = super().decode(msgbuf)
        msg._sig_verdict = self.verdict
        return msg
_PARSE_ERRORS = (mavlink.MAVError, struct.error, ValueError, TypeError, IndexError)


def encode_text(text: str, size: int) -> bytes:
    """Encode ``text`` for a MAVLink ``char[size]`` field.

    Parameters
    ----------
    text : str
        Text to send; non-ASCII characters become ``?``.
    size : int
        Length of the field; longer text is cut.

    Returns
    -------
    bytes
        ASCII bytes, at most ``size`` long (pymavlink pads with NULs).
    """
    return text.encode("ascii", errors="replace")[:size]


STATUSTEXT_LEN = 50
"""Characters of STATUSTEXT's ``text`` field (one chunk)."""
_MAX_CHUNKS = 256  # chunk_seq is a uint8


def statustext_messages(severity: int, text: str, text_id: int) -> list[MAVLinkMessage]:
    """``text`` as STATUSTEXT: whole in one message when it fits, else in chunks.

    As https://mavlink.io/en/messages/common.html#STATUSTEXT says: a text of at most 50
    characters is one message with ``id`` 0; a longer one is split into 50-character chunks
    that share ``id`` = ``text_id`` (non-zero) and count ``chunk_seq`` from 0; the last
    chunk is shorter than 50, so a NUL ends it (an empty chunk follows a text that fills its
    last chunk exactly). Non-ASCII characters become ``?``; beyond 256 chunks the text is
    cut.

    Parameters
    ----------
    severity : int
        MAV_SEVERITY.
    text : str
        The text.
    text_id : int
        Identifier of a chunked text, 1..65535 (a new one for each text).
    """
    data = text.encode("ascii", errors="replace")
    if len(data) <= STATUSTEXT_LEN:
        return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
    if not 1 <= text_id <= 0xFFFF:
        raise ValueError(f"STATUSTEXT id {text_id} is not in 1..65535")
    data = data[:_MAX_CHUNKS * STATUSTEXT_LEN - 1]
    chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data) + 1, STATUSTEXT_LEN)]
    return [mavlink.MAVLink_statustext_message(severity, chunk, text_id, seq)
            for seq, chunk in enumerate(chunks)]


class Codec:
    """MAVLink 2 encoder and stream parser for one peer.

    Encoding stamps this codec's system/component ids and its own sequence
    number.  Parsing keeps a byte buffer, so use one codec per connection (per
    peer) for receiving.  Garbage never raises: frames with a bad CRC, truncated
    frames and random bytes are dropped and counted in :attr:`bad_frames`, and the
    parser resynchronises on the next start byte inside a rejected frame.

    Parameters
    ----------
    src_system : int
        System id written into encoded frames.
    src_component : int
        Component id written into encoded frames.

    Attributes
    ----------
    bad_frames : int
        Number of rejected chunks (bad prefix bytes, bad CRC, bad length).
    unknown_frames : int
        Frames with a valid layout but a message id outside the dialect.
    frames_in : int
        Messages decoded and returned by :meth:`parse`.
    signing : SigningState or None
        With a state, frames are signed (when it has a key) with ``link_id`` and
        received signed frames are checked: badly signed and replayed ones are dropped
        (counted in the state), unsigned ones are returned with ``get_signed()`` False.
    """

    def __init__(self, src_system: int = 1, src_component: int = 1,
                 signing: SigningState | None = None, link_id: int = 0) -> None:
        self.signing = signing
        self.link_id = link_id
        if signing is None:
            self._mav = mavlink.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
        else:
            self._mav = _CheckedMAVLink(signing, src_system, src_component)
        self._pending = b""  # the start of a frame the stream has not completed yet
        self.bad_frames = 0
        self.unknown_frames = 0
        self.frames_in = 0

    @property
    def src_system(self) -> int:
        """System id used when encoding."""
        return self._mav.srcSystem

    @property
    def src_component(self) -> int:
        """Component id used when encoding."""
        return self._mav.srcComponent

    @property
    def seq(self) -> int:
        """Sequence number the next encoded frame will carry."""
        return self._mav.seq

    def encode(self, msg: MAVLinkMessage) -> bytes:
        """Encode one message as a MAVLink 2 frame and advance the sequence.

        Parameters
        ----------
        msg : MAVLinkMessage
            A message built from :data:`mavlink` classes (or a decoded one).

        Returns
        -------
        bytes
            The complete frame.
        """
        if self.signing is not None:
            sig = self._mav.signing
            sig.secret_key, sig.sign_outgoing = self.signing.key, self.signing.key is not None
            if sig.sign_outgoing:
                sig.link_id, sig.timestamp = self.link_id, self.signing.next_timestamp()
        data = self._frame(*msg) if type(msg) is tuple else self._pack(msg)
        self._mav.seq = (self._mav.seq + 1) % 256
        self._mav.total_packets_sent += 1
        self._mav.total_bytes_sent += len(data)
        return data

    def _pack(self, msg: MAVLinkMessage) -> bytes:
        """The frame pymavlink's ``msg.pack`` builds (MAVLink 2, unsigned), without its
        per-call header object and bytearray copies; pymavlink's own when signing, for a
        hand-written class, or without the C CRC. Byte for byte the same frame
        (tests/test_mavlink_encode.py compares every message of the dialect)."""
        mav = self._mav
        values = None if mav.signing.sign_outgoing or _mcrf4xx is None else _field_values(type(msg))
        if values is None:
            return msg.pack(mav)
        payload = msg.unpacker.pack(*values(msg)).rstrip(b"\x00") or b"\x00"  # MAVLink 2 trims
        msg_id = msg._header.msgId  # (a field may be called "id", as in STATUSTEXT)
        header = _HEADER_V2.pack(_STX_V2, len(payload), 0, 0, mav.seq, mav.srcSystem,
                                 mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16)
        body = header + payload
        crc = _mcrf4xx(body[1:] + bytes((msg.crc_extra,)), 0xFFFF)
        return body + bytes((crc & 0xFF, crc >> 8))

    def _frame(self, kind: Any, args: tuple) -> bytes:
        """The frame of ``(kind, args)`` (:class:`amsim.mavlink.frames.Kind`): what
        ``kind.message(args).pack(mav)`` writes, signed or not, without building the message
        (pymavlink's own pack without the C CRC or outside the checked releases)."""
        mav = self._mav
        if not FAST_PACKER:
            return kind.message(args).pack(mav)
        sig = mav.signing
        if not sig.sign_outgoing:
            return _frame_of(kind, args, mav, 0)
        frame = _frame_of(kind, args, mav, _SIGNED)
        frame += _LINK_TIMESTAMP.pack(sig.link_id, sig.timestamp)[:7]  # as sign_packet does
        sig.timestamp += 1
        return frame + hashlib.sha256(sig.secret_key + frame).digest()[:6]

    def encode_all(self, msgs: Iterable[MAVLinkMessage]) -> bytes:
        """Encode several messages back to back (messages or ``(kind, args)`` pairs)."""
        if self.signing is not None or not FAST_PACKER:
            return b"".join(self.encode(m) for m in msgs)
        mav = self._mav  # the loop's path (unsigned): encode's work without its checks
        out = bytearray()
        for m in msgs:
            if type(m) is not tuple:
                out += self.encode(m)
                continue
            out += (data := _frame_of(m[0], m[1], mav, 0))
            mav.seq = (mav.seq + 1) % 256
            mav.total_packets_sent += 1
            mav.total_bytes_sent += len(data)
        return bytes(out)

    def parse(self, data: bytes, datagram: bool = False) -> list[MAVLinkMessage]:
        """Feed received bytes; return the messages completed by them.

        Parameters
        ----------
        data : bytes
            Any bytes: a datagram, a chunk of a TCP stream, or garbage.
        datagram : bool
            True when ``data`` is a whole UDP datagram.  Frames never span
            datagrams, so bytes left over at its end are garbage: they are
            dropped instead of waiting for more.

        Returns
        -------
        list of MAVLinkMessage
            Valid messages in arrival order (never bad-data placeholders).
        """
        buf = self._pending + bytes(data) if self._pending else bytes(data)
        out, rest = self._frames(buf)
        while datagram and rest:  # an incomplete frame at a datagram's end: garbage, rescanned
            self.bad_frames += 1
            more, rest = self._frames(rest[1:])
            out.extend(more)
        self._pending = rest
        return out

    def _frames(self, buf: bytes) -> tuple[list[MAVLinkMessage], bytes]:
        """Split ``buf`` into frames and decode each with pymavlink's own ``decode`` (CRC,
        signature, payload); return the messages and the bytes of an incomplete last frame.

        Framing is ours (start byte, length from the header), so a rejected frame is
        rescanned from the byte after its start marker: a frame with a bad CRC, a bad
        signature length or an unknown message id may hide the start of a real one. A badly
        signed or replayed frame passed its CRC: it is a real frame, skipped whole (rescanned,
        a start byte inside its signature could hold back the frames after it)."""
        out: list[MAVLinkMessage] = []
        i, n = 0, len(buf)
        while i < n:
            start = _next_start(buf, i)
            if start < 0:
                self.bad_frames += 1  # garbage to the end: nothing to keep
                return out, b""
            if start > i:
                self.bad_frames += 1  # garbage before a start byte
            i = start
            length = _frame_length(buf, i)
            if length is None or i + length > n:
                return out, buf[i:]  # wait for the rest (a datagram's caller drops it)
            msg = self._decode(buf[i:i + length])
            if msg is None:
                i += 1  # rescan from the byte after the rejected frame's start
                continue
            if msg is _REFUSED:
                i += length
                continue
            out.append(msg)
            self.frames_in += 1
            i += length
        return out, b""

    def _decode(self, frame: bytes) -> MAVLinkMessage | None:
        """One frame decoded by pymavlink, None (counted) when it is rejected, :data:`_REFUSED`
        when it is a real frame that signing refuses."""
        try:
            msg = self._mav.decode(bytearray(frame))
        except _PARSE_ERRORS:
            self.bad_frames += 1
            return None
        if isinstance(msg, mavlink.MAVLink_unknown):
            # its CRC cannot be checked (no CRC_EXTRA): it may be a fake header hiding real
            # frames, so its bytes are scanned again
            self.unknown_frames += 1
            return None
        if getattr(msg, "_sig_verdict", None) is not None:
            return _REFUSED  # badly signed or replayed: dropped, counted by the signing state
        return msg


_REFUSED = mavlink.MAVLink_bad_data(b"", "refused by signing")  # a frame with a good CRC
_STX_V1, _STX_V2 = mavlink.PROTOCOL_MARKER_V1, mavlink.PROTOCOL_MARKER_V2
_STX_V2_BYTE = bytes((_STX_V2,))
_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
_SIGNATURE_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN
_CRC_LEN = 2


_START = re.compile(b"[" + re.escape(bytes((_STX_V2, _STX_V1))) + b"]")


def _next_start(buf: bytes, i: int) -> int:
    """Index of the next MAVLink start byte at or after ``i`` (-1: none)."""
    if buf[i] in (_STX_V2, _STX_V1):
        return i
    found = _START.search(buf, i)
    return -1 if found is None else found.start()


def _frame_length(buf: bytes, i: int) -> int | None:
    """Length of the frame starting at ``buf[i]`` (None while its header is incomplete)."""
    if i + 3 > len(buf):
        return None
    payload = buf[i + 1]
    if buf[i] == _STX_V1:
        return mavlink.HEADER_LEN_V1 + payload + _CRC_LEN
    signed = buf[i + 2] & _SIGNED
    return mavlink.HEADER_LEN_V2 + payload + _CRC_LEN + (_SIGNATURE_LEN if signed else 0)


def roundtrip(msg: MAVLinkMessage, src_system: int = 255, src_component: int = 190) -> MAVLinkMessage:
    """Encode ``msg`` as a peer would and decode it again.

    Gives a message exactly as a real link delivers it (header, source ids,
    decoded strings).  Meant for tests and for loopback wiring.

    Parameters
    ----------
    msg : MAVLinkMessage
        Message to send.
    src_system, src_component : int
        Ids of the pretend sender.

    Returns
    -------
    MAVLinkMessage
        The decoded copy.

    Raises
    ------
    ValueError
        If the frame does not decode (cannot happen for a well-formed message).
    """
    decoded = Codec(0, 0).parse(Codec(src_system, src_component).encode(msg))
    if len(decoded) != 1:
        raise ValueError(f"{msg.get_type()} did not survive encoding")
    return decoded[0]


# ------------------------------------------------- parameter values (PARAM_VALUE, PARAM_SET)
# bytewise: the integer's bytes, little-endian, at the start of the float's 4 bytes
_BYTEWISE = {mavlink.MAV_PARAM_TYPE_UINT8: "<B3x", mavlink.MAV_PARAM_TYPE_INT8: "<b3x",
             mavlink.MAV_PARAM_TYPE_UINT16: "<H2x", mavlink.MAV_PARAM_TYPE_INT16: "<h2x",
             mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i"}


def encode_int32(value: float) -> float:
    """``param_value`` of an INT32 parameter, bytewise: the float with the int32's bytes."""
    return struct.unpack("<f", struct.pack("<i", round(value)))[0]


def decode_param_value(param_value: float, param_type: int) -> float:
    """The number a PARAM_VALUE or PARAM_SET carries: REAL32 (or a type amsim does not
    encode) as it is, an 8/16/32-bit integer type from its bytes (bytewise encoding)."""
    fmt = _BYTEWISE.get(int(param_type))
    if fmt is None:
        return float(param_value)
    return float(struct.unpack(fmt, struct.pack("<f", param_value))[0])
