"""Mission protocol server: uploads, downloads, retries, validation, concurrency."""

import dataclasses
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from amsim.mavlink.dialect import mavlink, roundtrip
from amsim.mavlink.mission_items import MissionItem, validate_items
from amsim.mavlink.mission_protocol import MissionServer, TransferState

M = mavlink
MISSION, FENCE, RALLY = (
    M.MAV_MISSION_TYPE_MISSION,
    M.MAV_MISSION_TYPE_FENCE,
    M.MAV_MISSION_TYPE_RALLY,
)
LAT, LON = 473977420, 85455940  # degE7


def wp(seq, lat=LAT, lon=LON, alt=10.0, command=M.MAV_CMD_NAV_WAYPOINT, frame=3, **kw):
    return MissionItem(seq=seq, frame=frame, command=command, x=lat, y=lon, z=alt, **kw)


def sample_items(mission_type):
    if mission_type == MISSION:
        return [
            wp(0, command=M.MAV_CMD_NAV_TAKEOFF, current=1),
            wp(1, lat=LAT + 1000),
            MissionItem(2, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=3.0),
            wp(3, command=M.MAV_CMD_NAV_LOITER_TIME, param1=5.0),
            MissionItem(4, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=1, param2=2),
            wp(5, command=M.MAV_CMD_NAV_LAND, alt=0.0),
        ]
    if mission_type == FENCE:
        v = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
        corners = [(0, 0), (0, 5000), (5000, 5000), (5000, 0)]
        items = [
            MissionItem(i, 5, v, param1=4, x=LAT + a, y=LON + b, mission_type=FENCE)
            for i, (a, b) in enumerate(corners)
        ]
        items.append(
            MissionItem(
                4, 5, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, param1=20.0, x=LAT, y=LON, mission_type=FENCE
            )
        )
        return items
    return [
        MissionItem(i, 6, M.MAV_CMD_NAV_RALLY_POINT, x=LAT + 100 * i, y=LON, z=15.0, mission_type=RALLY)
        for i in range(3)
    ]


class InProcessGcs:
    """A pretend ground station: builds messages and passes them through the wire."""

    def __init__(self, server, sysid=255, compid=190):
        self.server, self.sysid, self.compid = server, sysid, compid

    def send(self, msg, now_s=0.0):
        wire = roundtrip(msg, self.sysid, self.compid)
        return [roundtrip(r, 1, 1) for r in self.server.handle(wire, now_s)]

    def count(self, n, mission_type=MISSION, now_s=0.0):
        return self.send(M.MAVLink_mission_count_message(1, 1, n, mission_type), now_s)

    def item(self, item, now_s=0.0, legacy=False):
        msg = item.to_mission_item(1, 1) if legacy else item.to_mission_item_int(1, 1)
        return self.send(msg, now_s)

    def upload(self, items, mission_type=MISSION, legacy=False):
        """Answer every request; return the final ACK."""
        replies = self.count(len(items), mission_type)
        for _ in range(len(items) + 1):
            assert len(replies) == 1
            r = replies[0]
            if r.get_type() == "MISSION_ACK":
                return r
            # the first request is always _INT; a legacy uploader then gets legacy ones
            expected = "MISSION_REQUEST" if legacy and r.seq > 0 else "MISSION_REQUEST_INT"
            assert r.get_type() == expected
            assert r.mission_type == mission_type
            assert (r.target_system, r.target_component) == (self.sysid, self.compid)
            replies = self.item(dataclasses.replace(items[r.seq], seq=r.seq), legacy=legacy)
        raise AssertionError("no ACK")

    def download(self, mission_type=MISSION, legacy=False):
        (count,) = self.send(M.MAVLink_mission_request_list_message(1, 1, mission_type))
        assert count.get_type() == "MISSION_COUNT"
        assert count.mission_type == mission_type
        items = []
        for seq in range(count.count):
            cls = M.MAVLink_mission_request_message if legacy else (M.MAVLink_mission_request_int_message)
            (reply,) = self.send(cls(1, 1, seq, mission_type))
            assert reply.get_type() == ("MISSION_ITEM" if legacy else "MISSION_ITEM_INT")
            items.append(MissionItem.from_message(reply))
        assert self.send(M.MAVLink_mission_ack_message(1, 1, 0, mission_type)) == []
        return items


