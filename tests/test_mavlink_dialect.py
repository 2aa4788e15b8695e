"""Codec: MAVLink 2 encoding, sequence numbers, garbage tolerance."""

from hypothesis import given, settings
from hypothesis import strategies as st

from amsim.mavlink.dialect import Codec, mavlink, roundtrip


def heartbeat():
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def test_encode_is_mavlink2_with_ids_and_sequence():
    codec = Codec(1, 1)
    frames = [codec.encode(heartbeat()) for _ in range(300)]
    assert all(f[0] == 0xFD for f in frames)
    parsed = Codec(9, 9).parse(b"".join(frames))
    assert len(parsed) == 300
    assert [m.get_seq() for m in parsed[:3]] == [0, 1, 2]
    assert parsed[256].get_seq() == 0
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in parsed} == {(1, 1)}


def test_all_dialect_has_standard_mode_messages():
    assert mavlink.MAVLINK_MSG_ID_AVAILABLE_MODES == 435
    assert mavlink.MAVLINK_MSG_ID_CURRENT_MODE == 436
    assert mavlink.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR == 437


def test_roundtrip_keeps_fields_and_sender():
    msg = roundtrip(mavlink.MAVLink_param_set_message(1, 1, b"FLY_KP", 2.5, 9), 255, 190)
    assert msg.get_type() == "PARAM_SET"
    assert msg.param_id == "FLY_KP"
    assert msg.param_value == 2.5
    assert (msg.get_srcSystem(), msg.get_srcComponent()) == (255, 190)


def test_bad_crc_is_dropped_and_counted_then_next_frame_decodes():
    good = Codec(255, 190).encode(heartbeat())
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    codec = Codec()
    out = codec.parse(bytes(bad) + good)
    assert [m.get_type() for m in out] == ["HEARTBEAT"]
    assert codec.bad_frames >= 1


def test_fake_header_does_not_swallow_a_real_frame():
    good = Codec(255, 190).encode(heartbeat())
    codec = Codec()
    # 0xFD followed by a huge length: the real frame inside must still be found.
    out = codec.parse(b"\xfd\xff\x00" + good + bytes(300))
    assert [m.get_type() for m in out] == ["HEARTBEAT"]


def test_truncated_datagram_is_discarded_and_parser_recovers():
    good = Codec(255, 190).encode(heartbeat())
    codec = Codec()
    assert codec.parse(good[:7], datagram=True) == []
    assert codec.bad_frames >= 1
    assert len(codec.parse(good, datagram=True)) == 1


def test_split_stream_frame_is_reassembled():
    good = Codec(255, 190).encode(heartbeat())
    codec = Codec()
    assert codec.parse(good[:5]) == []
    assert len(codec.parse(good[5:])) == 1


def test_mavlink1_frame_is_read():
    mav1 = mavlink.MAVLink(None, 255, 190)
    frame = heartbeat().pack(mav1, force_mavlink1=True)
    assert frame[0] == 0xFE
    assert [m.get_type() for m in Codec().parse(frame)] == ["HEARTBEAT"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=400), max_size=8), st.booleans())
def test_random_bytes_never_raise(chunks, datagram):
    codec = Codec()
    for chunk in chunks:
        for msg in codec.parse(chunk, datagram=datagram):
            assert msg.get_type() not in ("BAD_DATA",)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), st.binary(max_size=300))
def test_valid_frame_survives_surrounding_garbage_in_a_datagram(before, after):
    good = Codec(255, 190).encode(heartbeat())
    codec = Codec()
    out = codec.parse(before + good + after, datagram=True)
    assert any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 255 for m in out)
