"""The parameter protocol over a link: the whole list (PARAM_REQUEST_LIST, then what is
missing by index), one read, one write checked against the value in force, and
MAV_CMD_PREFLIGHT_STORAGE."""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from amgcs.link.errors import ParamError
from amsim.mavlink.dialect import decode_param_value, mavlink

__all__ = ["PARAM_RETRIES", "PARAM_RETRY_S", "ParamValue", "ParamsMixin"]

PARAM_RETRY_S = 1.0  # wait for a PARAM_VALUE before re-sending
PARAM_RETRIES = 3  # re-sends of a parameter read or write


@dataclass(frozen=True)
class ParamValue:
    """A parameter as the vehicle reported it."""

    name: str
    value: float
    index: int
    count: int


class ParamsMixin:
    """The parameter exchanges of :class:`amgcs.link.Client` (over the methods of
    :class:`~amgcs.link.connection.Link`)."""

    @staticmethod
    def _param_value(msg: Any) -> ParamValue:
        name = msg.param_id
        if isinstance(name, bytes):
            name = name.decode("ascii", errors="replace")
        value = decode_param_value(float(msg.param_value), int(msg.param_type))  # INT32 bytewise
        return ParamValue(name.split("\x00", 1)[0], value, int(msg.param_index),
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
