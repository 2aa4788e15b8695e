"""Hostile and malformed input: the vehicle never crashes nor stalls, keeps its heartbeat,
answers with the exact MAV_RESULT / MAV_MISSION_RESULT, and keeps flying.

Three layers:

- targeted cases (absurd but well-formed values, other systems, MAVLink 1, ...), each with
  the answer it deserves;
- property tests (hypothesis) of :meth:`MavlinkVehicle.handle` with random field values;
- a fuzz run of 10⁵ mutated frames through the very path the links use (datagram ->
  :meth:`Codec.parse` -> :meth:`Sitl.serve_links` -> ``handle`` -> encode -> send), with the
  simulation stepping in between; and a shorter run over real UDP against ``amsim run``.

Figures are in docs/robustness.md.
"""

from __future__ import annotations

import math
import random
import socket
import struct
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.mission_items import MissionItem
from tests.helpers.bench import GCS, Bench
from tests.helpers.sitl import free_port, start_sitl, stop_sitl

M = mavlink
LAT, LON = 473977420, 85455940  # degE7, the default home

NASTY = (math.nan, math.inf, -math.inf, 0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 200.0, -200.0, 1e9, -1e9,
         1e30, -1e30, 3.4e38, -3.4e38, 1e-45, 21196.0, 65535.0, 65536.0, -65536.0, 2.0**31,
         -(2.0**31), 4.0e9, float(3 << 16 | 4 << 24), 16.0, 17.0, 473977420.0, 47.397742, 8.545594)


@pytest.fixture(scope="module")
def bench() -> Bench:
    return Bench()


def wp(seq, lat=LAT, lon=LON, alt=10.0, command=M.MAV_CMD_NAV_WAYPOINT, frame=3, **kw):
    return MissionItem(seq=seq, frame=frame, command=command, x=lat, y=lon, z=alt, **kw)


def upload(b: Bench, items, mission_type=0):
    """Upload ``items`` in process; return the MISSION_ACK type."""
    replies = b.send(M.MAVLink_mission_count_message(1, 1, len(items), mission_type))
    for _ in range(len(items) + 1):
        (r,) = [m for m in replies if m.get_type().startswith("MISSION_")
                and m.get_type() not in ("MISSION_CURRENT", "MISSION_ITEM_REACHED")]
        if r.get_type() == "MISSION_ACK":
            return r.type
        replies = b.send(items[r.seq].to_mission_item_int(1, 1))
    raise AssertionError("no ACK")


# ------------------------------------------------------------ targeted cases
DENIED, ACCEPTED, UNSUPPORTED = M.MAV_RESULT_DENIED, M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_UNSUPPORTED


