"""The codec's own MAVLink 2 packer gives pymavlink's frames byte for byte."""

from __future__ import annotations

import random
import struct

import pytest

from amsim.mavlink import dialect
from amsim.mavlink.dialect import Codec, mavlink

CLASSES = sorted({c for c in mavlink.mavlink_map.values()}, key=lambda c: c.id)


def _decoded(cls, rng: random.Random, zeros: bool = False):
    """A message of ``cls`` as a link delivers it: decoded from random (or zero) payload bytes."""
    size = cls.unpacker.size
    payload = bytes(size) if zeros else bytes(rng.randrange(256) for _ in range(size))
    sender = mavlink.MAVLink(None, srcSystem=7, srcComponent=3)
    header = dialect._HEADER_V2.pack(253, size, 0, 0, 0, 7, 3, cls.id & 0xFFFF, cls.id >> 16)
    crc = mavlink.x25crc(header[1:] + payload)
    crc.accumulate(bytes((cls.crc_extra,)))
    frame = header + payload + bytes((crc.crc & 0xFF, crc.crc >> 8))
    return sender.decode(bytearray(frame))


@pytest.mark.skipif(dialect._mcrf4xx is None, reason="pymavlink without its C CRC: packs itself")
@pytest.mark.parametrize("zeros", [False, True])
def test_every_message_of_the_dialect_packs_as_pymavlink_packs_it(zeros):
    rng = random.Random(7)
    codec = Codec(42, 1)
    reference = mavlink.MAVLink(None, srcSystem=42, srcComponent=1)
    fast = 0
    for cls in CLASSES:
        for _ in range(1 if zeros else 3):
            msg = _decoded(cls, rng, zeros)
            reference.seq = codec.seq
            try:
                expected = msg.pack(reference)
            except struct.error:  # pymavlink cannot either (TEST_TYPES' char of a zero byte)
                with pytest.raises(struct.error):
                    codec.encode(msg)
                continue
            assert codec.encode(msg) == expected, cls.msgname
        fast += dialect._field_values(cls) is not None
    assert fast >= len(CLASSES) - 1  # all but the hand-written PROTOCOL_VERSION


def test_built_telemetry_and_text_pack_as_pymavlink_packs_them():
    codec = Codec(1, 1)
    reference = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [mavlink.MAVLink_heartbeat_message(10, 8, 1, 65536, 3, 3),
            mavlink.MAVLink_statustext_message(6, b"Armed"),
            mavlink.MAVLink_statustext_message(4, b"x" * 50),
            mavlink.MAVLink_battery_status_message(0, 0, 1, 2500, [4000] * 3 + [65535] * 7, 120,
                                                   3, -1, 97),
            mavlink.MAVLink_attitude_message(1234, 0.1, -0.2, 3.0, 0.0, 0.0, -0.0),
            mavlink.MAVLink_param_value_message(b"ATC_RAT_RLL_P", 0.15, 9, 120, 7),
            dialect.ProtocolVersionMessage(200, 200, 200, [0] * 8, [1] * 8)]
    for msg in msgs * 2:
        reference.seq = codec.seq
        assert codec.encode(msg) == msg.pack(reference), msg.get_type()
    # what the codec sends still parses
    assert [m.get_type() for m in Codec().parse(codec.encode_all(msgs))] == [m.get_type() for m in msgs]


def test_a_field_pymavlink_cannot_pack_fails_the_same_way():
    codec = Codec(1, 1)
    msg = mavlink.MAVLink_battery_status_message(0, 0, 1, 2500, [4000] * 3, 120, 3, -1, 97)
    with pytest.raises(IndexError):  # pymavlink's own error: voltages has 10 entries
        msg.pack(mavlink.MAVLink(None))
    with pytest.raises(IndexError):
        codec.encode(msg)


def test_the_fast_packer_runs_only_on_the_pymavlink_releases_it_was_checked_against():
    version = dialect._pymavlink_version()
    lo, hi = dialect.PACKER_CHECKED
    assert (dialect._mcrf4xx is not None and lo <= version < hi) == dialect.FAST_PACKER
    # pyproject.toml bounds pymavlink to the same releases
    import tomllib
    from pathlib import Path

    deps = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    spec = next(d for d in deps["project"]["dependencies"] if d.startswith("pymavlink"))
    assert f">={'.'.join(map(str, lo))}" in spec and f"<{'.'.join(map(str, hi[:2]))}" in spec


def test_without_the_fast_packer_frames_are_pymavlinks_own(monkeypatch):
    monkeypatch.setattr(dialect, "FAST_PACKER", False)
    monkeypatch.setattr(dialect, "_fast_fields", {})
    rng = random.Random(3)
    codec = Codec(9, 1)
    reference = mavlink.MAVLink(None, srcSystem=9, srcComponent=1)
    for cls in CLASSES[:80]:
        msg = _decoded(cls, rng)
        reference.seq = codec.seq
        try:
            expected = msg.pack(reference)
        except struct.error:
            continue
        assert codec.encode(msg) == expected, cls.msgname
        assert dialect._field_values(cls) is None  # pymavlink packed it


def test_the_parser_reads_what_pymavlinks_own_parser_reads_in_any_chunking():
    rng = random.Random(11)
    sender = Codec(5, 1)
    frames = [sender.encode(_decoded(cls, rng)) for cls in CLASSES[:120]
              if cls is not dialect.ProtocolVersionMessage]
    stream = b"".join(frames)
    reference = mavlink.MAVLink(None)
    expected = [(m.get_type(), m.get_seq()) for m in reference.parse_buffer(stream) or []]
    codec = Codec(1, 1)
    got, i = [], 0
    while i < len(stream):
        step = rng.randrange(1, 300)
        got += [(m.get_type(), m.get_seq()) for m in codec.parse(stream[i:i + step])]
        i += step
    assert got == expected and len(got) == len(frames)
