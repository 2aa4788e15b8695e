"""Telemetry packed from its builders' arguments (amsim.mavlink.frames) is, byte for byte, what
pymavlink sends for the same message: every message the vehicle streams, signed and unsigned,
on the ground, in the air, with a fence and a mission."""

from __future__ import annotations

import pytest

from amsim.geo import Home
from amsim.mavlink import telemetry
from amsim.mavlink.dialect import FAST_PACKER, Codec, mavlink
from amsim.mavlink.frames import Kind, materialize
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.signing import SigningState
from amsim.mavlink.streams import ON_REQUEST
from amsim.mavlink.vehicle import MavlinkVehicle
from amsim.params import Params
from amsim.sensors import SensorConfig
from amsim.vehicle import Vehicle

M = mavlink
KEY = bytes(range(1, 33))


def _streamed_builders(mav: MavlinkVehicle) -> dict[int, tuple[Kind, object]]:
    return mav._fields  # the adapter's own table: what tick_outgoing packs


def _vehicles() -> list[tuple[str, Vehicle, MavlinkVehicle]]:
    """A vehicle in several states: at rest, climbing in the air, with a fence and a mission."""
    out = []
    v = Vehicle(Params(), Home(), sensors=SensorConfig(seed=3))
    v.advance()
    out.append(("on the ground", v, MavlinkVehicle(v, 7)))
    v = Vehicle(Params(), Home(), sensors=SensorConfig(seed=4))
    v.advance()
    assert v.arm(force=True).ok and v.takeoff(3.0).ok
    for _ in range(100):
        v.advance()
    out.append(("climbing", v, MavlinkVehicle(v, 200)))
    v = Vehicle(Params(), Home(lat_deg=-33.9, lon_deg=151.2), sensors=SensorConfig(seed=5))
    v.advance()
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    v.set_mission((MissionItem(seq=0, frame=rel, command=M.MAV_CMD_NAV_TAKEOFF, z=5.0),
                   MissionItem(seq=1, frame=rel, command=M.MAV_CMD_NAV_WAYPOINT, x=-339001000,
                               y=1512001000, z=5.0)))
    out.append(("a mission, the southern hemisphere", v, MavlinkVehicle(v, 255)))
    return out


def _pymavlink(msg, system_id: int, seq: int, signing: tuple[int, int] | None = None) -> bytes:
    ref = M.MAVLink(None, srcSystem=system_id, srcComponent=1)
    ref.seq = seq
    if signing is not None:
        ref.signing.secret_key, ref.signing.sign_outgoing = KEY, True
        ref.signing.link_id, ref.signing.timestamp = signing
    return msg.pack(ref)


@pytest.mark.skipif(not FAST_PACKER, reason="the codec packs through pymavlink itself")
@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_every_streamed_message_packs_as_pymavlink_packs_it(signed):
    seen = set()
    for _name, v, mav in _vehicles():
        state = SigningState(KEY if signed else None, clock=lambda: 1.7e9)
        codec = Codec(mav.system_id, 1, signing=state, link_id=3)
        for _ in range(3):  # three sequence numbers
            for mid, (kind, fields) in _streamed_builders(mav).items():
                args = fields(v)
                seq = codec.seq
                frame = codec.encode((kind, args))
                stamp = (3, state.timestamp) if signed else None
                assert frame == _pymavlink(kind.message(args), mav.system_id, seq, stamp), kind.name
                if mid != M.MAVLINK_MSG_ID_SYSTEM_TIME:  # (the host's clock: built anew, it moved)
                    assert frame == _pymavlink(mav.build(mid), mav.system_id, seq, stamp), kind.name
                (back,) = Codec(signing=SigningState(KEY, clock=lambda: 1.7e9)).parse(frame)
                assert back.get_type() == kind.name and back.get_signed() == signed
                seen.add(mid)
    # every message the vehicle streams by default, and the truth on request
    defaults = set(mav.streams.intervals_s()) - {M.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR,
                                                  M.MAVLINK_MSG_ID_CURRENT_MODE}
    assert defaults | ON_REQUEST <= seen


@pytest.mark.skipif(not FAST_PACKER, reason="the codec packs through pymavlink itself")
def test_tick_outgoing_sends_the_bytes_tick_sends():
    """The loop's path (pairs) and the message path (tick) give the same datagrams, period by
    period, for a climbing vehicle with the truth streamed too."""
    def run(packed: bool) -> list[bytes]:
        v = Vehicle(Params(), Home(), sensors=SensorConfig(seed=9))
        mav = MavlinkVehicle(v, 4, wall_clock=lambda: 0.0)
        mav.streams.set_interval(M.MAVLINK_MSG_ID_SIM_STATE, 40000)
        mav.streams.set_interval(M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 100000)
        mav.streams.set_interval(M.MAVLINK_MSG_ID_SYSTEM_TIME, -1)  # the host's clock
        codec = Codec(4, 1)
        v.advance()
        assert v.arm(force=True).ok and v.takeoff(2.0).ok
        out = []
        for _ in range(120):
            v.advance()
            items = mav.tick_outgoing() if packed else mav.tick()
            out.append(codec.encode_all(items))
        return out

    fast, slow = run(True), run(False)
    assert fast == slow
    assert sum(len(d) for d in fast) > 120 * 60


def test_materialize_gives_the_messages_and_keeps_messages():
    v = Vehicle(Params(), Home())
    v.advance()
    kind, fields = telemetry.attitude.kind, telemetry.attitude.fields
    text = M.MAVLink_statustext_message(6, b"hello", 0, 0)
    att, same = materialize([(kind, fields(v)), text])
    assert same is text
    assert att.get_type() == "ATTITUDE" and att.time_boot_ms == telemetry.boot_ms(v)
    assert (att.roll, att.pitch) == (v.nav.estimate[3], v.nav.estimate[4])


def test_every_builder_gives_its_message_as_the_adapter_asks_for_it():
    """The adapter's builders (keyword arguments too: AUTOPILOT_VERSION's ``ftp``) give the
    message of their kind, with the arguments their fields give."""
    v = Vehicle(Params(), Home())
    v.advance()
    mav = MavlinkVehicle(v, 9)
    mav.log_services = object()  # (only whether there is one: FTP advertised)
    msg = mav.build(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert msg.get_type() == "AUTOPILOT_VERSION" and msg.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP
    assert telemetry.autopilot_version(9, ftp=False).capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP == 0
    for mid, builder in telemetry.VEHICLE_BUILDERS.items():
        msg = mav.build(mid)
        assert msg.get_msgId() == mid
        if isinstance(builder, telemetry.Streamed):
            assert msg.pack(M.MAVLink(None)) == builder.kind.message(builder.fields(v)).pack(
                M.MAVLink(None)), builder.__name__


def test_a_class_with_text_fields_is_not_a_kind():
    with pytest.raises(ValueError, match="STATUSTEXT"):
        Kind(M.MAVLink_statustext_message)
    assert Kind(M.MAVLink_heartbeat_message).payload((1, 2, 3, 4, 5, 3)) == \
        M.MAVLink_heartbeat_message(1, 2, 3, 4, 5, 3).pack(M.MAVLink(None))[10:-2]


def test_a_short_array_fails_as_pymavlink_fails():
    kind = telemetry.battery_status.kind
    args = (0, 0, 1, 2500, [4000] * 3, 120, 3, -1, 97)
    with pytest.raises(IndexError):
        kind.message(args).pack(M.MAVLink(None))
    with pytest.raises(IndexError):
        Codec(1, 1).encode((kind, args))