def test_upload_download_round_trip_each_type():
    changed = []
    server = MissionServer(on_changed=lambda t, items: changed.append((t, items)))
    gcs = InProcessGcs(server)
    for mission_type in (MISSION, FENCE, RALLY):
        items = sample_items(mission_type)
        ack = gcs.upload(items, mission_type)
        assert ack.type == M.MAV_MISSION_ACCEPTED
        assert ack.mission_type == mission_type
        assert list(server.items(mission_type)) == items
        assert gcs.download(mission_type) == items
    assert [t for t, _ in changed] == [MISSION, FENCE, RALLY]
    # each type keeps its own list
    assert len(server.items(MISSION)) == 6 and len(server.items(RALLY)) == 3


def test_legacy_mission_item_upload_and_legacy_download():
    server = MissionServer()
    gcs = InProcessGcs(server)
    items = sample_items(MISSION)
    ack = gcs.upload(items, legacy=True)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    stored = server.items()
    for a, b in zip(stored, items, strict=True):
        assert a.command == b.command and a.frame == b.frame
        assert abs(a.x - b.x) <= 40 and abs(a.y - b.y) <= 40  # float32 degrees: ~0.4 m
    down = gcs.download(legacy=True)
    assert [d.command for d in down] == [i.command for i in items]
    assert all(abs(d.x - i.x) <= 40 for d, i in zip(down, items, strict=True))


def test_re_requests_every_interval_until_timeout_without_progress_then_cancels():
    """Re-requests at the 0.5 s interval go on while items come; only 8 s without a new
    item cancel the upload (ArduPilot's upload_timeout_ms), whatever the number of
    re-requests."""
    server = MissionServer(retry_interval_s=0.5, timeout_s=8.0)
    gcs = InProcessGcs(server)
    (req,) = gcs.count(2, now_s=10.0)
    assert req.seq == 0
    assert server.tick(10.3) == []
    (again,) = server.tick(10.5)
    assert again.get_type() == "MISSION_REQUEST_INT" and again.seq == 0
    (req1,) = gcs.item(sample_items(MISSION)[0], now_s=17.9)  # progress just in time
    assert req1.seq == 1
    assert server.tick(18.0) == []
    re_requests = []
    for i in range(1, 15):  # up to 8 s after the last new item
        re_requests += server.tick(18.4 + 0.5 * i)
    assert len(re_requests) == 14 and {(m.get_type(), m.seq) for m in re_requests} == {
        ("MISSION_REQUEST_INT", 1)}
    assert server.state() is TransferState.RECEIVING
    (cancel,) = server.tick(25.9)
    assert cancel.get_type() == "MISSION_ACK"
    assert cancel.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert (cancel.target_system, cancel.target_component) == (255, 190)
    assert server.state() is TransferState.IDLE
    assert server.items() == ()


def test_cancel_is_repeated_until_the_gcs_moves_on():
    """A ground station that never re-sends must still learn of the cancel: the vehicle
    sends it ack_repeats more times, one per re-request interval, then stops."""
    server = MissionServer(timeout_s=8.0, ack_repeats=5)
    gcs = InProcessGcs(server)
    gcs.count(4, now_s=0.0)
    out = []
    for i in range(1, 60):
        out += [m for m in server.tick(i * 0.5) if m.get_type() == "MISSION_ACK"]
    assert [m.type for m in out] == [M.MAV_MISSION_OPERATION_CANCELLED] * 6
    # one that moves on (here: a download) stops the repeats at once
    gcs.count(4, now_s=100.0)
    for i in range(1, 17):
        server.tick(100.0 + i * 0.5)
    assert server.state() is TransferState.IDLE
    gcs.send(M.MAVLink_mission_request_list_message(1, 1, MISSION), now_s=108.1)
    assert [m for m in server.tick(108.6) + server.tick(109.1)
            if m.get_type() == "MISSION_ACK"] == []
    # and a late copy of an item of that upload, arriving after, is not answered either
    assert gcs.item(sample_items(MISSION)[0], now_s=109.2) == []