@pytest.mark.parametrize(("cmd", "params", "result"), [
    # GET_MESSAGE_INTERVAL of a message id that is no uint16 (NaN, 1e30, -5): denied, and
    # the answer must still encode (it crashed the process: struct.error in the send)
    (M.MAV_CMD_GET_MESSAGE_INTERVAL, (math.nan,), DENIED),
    (M.MAV_CMD_GET_MESSAGE_INTERVAL, (1e30,), DENIED),
    (M.MAV_CMD_GET_MESSAGE_INTERVAL, (-5.0,), DENIED),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (1e30, 1000.0), DENIED),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (M.MAVLINK_MSG_ID_ATTITUDE, math.inf), DENIED),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (M.MAVLINK_MSG_ID_ATTITUDE, -7.0), DENIED),
    # the heartbeat may be re-timed, never switched off nor slowed below 1 Hz
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (M.MAVLINK_MSG_ID_HEARTBEAT, -1.0), DENIED),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (M.MAVLINK_MSG_ID_HEARTBEAT, 5e6), DENIED),
    (M.MAV_CMD_REQUEST_MESSAGE, (1e30,), UNSUPPORTED),
    (M.MAV_CMD_REQUEST_MESSAGE, (math.nan,), DENIED),
    (M.MAV_CMD_REQUEST_MESSAGE, (M.MAVLINK_MSG_ID_AVAILABLE_MODES, 1e30), DENIED),
    (M.MAV_CMD_DO_SET_MODE, (1, math.nan, 0), DENIED),
    (M.MAV_CMD_DO_SET_MODE, (1, 1e30, 0), DENIED),
    (M.MAV_CMD_DO_SET_MODE, (1, 16, 0.5), DENIED),  # (a non-finite sub mode reads as 0)
    (M.MAV_CMD_DO_SET_STANDARD_MODE, (1e30,), DENIED),
    (M.MAV_CMD_DO_SET_STANDARD_MODE, (-1e30,), DENIED),
    (M.MAV_CMD_MISSION_START, (1e30,), DENIED),
    (M.MAV_CMD_DO_SET_MISSION_CURRENT, (1e30,), DENIED),
    (M.MAV_CMD_DO_SET_MISSION_CURRENT, (-3.0,), DENIED),
    (M.MAV_CMD_DO_CHANGE_SPEED, (1, -5.0), DENIED),
    (M.MAV_CMD_DO_CHANGE_SPEED, (1, math.nan), DENIED),
    # home at latitude 200°, at -1e9 m, or not finite: refused, home stays
    (M.MAV_CMD_DO_SET_HOME, (0, 0, 0, 0, 200.0, 8.5, 400.0), DENIED),
    (M.MAV_CMD_DO_SET_HOME, (0, 0, 0, 0, 47.39, 8.54, -1e9), DENIED),
    (M.MAV_CMD_DO_SET_HOME, (0, 0, 0, 0, 47.39, 8.54, 1e30), DENIED),
    (M.MAV_CMD_DO_SET_HOME, (math.nan, 0, 0, 0, 47.39, 8.54, math.inf), DENIED),
    (M.MAV_CMD_DO_REPOSITION, (-1, 0, 0, 0, 200.0, 8.5, 10.0), DENIED),
    (M.MAV_CMD_DO_REPOSITION, (-1, 0, 0, 0, math.nan, 8.5, 10.0), DENIED),
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (math.nan,), DENIED),
    (M.MAV_CMD_PREFLIGHT_STORAGE, (math.nan,), DENIED),
    (31999, (), UNSUPPORTED),
    (65535, (math.nan,) * 7, UNSUPPORTED),
])
def test_absurd_command_values_get_their_result(bench, cmd, params, result):
    home = bench.vehicle.home
    assert bench.command(cmd, *params) == result
    assert bench.vehicle.home == home
    bench.steps(3)


def test_absurd_values_keep_flying():
    b = Bench()
    assert b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    assert b.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 1e9) == DENIED
    assert b.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, -1e9) == DENIED
    assert b.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 3.0) == ACCEPTED
    b.steps(150)
    assert b.vehicle.airborne
    # guided targets far beyond reason are refused (not flown towards) or ignored
    far = b.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 0, 0,
                        math.nan, LAT, LON, -1e9)
    assert far == DENIED
    assert b.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1, 0, 0,
                         math.nan, 2_000_000_000, LON, 5.0) == DENIED  # latitude 200°
    for x, y, z in ((math.nan, 0, 0), (1e30, 0, -3), (0, -1e30, 0), (0, 0, 1e30), (0, 0, -1e9),
                    (math.inf, math.inf, math.inf), (1e7, 1e7, -3)):
        b.send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0,
                                                               x, y, z, 0, 0, 0, 0, 0, 0, 0, 0))
    for lat, lon, alt in ((2_000_000_000, LON, 5.0), (LAT, LON, -1e9), (LAT, LON, math.nan),
                          (LAT, LON, 1e30)):
        b.send(M.MAVLink_set_position_target_global_int_message(
            0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, lat, lon, alt, 0, 0, 0, 0, 0, 0, 0, 0))
    b.assert_alive(5.0)
    n, e, d = b.vehicle.x[:3]
    assert abs(n) < 100 and abs(e) < 100 and -200 < d < 1


