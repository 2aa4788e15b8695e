"""Parameter protocol server: list streaming, read by name/index, set."""

import math

import pytest

from amsim.mavlink.dialect import mavlink, roundtrip
from amsim.mavlink.param_protocol import ParamServer, check_param_name

M = mavlink


class Store:
    def __init__(self, n=45):
        self.values = {f"P{i:02d}": float(i) for i in range(n)}
        self.values["FLY_KP_POS_XY_M"] = 1.25  # exactly 15 chars
        self.values["SIXTEEN_CHARS_OK"] = 0.5  # exactly 16 chars
        self.values["SEVENTEEN_CHARS_X"] = 9.0  # too long, not served

    def set_value(self, name, value):
        if name.startswith("P") and value < 0:
            return False, self.values[name], f"{name} must be >= 0"
        clamped = min(value, 100.0)
        self.values[name] = clamped
        return True, clamped, ""


def make(n=45, **kw):
    store = Store(n)
    return store, ParamServer(lambda: dict(store.values), store.set_value, **kw)


def wire(msg):
    return roundtrip(msg, 255, 190)


def decoded(msgs):
    return [roundtrip(m, 1, 1) for m in msgs]


def test_request_list_streams_all_in_paced_batches():
    store, server = make(batch_size=10, batch_interval_s=0.5)
    reply = server.handle(wire(M.MAVLink_param_request_list_message(1, 1)), 0.0)
    assert reply.messages == () and server.streaming
    got = []
    now_s = 0.0
    batches = 0
    while server.streaming:
        batch = server.tick(now_s)
        assert len(batch) <= 10
        assert server.tick(now_s + 0.25) == []  # paced
        batches += bool(batch)
        got += decoded(batch)
        now_s += 1.0
    assert batches == 5
    names = [m.param_id for m in got]
    assert names == [n for n in store.values if len(n) <= 16]
    assert {m.param_count for m in got} == {47}
    assert [m.param_index for m in got] == list(range(47))
    assert {m.param_type for m in got} == {M.MAV_PARAM_TYPE_REAL32}
    assert got[names.index("SIXTEEN_CHARS_OK")].param_value == 0.5


def test_read_by_name_and_by_index():
    _, server = make()
    (m,) = decoded(
        server.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"FLY_KP_POS_XY_M", -1)), 0).messages
    )
    assert m.param_id == "FLY_KP_POS_XY_M" and m.param_value == 1.25 and m.param_index == 45
    (m,) = decoded(server.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"", 3)), 0).messages)
    assert m.param_id == "P03" and m.param_value == 3.0
    (m,) = decoded(
        server.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"SIXTEEN_CHARS_OK", -1)), 0).messages
    )
    assert m.param_id == "SIXTEEN_CHARS_OK"
    reply = server.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"NOPE", -1)), 0)
    assert reply.messages == () and "NOPE" in reply.error
    reply = server.handle(wire(M.MAVLink_param_request_read_message(1, 1, b"", 999)), 0)
    assert reply.messages == () and reply.error


def test_set_answers_value_in_force():
    store, server = make()
    reply = server.handle(wire(M.MAVLink_param_set_message(1, 1, b"P05", 7.5, 9)), 0)
    (m,) = decoded(reply.messages)
    assert (m.param_id, m.param_value, m.param_index) == ("P05", 7.5, 5)
    assert reply.error is None and store.values["P05"] == 7.5
    (m,) = decoded(server.handle(wire(M.MAVLink_param_set_message(1, 1, b"P06", 500.0, 9)), 0).messages)
    assert m.param_value == 100.0  # clamped by the vehicle


def test_rejected_set_answers_old_value_and_error():
    store, server = make()
    reply = server.handle(wire(M.MAVLink_param_set_message(1, 1, b"P05", -1.0, 9)), 0)
    (m,) = decoded(reply.messages)
    assert m.param_value == 5.0 and reply.error == "P05 must be >= 0"
    reply = server.handle(wire(M.MAVLink_param_set_message(1, 1, b"P05", math.nan, 9)), 0)
    (m,) = decoded(reply.messages)
    assert m.param_value == 5.0 and "not finite" in reply.error
    reply = server.handle(wire(M.MAVLink_param_set_message(1, 1, b"UNKNOWN", 1.0, 9)), 0)
    assert reply.messages == () and "UNKNOWN" in reply.error
    assert store.values["P05"] == 5.0


def test_other_target_and_other_messages_ignored():
    _, server = make()
    assert server.handle(wire(M.MAVLink_param_request_list_message(2, 1)), 0).messages == ()
    assert not server.streaming
    assert server.handle(wire(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), 0).messages == ()


def test_param_value_message_for_announcements():
    _, server = make()
    m = roundtrip(server.param_value_message("P01"), 1, 1)
    assert m.param_id == "P01" and m.param_count == 47
    assert server.param_value_message("SEVENTEEN_CHARS_X") is None


def test_check_param_name():
    check_param_name("A" * 16)
    for bad in ("", "A" * 17, "é"):
        with pytest.raises(ValueError):
            check_param_name(bad)