def test_items_of_a_cancelled_upload_get_the_cancel_at_once():
    """The GCS that missed the cancel re-sends the item it sent last (the one before the
    item waited for, or that one): each copy fetches OPERATION_CANCELLED; an earlier item
    only from its second copy (one late duplicate is not answered)."""
    server = MissionServer(timeout_s=8.0, ack_repeats=0)
    gcs = InProcessGcs(server)
    items = sample_items(MISSION)
    gcs.count(6)
    for it in items[:3]:
        gcs.item(it)
    (cancel,) = server.tick(9.0)
    assert cancel.type == M.MAV_MISSION_OPERATION_CANCELLED
    for seq in (2, 3, 3, 2):
        (ack,) = gcs.item(items[seq], now_s=9.1)
        assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert gcs.item(items[0], now_s=9.2) == []
    (ack,) = gcs.item(items[0], now_s=9.3)
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert gcs.item(items[4], now_s=9.4) == []  # never requested: not that upload
    assert InProcessGcs(server, 254).item(items[2], now_s=9.5) == []  # another GCS


def test_final_ack_repeated_only_after_a_lossy_upload():
    """On a clean link the final ACK goes once, as ArduPilot sends it; after an upload that
    needed a re-request (or got an item out of order) it is repeated until the GCS moves
    on, so a GCS that never re-sends its last item learns the result."""
    items = sample_items(RALLY)
    clean = MissionServer(ack_repeats=5)
    InProcessGcs(clean).upload(items, RALLY)
    assert [m for i in range(1, 20) for m in clean.tick(i * 0.5)] == []

    lossy = MissionServer(ack_repeats=5)
    gcs = InProcessGcs(lossy)
    gcs.count(3, RALLY, now_s=0.0)
    (again,) = lossy.tick(0.6)  # the first request went missing
    assert again.seq == 0
    for it in items[:2]:
        gcs.item(it, now_s=0.7)
    (ack,) = gcs.item(items[2], now_s=0.8)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    repeats = [m for i in range(2, 20) for m in lossy.tick(i * 0.5)]
    assert [(m.get_type(), m.type, m.mission_type) for m in repeats] == [
        ("MISSION_ACK", M.MAV_MISSION_ACCEPTED, RALLY)] * 5
    # a GCS that got it and goes on (its next message) stops the repeats
    gcs.count(3, RALLY, now_s=20.0)
    (again,) = lossy.tick(20.6)
    for it in items:
        gcs.item(it, now_s=20.7)
    gcs.send(M.MAVLink_mission_request_list_message(1, 1, MISSION), now_s=20.8)
    assert [m for i in range(42, 60) for m in lossy.tick(i * 0.5)] == []
    # another GCS's messages do not
    gcs.count(3, RALLY, now_s=40.0)
    lossy.tick(40.6)
    for it in items:
        gcs.item(it, now_s=40.7)
    InProcessGcs(lossy, 254).send(M.MAVLink_mission_request_list_message(1, 1, RALLY), now_s=40.8)
    assert len([m for i in range(82, 100) for m in lossy.tick(i * 0.5)]) == 5


def test_accepted_ack_from_the_gcs_does_not_end_an_upload():
    """MISSION_ACK ACCEPTED from a ground station ends its download; a late copy arriving
    during its next upload must not cancel that upload (only an error ACK does)."""
    server = MissionServer()
    gcs = InProcessGcs(server)
    items = sample_items(MISSION)
    gcs.upload(items)
    assert gcs.download() == items  # ends with MISSION_ACK ACCEPTED
    (req,) = gcs.count(len(items))
    assert gcs.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, MISSION)) == []
    assert server.state() is TransferState.RECEIVING
    (again,) = server.tick(1.0)
    assert again.seq == req.seq == 0