def test_other_systems_mavlink1_and_unknown_ids(bench):
    # a command for system 2 or component 5: no answer at all (it is not ours to answer)
    assert bench.command(M.MAV_CMD_REQUEST_MESSAGE, 0, target=(2, 1)) is None
    assert bench.command(M.MAV_CMD_REQUEST_MESSAGE, 0, target=(1, 5)) is None
    assert bench.send(M.MAVLink_mission_count_message(2, 1, 3, 0)) == []
    assert bench.send(M.MAVLink_param_request_list_message(7, 1)) == []
    # MAVLink 1 frames are read (and answered in MAVLink 2)
    mav1 = M.MAVLink(None, srcSystem=255, srcComponent=190)
    frame = M.MAVLink_command_long_message(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0).pack(
        mav1, force_mavlink1=True)
    assert frame[0] == 0xFE
    bench.feed(frame)
    bench.sitl.serve_links()
    (ack,) = [m for m in bench.received() if m.get_type() == "COMMAND_ACK"]
    assert ack.result == UNSUPPORTED and ack.get_msgbuf()[0] == 0xFD
    # an id outside the dialect with a plausible frame: ignored, the next frame still read
    unknown = bytes([0xFD, 4, 0, 0, 9, 255, 190, 0x39, 0x30, 0x00, 1, 2, 3, 4, 0x12, 0x34])
    good = Codec(*GCS).encode(M.MAVLink_command_long_message(1, 1, 31998, 0, 0, 0, 0, 0, 0, 0, 0))
    replies = bench.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    bench.feed(unknown + good)
    bench.sitl.serve_links()
    acks = [m for m in replies + bench.received() if m.get_type() == "COMMAND_ACK"]
    assert [a.command for a in acks] == [31998]
    bench.assert_alive()


def test_truncated_bad_crc_and_random_bytes_then_a_good_frame(bench):
    good = Codec(*GCS).encode(M.MAVLink_command_long_message(1, 1, 31997, 0, 0, 0, 0, 0, 0, 0, 0))
    bad_crc = good[:-1] + bytes([good[-1] ^ 0xFF])
    rng = random.Random(3)
    for junk in (good[:5], good[:-3], bad_crc, bytes(rng.randrange(256) for _ in range(300)),
                 b"\xfd" * 50, b"\xfe\xff" + b"\x00" * 20, b""):
        bench.feed(junk)
    bench.feed(b"\x00\xfd\x03" + good)  # garbage in front of a good frame, same datagram
    bench.sitl.serve_links()
    acks = [m for m in bench.received() if m.get_type() == "COMMAND_ACK"]
    assert [a.command for a in acks] == [31997]
    bench.assert_alive()


def test_mission_count_absurd_and_do_jump_to_itself():
    b = Bench()
    good = [wp(0, command=M.MAV_CMD_NAV_TAKEOFF), wp(1, lat=LAT + 2000), wp(2, command=M.MAV_CMD_NAV_LAND)]
    assert upload(b, good) == M.MAV_MISSION_ACCEPTED
    # 65535 (the most a uint16 count can announce; 10⁶ does not fit the field) -> NO_SPACE
    (ack,) = b.send(M.MAVLink_mission_count_message(1, 1, 65535, 0))
    assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_NO_SPACE
    # 10⁶ announced: the count field keeps its low 16 bits (16960), still too many
    payload = struct.pack("<HBBB", 10**6 & 0xFFFF, 1, 1, 0)
    b.feed(_frame_v2(M.MAVLINK_MSG_ID_MISSION_COUNT, payload, 1))
    b.sitl.serve_links()
    (ack,) = [m for m in b.received() if m.get_type() == "MISSION_ACK"]
    assert ack.type == M.MAV_MISSION_NO_SPACE
    jump_self = MissionItem(1, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=1, param2=-1)
    assert upload(b, [good[0], jump_self, good[2]]) == M.MAV_MISSION_INVALID_PARAM1
    cases = ((wp(1, lat=2_000_000_000), M.MAV_MISSION_INVALID_PARAM5_X),  # latitude 200°
             (wp(1, alt=math.inf), M.MAV_MISSION_INVALID_PARAM7),
             (MissionItem(1, 2, M.MAV_CMD_DO_CHANGE_SPEED, param2=-4.0), M.MAV_MISSION_INVALID_PARAM2),
             (MissionItem(1, 2, M.MAV_CMD_NAV_DELAY, param1=math.nan), M.MAV_MISSION_INVALID_PARAM1))
    for bad, result in cases:
        assert upload(b, [good[0], bad, good[2]]) == result
    assert b.vehicle.mission == tuple(good)
    b.assert_alive()


