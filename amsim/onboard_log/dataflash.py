"""ArduPilot's DataFlash binary log format (``.bin``), written; no knowledge of the vehicle.

A log is a stream of records, each ``0xA3 0x95 <type>`` followed by the fields of its
type packed little-endian. The first records describe the others: FMT (type 128, fixed
layout) names each record type, its length, field characters and column names; UNIT and
MULT give the unit and multiplier letters; FMTU assigns them to the columns of a type.
Readers (pymavlink's ``DFReader_binary``, ``mavlogdump.py``, MAVExplorer) need nothing
else. The field characters are ArduPilot's (``libraries/AP_Logger/LogStructure.h``):

=====  ==============================  =====  ==============================
char   C type                          char   C type
=====  ==============================  =====  ==============================
b B    int8 / uint8                    h H    int16 / uint16
i I    int32 / uint32                  q Q    int64 / uint64
f d    float / double                  n N Z  char[4] / char[16] / char[64]
c C    int16 / uint16 x 100            e E    int32 / uint32 x 100
L      int32 latitude/longitude x 1e7  M      uint8 flight mode
=====  ==============================  =====  ==============================
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import BinaryIO

HEAD = b"\xa3\x95"
FMT_TYPE = 128
_STRUCT = {"b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "q": "q", "Q": "Q",
           "f": "f", "d": "d", "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H",
           "e": "i", "E": "I", "L": "i", "M": "B"}
_FLOAT32_MAX = 3.4028234663852886e38
_TEXT = {"n": 4, "N": 16, "Z": 64}
_SCALE = {"c": 100.0, "C": 100.0, "e": 100.0, "E": 100.0, "L": 1e7}
_LIMITS = {"b": (-128, 127), "B": (0, 255), "M": (0, 255), "h": (-32768, 32767),
           "H": (0, 65535), "c": (-32768, 32767), "C": (0, 65535),
           "i": (-2**31, 2**31 - 1), "e": (-2**31, 2**31 - 1), "L": (-2**31, 2**31 - 1),
           "I": (0, 2**32 - 1), "E": (0, 2**32 - 1), "q": (-2**63, 2**63 - 1), "Q": (0, 2**64 - 1)}

# ArduPilot's unit letters (LogStructure.h log_Units) and multiplier letters (log_Multipliers)
UNITS: dict[str, str] = {
    "-": "", "?": "UNKNOWN", "A": "A", "a": "Ah", "d": "deg", "D": "deglatitude", "E": "rad/s",
    "m": "m", "n": "m/s", "o": "m/s/s", "O": "degC", "%": "%", "s": "s", "r": "rad",
    "U": "deglongitude", "v": "V", "P": "Pa", "Y": "us", "#": "instance", "h": "degheading",
    "S": "satellites",
}
MULTIPLIERS: dict[str, float] = {"-": 0.0, "?": 1.0, "0": 1.0, "B": 1e-2, "C": 1e-3, "F": 1e-6,
                                 "G": 1e-7}


class DataFlashError(ValueError):
    """A record type or value the format cannot hold."""


@dataclass(frozen=True)
class RecordType:
    """One record type of a log.

    Parameters
    ----------
    type_id : int
        0..255, unique in the log (128 is FMT).
    name : str
        1..4 characters.
    fmt : str
        Field characters (at most 16), see the module docstring.
    columns : str
        Comma-separated column names, one per field (at most 64 characters).
    units, mults : str
        One unit letter and one multiplier letter per field (``-`` none); written as FMTU.
    """

    type_id: int
    name: str
    fmt: str
    columns: str
    units: str = ""
    mults: str = ""
    _struct: struct.Struct = field(init=False, repr=False, compare=False)
    _head: bytes = field(init=False, repr=False, compare=False)
    _scaled: tuple = field(init=False, repr=False, compare=False)
    _texts: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        cols = self.columns.split(",")
        if not 0 <= self.type_id <= 255 or not 1 <= len(self.name) <= 4:
            raise DataFlashError(f"{self.name!r}: type id 0..255 and a name of 1..4 characters")
        if len(self.fmt) > 16 or len(self.columns) > 64 or len(cols) != len(self.fmt):
            raise DataFlashError(f"{self.name}: {len(self.fmt)} fields, {len(cols)} columns "
                                 "(at most 16 fields, 64 characters of column names)")
        for text in (self.units, self.mults):
            if text and len(text) != len(self.fmt):
                raise DataFlashError(f"{self.name}: units/multipliers need one letter per field")
        try:
            packer = struct.Struct("<" + "".join(_STRUCT[c] for c in self.fmt))
        except KeyError as exc:
            raise DataFlashError(f"{self.name}: unknown field character {exc}") from None
        object.__setattr__(self, "_struct", packer)
        object.__setattr__(self, "_head", HEAD + bytes((self.type_id,)))
        object.__setattr__(self, "_scaled", tuple((i, _SCALE[c]) for i, c in enumerate(self.fmt)
                                                  if c in _SCALE))
        object.__setattr__(self, "_texts", tuple((i, _TEXT[c]) for i, c in enumerate(self.fmt)
                                                 if c in _TEXT))

    @property
    def length(self) -> int:
        """Bytes of one record, head included (FMT's Length field)."""
        return 3 + self._struct.size

    def pack(self, values: Iterable[object]) -> bytes:
        """One record: head, type, fields (scaled, clamped to their range; text truncated).

        The usual case (values in range) takes a fast path: only the scaled and text fields
        are converted; a value struct refuses (out of range, NaN in an integer field, a float
        for an integer) sends the record through the field-by-field conversion."""
        if not self._scaled and not self._texts:  # floats and integers only: packed as given
            try:
                return self._head + self._struct.pack(*values)
            except (struct.error, TypeError, ValueError, OverflowError):
                pass
        vals = list(values)
        try:
            for i, scale in self._scaled:
                vals[i] = round(vals[i] * scale)  # type: ignore[operator]
            for i, size in self._texts:
                v = vals[i]
                vals[i] = (v if isinstance(v, bytes) else str(v).encode("utf-8", "replace"))[:size]
            return self._head + self._struct.pack(*vals)
        except (struct.error, TypeError, ValueError, OverflowError):
            pass
        vals = list(values)
        if len(vals) != len(self.fmt):
            raise DataFlashError(f"{self.name}: {len(vals)} values for {len(self.fmt)} fields")
        return self._head + self._struct.pack(
            *(_field(c, v) for c, v in zip(self.fmt, vals, strict=True)))


def _field(char: str, value: object) -> object:
    if char in "nNZ":
        data = value if isinstance(value, bytes) else str(value).encode("utf-8", "replace")
        return data[:_TEXT[char]]
    if char in "fd":
        v = float(value)  # type: ignore[arg-type]
        return math.copysign(math.inf, v) if char == "f" and abs(v) > _FLOAT32_MAX else v
    v = float(value) * _SCALE.get(char, 1.0)  # type: ignore[arg-type]
    if v != v:  # NaN: no integer holds it
        v = 0.0
    lo, hi = _LIMITS[char]
    return int(min(max(round(v), lo), hi))


class RecordGroup:
    """Records of several types written one after the other (the logger's 25 Hz and 10 Hz
    records): packed in one call, the bytes one :meth:`RecordType.pack` each would give (a
    value that call refuses sends the records through their own ``pack``, clamped).

    Parameters
    ----------
    types : RecordType
        The record types, in the order written; no text fields.
    """

    def __init__(self, *types: RecordType) -> None:
        fmt, args = "<", []
        for k, t in enumerate(types):
            if t._texts:
                raise DataFlashError(f"{t.name}: a group packs no text fields")
            fmt += f"{len(t._head)}s" + t._struct.format.lstrip("<")
            scaled = dict(t._scaled)
            args.append(f"h{k}")
            args += [f"round(r{k}[{i}] * {scaled[i]!r})" if i in scaled else f"r{k}[{i}]"
                     for i in range(len(t.fmt))]
        records = ", ".join(f"r{k}" for k in range(len(types)))
        namespace: dict = {"pack": struct.Struct(fmt).pack}
        namespace.update({f"h{k}": t._head for k, t in enumerate(types)})
        # generated from the types' field characters: every field in one struct call
        exec(f"def pack_all({records}):\n    return pack({', '.join(args)})\n", namespace)
        self.types = types
        self._pack_all = namespace["pack_all"]

    def pack(self, records: tuple[tuple, ...]) -> bytes:
        """The records (one tuple of values per type, in order) as bytes."""
        try:
            return self._pack_all(*records)
        except (struct.error, TypeError, ValueError, OverflowError, IndexError):
            return b"".join(t.pack(r) for t, r in zip(self.types, records, strict=True))


FMT = RecordType(FMT_TYPE, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns", "-b---", "-----")
UNIT = RecordType(177, "UNIT", "QbZ", "TimeUS,Id,Label", "s--", "F--")
FMTU = RecordType(178, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds", "s---", "F---")
MULT = RecordType(179, "MULT", "Qbd", "TimeUS,Id,Mult", "s--", "F--")
HEADER_TYPES = (FMT, UNIT, FMTU, MULT)


class DataFlashWriter:
    """Writes records of declared types to a binary stream.

    Parameters
    ----------
    stream : BinaryIO
        Where the bytes go (an open file).
    types : iterable of RecordType
        The record types the log will hold besides FMT, UNIT, FMTU, MULT; their FMT records,
        the unit and multiplier tables and their FMTU records are written at once.
    """

    def __init__(self, stream: BinaryIO, types: Iterable[RecordType]) -> None:
        self._stream = stream
        self.types: dict[str, RecordType] = {t.name: t for t in HEADER_TYPES}
        for t in types:
            if t.name in self.types or any(o.type_id == t.type_id for o in self.types.values()):
                raise DataFlashError(f"{t.name}: name or type id {t.type_id} used twice")
            self.types[t.name] = t
        self.bytes_written = 0
        for t in self.types.values():
            self._put(FMT.pack((t.type_id, t.length, t.name, t.fmt, t.columns)))
        for letter, label in UNITS.items():
            self.write("UNIT", 0, ord(letter), label)
        for letter, mult in MULTIPLIERS.items():
            self.write("MULT", 0, ord(letter), mult)
        for t in self.types.values():
            if t.units and t.name != "FMT":
                self.write("FMTU", 0, t.type_id, t.units, t.mults)

    def write(self, name: str, *values: object) -> None:
        """Append one record of type ``name`` (KeyError if not declared)."""
        self._put(self.types[name].pack(values))

    def put(self, record_type: RecordType, *values: object) -> None:
        """Append one record of a declared type (the hot path: no lookup by name)."""
        data = record_type.pack(values)
        self._stream.write(data)
        self.bytes_written += len(data)

    def put_group(self, group: RecordGroup, *records: tuple) -> None:
        """Append one record of each of ``group``'s types (declared), one tuple of values each."""
        data = group.pack(records)
        self._stream.write(data)
        self.bytes_written += len(data)

    def _put(self, data: bytes) -> None:
        self._stream.write(data)
        self.bytes_written += len(data)

    def flush(self) -> None:
        self._stream.flush()