def test_out_of_sequence_item_is_re_requested():
    server = MissionServer()
    gcs = InProcessGcs(server)
    items = sample_items(RALLY)
    gcs.count(3, RALLY)
    (r,) = gcs.item(items[1])
    assert r.get_type() == "MISSION_REQUEST_INT" and r.seq == 0
    (r,) = gcs.item(items[0])
    assert r.seq == 1
    (r,) = gcs.item(items[0])  # duplicate
    assert r.seq == 1
    gcs.item(items[1])
    (ack,) = gcs.item(items[2])
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert list(server.items(RALLY)) == items


def test_invalid_item_keeps_old_mission_with_exact_result():
    server = MissionServer()
    gcs = InProcessGcs(server)
    good = sample_items(MISSION)
    assert gcs.upload(good).type == M.MAV_MISSION_ACCEPTED
    cases = [
        (wp(1, command=M.MAV_CMD_NAV_SPLINE_WAYPOINT), M.MAV_MISSION_UNSUPPORTED),
        (wp(1, frame=M.MAV_FRAME_LOCAL_NED), M.MAV_MISSION_UNSUPPORTED_FRAME),
        (wp(1, lat=910_000_000), M.MAV_MISSION_INVALID_PARAM5_X),
        (wp(1, lon=-1_810_000_000), M.MAV_MISSION_INVALID_PARAM6_Y),
        (wp(1, alt=math.nan), M.MAV_MISSION_INVALID_PARAM7),
        (MissionItem(1, 2, M.MAV_CMD_DO_JUMP, param1=9), M.MAV_MISSION_INVALID_PARAM1),
        (MissionItem(1, 2, M.MAV_CMD_DO_JUMP, param1=1), M.MAV_MISSION_INVALID_PARAM1),
        (MissionItem(1, 2, M.MAV_CMD_DO_CHANGE_SPEED, param2=-3), M.MAV_MISSION_INVALID_PARAM2),
        (MissionItem(1, 2, M.MAV_CMD_NAV_DELAY, param1=-5), M.MAV_MISSION_INVALID_PARAM1),
        (wp(1, command=M.MAV_CMD_NAV_LOITER_TIME, param1=-1), M.MAV_MISSION_INVALID_PARAM1),
        (MissionItem(1, 2, M.MAV_CMD_DO_SET_MODE, param1=1, param2=99), M.MAV_MISSION_INVALID_PARAM2),
    ]
    for bad, result in cases:
        items = [good[0], bad, good[5]]
        ack = gcs.upload(items)
        assert ack.type == result, (bad, ack.type)
        assert list(server.items()) == good
        assert server.last_rejection[1] == result
        assert server.last_rejection[2] == 1
        assert server.last_rejection[3].startswith("item 1")


def test_items_without_a_position_accept_nan_in_unused_fields():
    """MAVSDK's Mission plugin sends DO_CHANGE_SPEED with x = y = 0, z = NaN in frame 2 (it
    was refused: "altitude not finite"); ArduPilot and PX4 ignore the unused fields."""
    server = MissionServer()
    gcs = InProcessGcs(server)
    nan = math.nan
    positionless = [
        MissionItem(1, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=2.5,
                    param3=-1, z=nan),
        MissionItem(2, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_CHANGE_SPEED, param2=1,
                    x=2**31 - 1, y=2**31 - 1, z=nan),  # legacy NaN lat/lon saturate there
        MissionItem(3, M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_DELAY, param1=1, param2=nan, z=nan),
        MissionItem(4, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=0, param2=1, z=nan),
        MissionItem(5, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_SET_MODE, param1=1, param2=16, z=nan),
        MissionItem(6, M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, z=nan),
    ]
    items = [wp(0), *positionless]
    assert gcs.upload(items).type == M.MAV_MISSION_ACCEPTED
    assert len(server.items()) == len(items)
    # an item that goes somewhere still needs a finite altitude
    assert gcs.upload([wp(0), wp(1, alt=nan)]).type == M.MAV_MISSION_INVALID_PARAM7
    assert len(server.items()) == len(items)