def test_command_retransmission_dedup_is_on_the_wall_clock():
    """A retransmission is answered, not re-executed, however fast sim time runs.

    The GCS's retry timer is on the wall clock: with ``--speedup 0`` the sim may run 50×
    faster, and a dedup window on sim time (3 s) closed after 60 ms of wall time, so a
    retransmission was executed again.
    """
    wall = [100.0]
    b = Bench(wall=lambda: wall[0])
    b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    b.steps(2)
    first = b.command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, 47.3978, 8.5456, math.nan)
    out = b.steps(200)  # 4 s of sim time, no wall time
    again = b.command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, 47.3978, 8.5456, math.nan, confirmation=1)
    texts = [m.text for m in out + b.steps(2) if m.get_type() == "STATUSTEXT"]
    assert first == again == ACCEPTED
    assert sum("Going to" in t for t in texts) == 1, texts


def test_duplicated_and_reordered_command_frames_execute_once():
    b = Bench()
    gcs = Codec(*GCS)
    cmd = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0, 0,
                                         47.3978, 8.5456, math.nan)
    frame = gcs.encode(cmd)
    b.feed(frame)
    b.feed(frame)  # the link repeated the datagram (same MAVLink seq)
    b.sitl.serve_links()
    acks = [m for m in b.received() if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 2 and {a.result for a in acks} == {ACCEPTED}
    texts = [m.text for m in b.steps(1) if m.get_type() == "STATUSTEXT"]
    assert sum("Going to" in t for t in texts) == 1, texts
    # a retransmission that overtook its original: the original is then a repeat too
    orig2 = gcs.encode(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0,
                                                      0, 47.3979, 8.5456, math.nan))
    cmd2 = gcs.encode(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_REPOSITION, 1, -1, 0, 0,
                                                     0, 47.3979, 8.5456, math.nan))
    b.feed(cmd2)
    b.feed(orig2)
    b.sitl.serve_links()
    acks = [m for m in b.received() if m.get_type() == "COMMAND_ACK"]
    assert [a.result for a in acks] == [ACCEPTED, ACCEPTED]
    texts = [m.text for m in b.steps(1) if m.get_type() == "STATUSTEXT"]
    assert sum("Going to" in t for t in texts) == 1, texts
    # the same command sent afresh later (new MAVLink seq, confirmation 0) runs again, also
    # right after one that needed a retransmission
    b.feed(gcs.encode(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0,
                                                     0, 47.3979, 8.5456, math.nan)))
    b.sitl.serve_links()
    assert sum("Going to" in m.text for m in b.steps(1) if m.get_type() == "STATUSTEXT") == 1


