"""Telemetry packed straight from a message's arguments, without building the message.

A streamed message is built ~150 times a second per vehicle; pymavlink's message object
(its ``__init__``, the header object, the bytearray copies of ``pack``) costs more than the
bytes. :class:`Kind` is one generated message class seen as a packer: its payload struct
(the class's own ``unpacker``), the order in which ``pack`` hands the fields to it, the
defaults of the extension fields, its id and CRC extra. A telemetry builder returns the
arguments the class's constructor takes (``cls(*args)`` is the message); the codec
(:meth:`amsim.mavlink.dialect.Codec.encode`) takes a ``(kind, args)`` pair as it takes a
message and writes the frame pymavlink's ``cls(*args).pack(mav)`` would write, signed or
not, byte for byte (tests/test_telemetry_frames.py compares every streamed message).

Classes with ``char`` fields (their constructor keeps the raw bytes under another name)
are not kinds: they go as messages.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from amsim.mavlink.dialect import MAVLinkMessage

__all__ = ["Kind", "materialize"]


class Kind:
    """One generated message class as a packer of its constructor's arguments.

    Parameters
    ----------
    cls : type
        A pymavlink message class without ``char`` fields.

    Raises
    ------
    ValueError
        For a class whose constructor's arguments are not its fields, or with ``char`` fields.
    """

    __slots__ = ("cls", "crc_byte", "msg_id", "n_args", "name", "pack_payload", "struct")

    def __init__(self, cls: type) -> None:
        params = list(inspect.signature(cls.__init__).parameters.values())[1:]
        names = [p.name for p in params]
        if sorted(names) != sorted(cls.fieldnames) or "char" in cls.fieldtypes:
            raise ValueError(f"{cls.msgname}: not packed from its arguments")
        self.cls = cls
        self.name = cls.msgname
        self.msg_id = cls.id
        self.crc_byte = bytes((cls.crc_extra,))
        self.struct = cls.unpacker
        self.n_args = len(names)
        index = {name: i for i, name in enumerate(names)}
        exprs: list[str] = []
        # the order of the class's own pack: wire order, arrays element by element (a short
        # array raises IndexError, as pack does)
        for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
            i = index[name]
            exprs += [f"a[{i}][{k}]" for k in range(n)] if n else [f"a[{i}]"]
        # generated from the dialect's field table, as pymavlink generates its pack: the
        # payload in one call (the extension fields' defaults added when absent)
        source = (f"def pack_payload(a):\n"
                  f"    if len(a) < {self.n_args}:\n"
                  f"        a = a + defaults[len(a):]\n"
                  f"    return pack({', '.join(exprs)}).rstrip(b'\\x00') or b'\\x00'\n")
        namespace = {"pack": cls.unpacker.pack, "defaults": tuple(p.default for p in params)}
        exec(source, namespace)  # (our own text, from the dialect's tables)
        self.pack_payload: Callable[[tuple], bytes] = namespace["pack_payload"]

    def payload(self, args: tuple) -> bytes:
        """The MAVLink 2 payload of ``cls(*args)`` (trailing zeros trimmed, at least one byte)."""
        return self.pack_payload(args)

    def message(self, args: tuple) -> MAVLinkMessage:
        """The message itself."""
        return self.cls(*args)

    def __repr__(self) -> str:
        return f"Kind({self.name})"


def materialize(items: list[Any]) -> list[MAVLinkMessage]:
    """The messages of a list of messages and ``(kind, args)`` pairs."""
    return [item[0].message(item[1]) if type(item) is tuple else item for item in items]