def test_legacy_nan_latitude_is_param5_error():
    server = MissionServer()
    gcs = InProcessGcs(server)
    gcs.count(1)
    msg = M.MAVLink_mission_item_message(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, math.nan, 8.5, 10, 0)
    (ack,) = gcs.send(msg)
    assert ack.type == M.MAV_MISSION_INVALID_PARAM5_X


def test_second_gcs_upload_is_denied_and_not_merged():
    server = MissionServer()
    a, b = InProcessGcs(server, 255, 190), InProcessGcs(server, 254, 190)
    items = sample_items(MISSION)
    a.count(len(items))
    a.item(items[0])
    (denied,) = b.count(2)
    assert denied.get_type() == "MISSION_ACK" and denied.type == M.MAV_MISSION_DENIED
    assert (denied.target_system, denied.target_component) == (254, 190)
    assert b.item(wp(1)) == []  # B's items are not merged into A's upload
    (clear_denied,) = b.send(M.MAVLink_mission_clear_all_message(1, 1, MISSION))
    assert clear_denied.type == M.MAV_MISSION_DENIED
    replies = []
    for it in items[1:]:
        replies = a.item(it)
    assert replies[0].type == M.MAV_MISSION_ACCEPTED
    assert list(server.items()) == items
    assert b.upload(items[:1]).type == M.MAV_MISSION_ACCEPTED  # free again


def test_no_space():
    server = MissionServer(max_items=5)
    (ack,) = InProcessGcs(server).count(6)
    assert ack.type == M.MAV_MISSION_NO_SPACE
    assert server.state() is TransferState.IDLE
    (ack,) = InProcessGcs(MissionServer()).count(10001)
    assert ack.type == M.MAV_MISSION_NO_SPACE


def test_count_zero_and_clear_all():
    changed = []
    server = MissionServer(on_changed=lambda t, items: changed.append((t, items)))
    gcs = InProcessGcs(server)
    for t in (MISSION, FENCE, RALLY):
        gcs.upload(sample_items(t), t)
    (ack,) = gcs.count(0, RALLY)
    assert ack.type == M.MAV_MISSION_ACCEPTED and server.items(RALLY) == ()
    (ack,) = gcs.send(M.MAVLink_mission_clear_all_message(1, 1, FENCE))
    assert ack.type == M.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
    assert server.items(FENCE) == () and len(server.items(MISSION)) == 6
    (ack,) = gcs.send(M.MAVLink_mission_clear_all_message(1, 1, M.MAV_MISSION_TYPE_ALL))
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert all(server.items(t) == () for t in (MISSION, FENCE, RALLY))
    assert changed[-1] == (RALLY, ())


def test_lost_final_ack_is_repeated():
    server = MissionServer()
    gcs = InProcessGcs(server)
    items = sample_items(RALLY)
    gcs.upload(items, RALLY)
    (ack,) = gcs.item(items[-1])  # GCS did not get the ACK and resends the last item
    assert ack.get_type() == "MISSION_ACK" and ack.type == M.MAV_MISSION_ACCEPTED


def test_gcs_can_cancel_upload_with_ack():
    server = MissionServer()
    gcs = InProcessGcs(server)
    gcs.count(3)
    gcs.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, MISSION))
    assert server.state() is TransferState.IDLE
    assert server.tick(100.0) == []