# ---------------------------------------------------------------- generators
def _frame_v2(msg_id: int, payload: bytes, seq: int, src=GCS, crc_extra: int | None = None) -> bytes:
    """A MAVLink 2 frame with a correct CRC around any payload."""
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq & 0xFF, *src,
                         msg_id & 0xFFFF, msg_id >> 16)
    if crc_extra is None:
        cls = M.mavlink_map.get(msg_id)
        crc_extra = cls.crc_extra if cls else 0
    crc = M.x25crc(header[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


HANDLED_TYPES = [
    M.MAVLink_command_long_message, M.MAVLink_command_int_message, M.MAVLink_mission_count_message,
    M.MAVLink_mission_item_int_message, M.MAVLink_mission_item_message,
    M.MAVLink_mission_request_list_message, M.MAVLink_mission_request_int_message,
    M.MAVLink_mission_request_message, M.MAVLink_mission_ack_message,
    M.MAVLink_mission_clear_all_message, M.MAVLink_mission_set_current_message,
    M.MAVLink_param_request_list_message, M.MAVLink_param_request_read_message,
    M.MAVLink_param_set_message, M.MAVLink_set_position_target_global_int_message,
    M.MAVLink_set_position_target_local_ned_message, M.MAVLink_request_data_stream_message,
    M.MAVLink_timesync_message, M.MAVLink_set_mode_message, M.MAVLink_heartbeat_message,
]
COMMANDS = [M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND,
            M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_MISSION_START, M.MAV_CMD_DO_SET_MODE,
            M.MAV_CMD_DO_SET_STANDARD_MODE, M.MAV_CMD_DO_REPOSITION, M.MAV_CMD_DO_CHANGE_SPEED,
            M.MAV_CMD_DO_SET_HOME, M.MAV_CMD_DO_SET_MISSION_CURRENT, M.MAV_CMD_REQUEST_MESSAGE,
            M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_GET_MESSAGE_INTERVAL,
            M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, M.MAV_CMD_REQUEST_PROTOCOL_VERSION,
            M.MAV_CMD_PREFLIGHT_STORAGE, 31999, 0, 65535]
ALL_TYPES = [c for c in M.mavlink_map.values() if isinstance(c, type)]
_INT_RANGE = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535),
              "int16_t": (-32768, 32767), "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
              "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1)}
PARAM_NAMES = [b"FLY_KP_Z", b"AIR_MASS", b"SR_POSITION_HZ", b"FS_GCS_TIMEOUT", b"LIM_ALT_MAX",
               b"NAV_TKO_ALT", b"\xff\xfe", b"", b"X" * 16]


def _value(rng: random.Random, name: str, ftype: str, length: int):
    if length and ftype != "char":
        return [_value(rng, name, ftype, 0) for _ in range(length)]
    if ftype == "char":
        if name == "param_id" and rng.random() < 0.5:
            return rng.choice(PARAM_NAMES)
        return bytes(rng.randrange(256) for _ in range(rng.randrange(length + 1)))
    if ftype in ("float", "double"):
        r = rng.random()
        if r < 0.5:
            return rng.choice(NASTY)
        if r < 0.8:
            return rng.uniform(-100, 100)
        return struct.unpack("<f", rng.randbytes(4))[0]
    lo, hi = _INT_RANGE[ftype]
    if name in ("target_system",):
        return rng.choice((1, 1, 1, 0, 2, 255))
    if name in ("target_component",):
        return rng.choice((1, 1, 0, 190, 255))
    if name == "command":
        return rng.choice(COMMANDS)
    if name == "mission_type":
        return rng.choice((0, 0, 1, 2, 255, 7))
    if name in ("seq", "count", "param_index", "req_stream_id"):
        return rng.choice((0, 1, 2, 3, 5, hi, rng.randint(lo, hi)))
    if name in ("x", "y") and ftype == "int32_t":
        return rng.choice((LAT, LON, 0, lo, hi, rng.randint(lo, hi)))
    r = rng.random()
    if r < 0.3:
        return rng.choice((lo, hi, 0, 1))
    return rng.randint(lo, hi)


def random_message(rng: random.Random, any_type: bool = False):
    """A well-formed message with random (often absurd) field values."""
    cls = rng.choice(ALL_TYPES) if any_type else rng.choice(HANDLED_TYPES)
    names = list(cls.fieldnames)
    lengths = {n: cls.array_lengths[cls.ordered_fieldnames.index(n)] for n in names}
    values = [_value(rng, n, t, lengths[n]) for n, t in zip(names, cls.fieldtypes, strict=True)]
    return cls(*values)


def mutate(rng: random.Random, frame: bytes) -> bytes:
    """One byte-level mutation of a frame (or a few frames)."""
    data = bytearray(frame)
    kind = rng.randrange(8)
    if kind == 0 and data:  # flip 1-3 bits
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
    elif kind == 1:  # truncate
        data = data[: rng.randrange(len(data) + 1)]
    elif kind == 2:  # insert bytes
        i = rng.randrange(len(data) + 1)
        data[i:i] = rng.randbytes(rng.randint(1, 8))
    elif kind == 3 and data:  # delete bytes
        i = rng.randrange(len(data))
        del data[i : i + rng.randint(1, 6)]
    elif kind == 4:  # overwrite the length byte
        if len(data) > 1:
            data[1] = rng.randrange(256)
    elif kind == 5:  # random bytes
        data = bytearray(rng.randbytes(rng.randint(0, 300)))
    elif kind == 6:  # start markers everywhere
        data = bytearray(rng.choice((b"\xfd", b"\xfe")) * rng.randint(1, 40)) + data
    else:  # two frames glued, one of them cut
        data = data[: rng.randrange(len(data) + 1)] + bytes(frame)
    return bytes(data)


def random_payload_frame(rng: random.Random) -> bytes:
    """A frame with a valid CRC but random payload bytes (random length, v1 or v2)."""
    cls = rng.choice(HANDLED_TYPES)
    n = rng.randint(0, 60)
    payload = rng.randbytes(n)
    if rng.random() < 0.3 and cls.id < 256:  # MAVLink 1
        header = struct.pack("<BBBBBB", 0xFE, len(payload), rng.randrange(256), *GCS, cls.id)
        crc = M.x25crc(header[1:] + payload)
        crc.accumulate(bytes([cls.crc_extra]))
        return header + payload + struct.pack("<H", crc.crc)
    return _frame_v2(cls.id, payload, rng.randrange(256))


def fuzz_frames(seed: int, n: int):
    """``n`` hostile datagrams, reproducible from ``seed``; yields (kind, bytes)."""
    rng = random.Random(seed)
    gcs = Codec(*GCS)
    mav1 = M.MAVLink(None, srcSystem=255, srcComponent=190)
    for _ in range(n):
        r = rng.random()
        try:
            msg = random_message(rng, any_type=rng.random() < 0.1)
            frame = (msg.pack(mav1, force_mavlink1=True) if rng.random() < 0.15
                     else gcs.encode(msg))
        except (struct.error, TypeError, ValueError, OverflowError):
            continue  # pymavlink cannot encode that value: a peer could not send it either
        if r < 0.45:
            yield "valid", frame
        elif r < 0.85:
            yield "mutated", mutate(rng, frame)
        else:
            yield "crc-valid random payload", random_payload_frame(rng)


# -------------------------------------------------------------- property tests
finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=32)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cmd=st.sampled_from(COMMANDS), params=st.lists(finite_or_not | st.sampled_from(NASTY),
                                                      min_size=7, max_size=7),
       as_int=st.booleans(), frame=st.sampled_from([0, 3, 5, 6, 1, 255]))
