"""Server side of the MAVLink parameter protocol, without I/O.

https://mavlink.io/en/services/parameter.html — every parameter is served as
MAV_PARAM_TYPE_REAL32 but the integer-valued ones (modes, actions, switches), which are
MAV_PARAM_TYPE_INT32 encoded bytewise (the int32's bytes in ``param_value``, as PX4 does and
MAVSDK expects of a non-ArduPilot autopilot; AUTOPILOT_VERSION says
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE). A PARAM_SET is decoded by its own
``param_type``: REAL32 as a float (MAVProxy, pymavlink), an integer type bytewise.
A PARAM_REQUEST_LIST is answered in batches from
:meth:`ParamServer.tick`, so a long list does not flood a UDP socket.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection
from dataclasses import dataclass

from amsim.mavlink.dialect import (
    MAVLinkMessage,
    decode_param_value,
    encode_int32,
    encode_text,
    mavlink,
)

__all__ = ["PARAM_ID_LEN", "ParamReply", "ParamServer", "SetValue", "check_param_name"]

PARAM_ID_LEN = 16
"""Longest parameter name (bytes of PARAM_VALUE.param_id)."""

SetValue = Callable[[str, float], tuple[bool, float, str]]
"""``set_value(name, value) -> (ok, value_in_force, error)``."""

_REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
_INT32 = mavlink.MAV_PARAM_TYPE_INT32
def check_param_name(name: str) -> None:
    """Raise ValueError unless ``name`` fits a MAVLink param_id (1-16 ASCII chars)."""
    if not name or len(name) > PARAM_ID_LEN or not name.isascii() or "\x00" in name:
        raise ValueError(f"parameter name {name!r} must be 1-{PARAM_ID_LEN} ASCII characters")


def decode_param_id(param_id: str | bytes) -> str:
    """A param_id as received (bytes or str, NUL padded) as a plain name."""
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", errors="replace")
    return param_id.split("\x00", 1)[0]


@dataclass(frozen=True)
class ParamReply:
    """What :meth:`ParamServer.handle` produced.

    Attributes
    ----------
    messages : tuple of MAVLinkMessage
        PARAM_VALUE messages to send now.
    error : str or None
        A problem to report with STATUSTEXT (rejected set, unknown name).
    """

    messages: tuple[MAVLinkMessage, ...] = ()
    error: str | None = None


class ParamServer:
    """Answers the parameter protocol from a name -> value provider.

    Parameters
    ----------
    get_params : callable
        Returns the ordered ``dict[str, float]`` of all parameters; its order
        defines ``param_index``.  Names longer than 16 characters are not served.
    set_value : callable
        ``set_value(name, value) -> (ok, value_in_force, error)``.
    system_id, component_id : int
        The vehicle's ids; messages addressed elsewhere are ignored.
    batch_size : int
        PARAM_VALUE messages per :meth:`tick` while streaming the list.
    batch_interval_s : float
        Shortest time between two batches.
    """

    def __init__(
        self,
        get_params: Callable[[], dict[str, float]],
        set_value: SetValue,
        system_id: int = 1,
        component_id: int = 1,
        batch_size: int = 20,
        batch_interval_s: float = 0.01,
        int_names: Collection[str] = (),
    ) -> None:
        self._get_params = get_params
        self._ints = frozenset(int_names)  # served as INT32, bytewise
        self._set_value = set_value
        self.system_id = system_id
        self.component_id = component_id
        self.batch_size = batch_size
        self.batch_interval_s = batch_interval_s
        self._pending: list[int] = []  # indices still to send for PARAM_REQUEST_LIST
        self._last_batch_s = -math.inf

    @property
    def streaming(self) -> bool:
        """True while a PARAM_REQUEST_LIST answer is still being sent."""
        return bool(self._pending)

    def names(self) -> list[str]:
        """Served parameter names in index order."""
        return [n for n in self._get_params() if _fits(n)]

    def param_value_message(self, name: str) -> MAVLinkMessage | None:
        """PARAM_VALUE for ``name`` (e.g. to announce a change made elsewhere)."""
        params = self._served()
        if name not in params:
            return None
        names = list(params)
        return self._value_msg(name, params[name], names.index(name), len(names))

    def handle(self, msg: MAVLinkMessage, now_s: float) -> ParamReply:
        """Process one received message.

        Parameters
        ----------
        msg : MAVLinkMessage
            A decoded message (non-parameter messages are ignored).
        now_s : float
            Current time (starts the list stream).

        Returns
        -------
        ParamReply
            Messages to send now and an optional error for STATUSTEXT.
        """
        kind = msg.get_type()
        if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return ParamReply()
        if not self._is_for_me(msg):
            return ParamReply()
        if kind == "PARAM_REQUEST_LIST":
            self._pending = list(range(len(self._served())))
            return ParamReply()
        if kind == "PARAM_REQUEST_READ":
            return self._on_read(msg)
        return self._on_set(msg)

    @property
    def idle(self) -> bool:
        """Whether :meth:`tick` has nothing to do until a message comes (no list streaming)."""
        return not self._pending

    def tick(self, now_s: float) -> list[MAVLinkMessage]:
        """Next batch of the list stream, if one is due.

        Parameters
        ----------
        now_s : float
            Current time.

        Returns
        -------
        list of MAVLinkMessage
            Up to ``batch_size`` PARAM_VALUE messages.
        """
        if not self._pending or now_s - self._last_batch_s < self.batch_interval_s:
            return []
        self._last_batch_s = now_s
        params = self._served()
        names = list(params)
        batch, self._pending = self._pending[: self.batch_size], self._pending[self.batch_size :]
        return [self._value_msg(names[i], params[names[i]], i, len(names)) for i in batch if i < len(names)]

    # ---------------------------------------------------------------- handlers
    def _on_read(self, msg: MAVLinkMessage) -> ParamReply:
        params = self._served()
        names = list(params)
        index = int(msg.param_index)
        if index >= 0:
            if index >= len(names):
                return ParamReply(error=f"no parameter with index {index}")
            name = names[index]
        else:
            name = decode_param_id(msg.param_id)
            if name not in params:
                return ParamReply(error=f"unknown parameter {name}")
            index = names.index(name)
        return ParamReply((self._value_msg(name, params[name], index, len(names)),))

    def _on_set(self, msg: MAVLinkMessage) -> ParamReply:
        params = self._served()
        name = decode_param_id(msg.param_id)
        if name not in params:
            return ParamReply(error=f"unknown parameter {name}")
        names = list(params)
        index = names.index(name)
        old = params[name]
        value = decode_param_value(float(msg.param_value), int(msg.param_type))
        if not math.isfinite(value):
            reply = self._value_msg(name, old, index, len(names))
            return ParamReply((reply,), f"{name}: value {value} rejected, not finite")
        ok, actual, error = self._set_value(name, value)
        in_force = float(actual) if ok else old
        reply = self._value_msg(name, in_force, index, len(names))
        if ok:
            return ParamReply((reply,), error or None)
        return ParamReply((reply,), error or f"{name}: value {value:g} rejected")

    # ----------------------------------------------------------------- helpers
    def _served(self) -> dict[str, float]:
        return {n: v for n, v in self._get_params().items() if _fits(n)}

    def _value_msg(self, name: str, value: float, index: int, count: int) -> MAVLinkMessage:
        if name in self._ints:
            wire, ptype = encode_int32(value), _INT32
        else:
            wire, ptype = float(value), _REAL32
        return mavlink.MAVLink_param_value_message(
            encode_text(name, PARAM_ID_LEN), wire, ptype, count, index
        )

    def _is_for_me(self, msg: MAVLinkMessage) -> bool:
        return msg.target_system in (0, self.system_id) and msg.target_component in (
            0,
            self.component_id,
        )


def _fits(name: str) -> bool:
    try:
        check_param_name(name)
    except ValueError:
        return False
    return True