def test_download_out_of_range_and_other_target_ignored():
    server = MissionServer()
    gcs = InProcessGcs(server)
    (ack,) = gcs.send(M.MAVLink_mission_request_int_message(1, 1, 0, MISSION))
    assert ack.type == M.MAV_MISSION_INVALID_SEQUENCE
    assert gcs.send(M.MAVLink_mission_count_message(7, 1, 3, MISSION)) == []
    assert gcs.send(M.MAVLink_mission_request_list_message(1, 5, MISSION)) == []


def test_local_replace_renumbers_and_validates():
    server = MissionServer()
    items = sample_items(MISSION)
    shifted = [dataclasses.replace(i, seq=i.seq + 10) for i in items]
    assert server.replace(MISSION, shifted)[0] == M.MAV_MISSION_ACCEPTED
    assert [i.seq for i in server.items()] == list(range(6))
    result = server.replace(MISSION, [wp(0, command=999)])
    assert result[0] == M.MAV_MISSION_UNSUPPORTED and len(server.items()) == 6


def test_mission_item_conversions_round_trip():
    item = wp(3, lat=-337_000_123, lon=1_511_234_567, alt=12.5, param4=math.nan)
    back = MissionItem.from_message(roundtrip(item.to_mission_item_int(1, 1)))
    assert back.x == item.x and back.y == item.y and back.z == item.z
    assert math.isnan(back.param4)
    legacy = MissionItem.from_message(roundtrip(item.to_mission_item(1, 1)))
    assert abs(legacy.x - item.x) < 10 and abs(legacy.y - item.y) < 100
    assert abs(item.lat_deg - (-33.7000123)) < 1e-9


def test_validate_items_fence_polygons_and_rally():
    fence = sample_items(FENCE)
    assert validate_items(fence, FENCE)[0] == M.MAV_MISSION_ACCEPTED
    broken = fence[:2] + fence[3:]  # 4-vertex polygon with only 3 vertices
    result, index, reason = validate_items(broken, FENCE)
    assert result == M.MAV_MISSION_INVALID_PARAM1 and index == 3 and "polygon" in reason
    two = [MissionItem(i, 5, 5001, param1=2, x=LAT, y=LON, mission_type=FENCE) for i in range(2)]
    assert validate_items(two, FENCE)[0] == M.MAV_MISSION_INVALID_PARAM1
    circle = [MissionItem(0, 5, 5003, param1=0.0, x=LAT, y=LON, mission_type=FENCE)]
    assert validate_items(circle, FENCE)[:2] == (M.MAV_MISSION_INVALID_PARAM1, 0)
    wrong = [MissionItem(0, 5, M.MAV_CMD_NAV_WAYPOINT, x=LAT, y=LON, mission_type=FENCE)]
    assert validate_items(wrong, FENCE)[:2] == (M.MAV_MISSION_UNSUPPORTED, 0)
    assert validate_items(sample_items(RALLY), RALLY)[0] == M.MAV_MISSION_ACCEPTED
    assert validate_items(sample_items(MISSION), RALLY)[0] == M.MAV_MISSION_UNSUPPORTED