def test_every_command_is_answered_with_one_ack(bench, cmd, params, as_int, frame):
    if as_int:
        x = int(params[4]) if math.isfinite(params[4]) and abs(params[4]) < 2**31 else LAT
        y = int(params[5]) if math.isfinite(params[5]) and abs(params[5]) < 2**31 else LON
        msg = M.MAVLink_command_int_message(1, 1, frame, cmd, 0, 0, *params[:4], x, y, params[6])
    else:
        msg = M.MAVLink_command_long_message(1, 1, cmd, 0, *params)
    replies = bench.send(msg)
    acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1 and acks[0].command == cmd
    assert acks[0].result in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_DENIED, M.MAV_RESULT_UNSUPPORTED,
                              M.MAV_RESULT_TEMPORARILY_REJECTED, M.MAV_RESULT_FAILED)
    bench.steps(1)
    assert np.isfinite(bench.vehicle.x).all()
    home = bench.vehicle.home  # (a GCS may move home anywhere on Earth, not beyond)
    assert -90 <= home.lat_deg <= 90 and -180 <= home.lon_deg <= 180 and -1000 <= home.alt_m <= 10000


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1))
def test_random_well_formed_messages_never_escape(bench, seed):
    rng = random.Random(seed)
    msgs = [random_message(rng) for _ in range(5)]
    try:
        data = Codec(*GCS).encode_all(msgs)
    except (struct.error, TypeError, ValueError, OverflowError):
        return
    bench.feed(data)
    bench.sitl.step()  # raises if anything escapes
    bench.received()
    assert np.isfinite(bench.vehicle.x).all()