def test_validate_items_accepts_design_commands_and_frames():
    ok = [
        wp(0, command=M.MAV_CMD_NAV_TAKEOFF, frame=M.MAV_FRAME_GLOBAL),
        wp(1, frame=M.MAV_FRAME_GLOBAL_INT),
        wp(2, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
        MissionItem(3, 2, M.MAV_CMD_DO_SET_MODE, param1=1, param2=16),  # DRIVE
        MissionItem(4, 2, M.MAV_CMD_DO_SET_MODE, param1=1, param2=(4 << 16) | (4 << 24)),
        MissionItem(5, 2, M.MAV_CMD_NAV_DELAY, param1=2.0),
        MissionItem(6, 2, M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=-1),  # no change
        MissionItem(7, 2, M.MAV_CMD_NAV_RETURN_TO_LAUNCH),
    ]
    assert validate_items(ok, MISSION) == (M.MAV_MISSION_ACCEPTED, None, "")


# ---------------------------------------------------------------- property test
def _message_strategy():
    seq = st.integers(0, 6)
    mission_type = st.sampled_from([MISSION, FENCE, RALLY, 7])
    target = st.sampled_from([(1, 1), (0, 0), (2, 1)])
    command = st.sampled_from([16, 19, 20, 21, 22, 93, 177, 178, 176, 5001, 5003, 5100, 300])
    frame = st.sampled_from([0, 2, 3, 5, 6, 1])
    coord = st.integers(-(2**31), 2**31 - 1) | st.just(LAT)
    fl = st.floats(allow_nan=True, allow_infinity=True, width=32) | st.integers(-2, 6).map(float)

    def item_int(t, s, c, f, p1, p2, x, y, z, mt):
        return M.MAVLink_mission_item_int_message(*t, s, f, c, 0, 1, p1, p2, 0, 0, x, y, z, mt)

    def item(t, s, c, f, p1, p2, x, y, z, mt):
        return M.MAVLink_mission_item_message(*t, s, f, c, 0, 1, p1, p2, 0, 0, x, y, z, mt)

    coords_f = st.floats(allow_nan=True, allow_infinity=True, width=32)
    return st.one_of(
        st.builds(
            lambda t, n, mt: M.MAVLink_mission_count_message(*t, n, mt),
            target,
            st.integers(0, 7),
            mission_type,
        ),
        st.builds(item_int, target, seq, command, frame, fl, fl, coord, coord, fl, mission_type),
        st.builds(item, target, seq, command, frame, fl, fl, coords_f, coords_f, fl, mission_type),
        st.builds(
            lambda t, s, mt: M.MAVLink_mission_request_int_message(*t, s, mt), target, seq, mission_type
        ),
        st.builds(lambda t, s, mt: M.MAVLink_mission_request_message(*t, s, mt), target, seq, mission_type),
        st.builds(lambda t, mt: M.MAVLink_mission_request_list_message(*t, mt), target, mission_type),
        st.builds(
            lambda t, r, mt: M.MAVLink_mission_ack_message(*t, r, mt),
            target,
            st.integers(0, 15),
            mission_type,
        ),
        st.builds(
            lambda t, mt: M.MAVLink_mission_clear_all_message(*t, mt), target, mission_type | st.just(255)
        ),
        st.just(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)),
    )


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(_message_strategy(), st.sampled_from([(255, 190), (254, 1)]), st.floats(0, 2.0)),
        max_size=40,
    )
)
def test_random_messages_never_raise_nor_store_partial_lists(steps):
    stored_lists = []
    server = MissionServer(on_changed=lambda t, items: stored_lists.append((t, items)), timeout_s=1.5)
    now_s = 0.0
    for msg, (sysid, compid), dt in steps:
        now_s += dt
        wire = roundtrip(msg, sysid, compid)
        for out in server.handle(wire, now_s) + server.tick(now_s):
            roundtrip(out, 1, 1)  # every reply encodes
        for t in (MISSION, FENCE, RALLY):
            items = server.items(t)
            assert [i.seq for i in items] == list(range(len(items)))
            assert all(i.mission_type == t for i in items)
            assert validate_items(items, t)[0] == M.MAV_MISSION_ACCEPTED
    for t, items in stored_lists:
        assert validate_items(items, t)[0] == M.MAV_MISSION_ACCEPTED


@settings(max_examples=150, deadline=None)
@given(st.lists(st.lists(_message_strategy(), max_size=3), min_size=6, max_size=6))
def test_other_gcs_noise_never_disturbs_an_upload(noise):
    server = MissionServer()
    a, b = InProcessGcs(server, 255, 190), InProcessGcs(server, 250, 1)
    items = sample_items(MISSION)
    replies = a.count(len(items))
    for seq, burst in enumerate(noise):
        for msg in burst:
            b.send(msg)
        (req,) = replies
        assert req.get_type() == "MISSION_REQUEST_INT" and req.seq == seq
        replies = a.item(items[seq])
    (ack,) = replies
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert list(server.items()) == items