# ------------------------------------------------------------------- the fuzz run
FUZZ_FRAMES = 100_000


def test_fuzz_100k_frames_in_process():
    """10⁵ hostile datagrams, 50 per control period; the vehicle steps on between them."""
    _fuzz(seed=2026, frames=FUZZ_FRAMES)


@pytest.mark.soak
def test_fuzz_soak_a_million_frames_in_process():
    _fuzz(seed=4052, frames=10 * FUZZ_FRAMES)


def _fuzz(seed: int, frames: int) -> None:
    b = Bench()
    b.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    b.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 5.0)
    kinds: dict[str, int] = {}
    beats = steps = sent = 0
    t0 = b.vehicle.time_s
    for kind, frame in fuzz_frames(seed=seed, n=int(frames * 1.02)):
        kinds[kind] = kinds.get(kind, 0) + 1
        b.feed(frame)
        sent += 1
        if sent % 50 == 0:
            b.sitl.step()
            steps += 1
            for m in b.received():
                beats += m.get_type() == "HEARTBEAT"
            assert np.isfinite(b.vehicle.x).all(), f"state not finite after {sent} frames"
        if sent >= frames:
            break
    assert sent == frames
    assert b.vehicle.time_s == pytest.approx(t0 + steps * 0.02, abs=0.05)
    assert beats >= steps * 0.02 - 2  # one a sim second, never stopped
    b.assert_alive(3.0)
    print(f"fuzzed {sent} frames: {kinds}; in {b.sitl.messages_in} decoded, "
          f"{b.sitl.rejected_messages} rejected by a handler, {b.link.codec.bad_frames} bad chunks")


def test_an_unencodable_reply_is_dropped_not_fatal(monkeypatch):
    """Defence in depth: a reply with a value its field cannot hold (a uint16 of -1) used to
    raise struct.error out of the loop and end the process."""
    b = Bench()
    monkeypatch.setattr(b.sitl.mav, "handle", lambda msg: [M.MAVLink_message_interval_message(-1, 0)])
    b.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    assert b.sitl.rejected_messages == 1
    monkeypatch.undo()
    b.assert_alive()


# ----------------------------------------------------------- over real UDP
UDP_FRAMES = 10_000


def test_fuzz_over_udp_against_the_process():
    """Hostile datagrams at a real ``amsim run``; it keeps beating and answering."""
    port = free_port(socket.SOCK_DGRAM)
    sitl = start_sitl("--out", f"udpin:127.0.0.1:{port}", speedup=5.0)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.5)
    rx = Codec()
    try:
        frames = list(fuzz_frames(seed=77, n=UDP_FRAMES + 200))[:UDP_FRAMES]
        assert len(frames) == UDP_FRAMES
        for i, (_, frame) in enumerate(frames):
            sock.sendto(frame, ("127.0.0.1", port))
            if i % 200 == 0:
                time.sleep(0.01)  # (socket buffers are small; the vehicle reads each pass)
        assert sitl.proc.poll() is None, sitl.proc.stderr.read()
        # afterwards: heartbeats, and a COMMAND_LONG answered
        gcs = Codec(*GCS)
        beats, acked = 0, False
        deadline = time.monotonic() + 30
        last_cmd = 0.0
        while time.monotonic() < deadline and not (beats >= 2 and acked):
            if time.monotonic() - last_cmd > 0.5:
                sock.sendto(gcs.encode(M.MAVLink_command_long_message(
                    1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                    0, 0, 0, 0, 0, 0)), ("127.0.0.1", port))
                last_cmd = time.monotonic()
            try:
                data = sock.recv(65535)
            except TimeoutError:
                continue
            for m in rx.parse(data, datagram=True):
                beats += m.get_type() == "HEARTBEAT"
                acked |= (m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_REQUEST_MESSAGE
                          and m.result == ACCEPTED)
        assert beats >= 2 and acked
        assert sitl.proc.poll() is None
    finally:
        sock.close()
        stop_sitl(sitl)
