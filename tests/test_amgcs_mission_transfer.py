"""The ground side of the mission protocol on a fake clock: every message type lost once."""

from __future__ import annotations

import math

import pytest

from amgcs.link import mission_transfer as mt
from amsim.mavlink.dialect import encode_text, mavlink, roundtrip
from amsim.mission_files import MissionItem, load, set_mode_item
from tests.helpers.sitl import ROOT

M = mavlink
T = mt.TIMEOUT_S
ITEMS = load(ROOT / "missions" / "ground_hop.plan").items


def vehicle(msg):
    """The message as it arrives from the vehicle (system 1, component 1)."""
    return roundtrip(msg, 1, 1)


def request(seq, mission_type=0):
    return vehicle(M.MAVLink_mission_request_int_message(255, 190, seq, mission_type))


def ack(result=M.MAV_MISSION_ACCEPTED, mission_type=0):
    return vehicle(M.MAVLink_mission_ack_message(255, 190, result, mission_type))


def text(words, severity=M.MAV_SEVERITY_WARNING):
    return vehicle(M.MAVLink_statustext_message(severity, encode_text(words, 50)))


def count(n, mission_type=0):
    return vehicle(M.MAVLink_mission_count_message(255, 190, n, mission_type))


def item_msg(seq, item: MissionItem, mission_type=0):
    return vehicle(M.MAVLink_mission_item_int_message(
        255, 190, seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, mission_type))


# --------------------------------------------------------------------------- upload

def test_upload_happy_path_sends_count_then_each_requested_item():
    up = mt.Upload(ITEMS)
    assert up.start(0.0) == [mt.SendCount(5, 0)]
    for seq in range(5):
        out = up.handle(request(seq), 0.1 * seq)
        assert out == [mt.SendItem(seq, ITEMS[seq], 0)]
        assert up.requested == seq + 1
    assert not up.done
    assert up.handle(ack(), 1.0) == []
    assert up.ok and up.result == M.MAV_MISSION_ACCEPTED
    assert up.deadline() == math.inf


def test_upload_lost_count_is_sent_again_then_times_out():
    up = mt.Upload(ITEMS, max_retries=3)
    up.start(0.0)
    assert up.tick(T - 0.01) == []
    assert up.tick(T) == [mt.SendCount(5, 0)]
    assert up.tick(2 * T) == [mt.SendCount(5, 0)]
    assert up.tick(3 * T) == [mt.SendCount(5, 0)]
    assert up.tick(4 * T) == []
    assert up.done and not up.ok
    assert up.failure.kind == "timeout"
    assert "MISSION_COUNT" in up.failure.reason
    assert up.retries_used == 3


def test_upload_lost_item_is_re_requested_and_sent_again():
    up = mt.Upload(ITEMS)
    up.start(0.0)
    assert up.handle(request(0), 0.1) == [mt.SendItem(0, ITEMS[0], 0)]
    # the item was lost: the vehicle asks for seq 0 again
    assert up.handle(request(0), 0.6) == [mt.SendItem(0, ITEMS[0], 0)]
    assert up.handle(request(1), 0.7) == [mt.SendItem(1, ITEMS[1], 0)]


def test_upload_lost_request_makes_the_ground_resend_its_last_item():
    up = mt.Upload(ITEMS)
    up.start(0.0)
    up.handle(request(0), 0.1)
    # the request for seq 1 never arrives
    assert up.tick(0.1 + T) == [mt.SendItem(0, ITEMS[0], 0)]
    assert up.handle(request(1), 2.0) == [mt.SendItem(1, ITEMS[1], 0)]


def test_upload_lost_ack_resends_the_last_item_until_the_ack_comes():
    up = mt.Upload(ITEMS[:1])
    up.start(0.0)
    up.handle(request(0), 0.1)
    assert up.tick(0.1 + T) == [mt.SendItem(0, ITEMS[0], 0)]
    up.handle(ack(), 2.0)  # the vehicle repeats its ACK for the repeated last item
    assert up.ok


def test_upload_of_nothing_ends_with_the_ack():
    up = mt.Upload([])
    assert up.start(0.0) == [mt.SendCount(0, 0)]
    up.handle(ack(), 0.1)
    assert up.ok


def test_upload_rejection_takes_item_and_reason_from_the_vehicle_text():
    up = mt.Upload(ITEMS)
    up.start(0.0)
    for seq in range(5):
        up.handle(request(seq), 0.1)
    up.handle(ack(M.MAV_MISSION_UNSUPPORTED), 0.2)
    assert up.phase is mt.Phase.WAITING_REASON and not up.done
    up.handle(text("Mission upload rejected: item 2: item 2: command 1"), 0.25)
    assert up.done and not up.ok
    f = up.failure
    assert (f.kind, f.result, f.item) == ("rejected", M.MAV_MISSION_UNSUPPORTED, 2)
    assert f.reason == "item 2: command 1"
    assert str(f) == "item 2: command 1 (UNSUPPORTED)"


def test_upload_rejection_without_text_ends_after_the_reason_wait():
    up = mt.Upload(ITEMS, reason_wait_s=1.0)
    up.start(0.0)
    up.handle(request(0), 0.1)
    up.handle(ack(M.MAV_MISSION_INVALID_PARAM1), 0.2)
    assert up.tick(1.1) == []
    assert not up.done
    up.tick(1.2)
    f = up.failure
    assert f.result == M.MAV_MISSION_INVALID_PARAM1 and f.item == 0  # the last item sent
    assert "INVALID_PARAM1" in str(f)


def test_upload_info_texts_are_not_reasons():
    up = mt.Upload(ITEMS[:1])
    up.start(0.0)
    up.handle(request(0), 0.1)
    up.handle(ack(M.MAV_MISSION_DENIED), 0.2)
    up.handle(text("Mode DRIVE", M.MAV_SEVERITY_INFO), 0.3)
    assert not up.done
    up.handle(text("upload refused: busy"), 0.4)
    assert up.failure.reason == "upload refused: busy"


def test_upload_ignores_other_mission_types_and_foreign_messages():
    up = mt.Upload(ITEMS)
    up.start(0.0)
    assert up.handle(request(0, mission_type=1), 0.1) == []
    assert up.handle(ack(mission_type=2), 0.1) == []
    assert up.handle(vehicle(M.MAVLink_heartbeat_message(2, 0, 0, 0, 4, 3)), 0.1) == []
    assert not up.done


def test_upload_request_out_of_range_fails():
    up = mt.Upload(ITEMS[:2])
    up.start(0.0)
    up.handle(request(0), 0.05)
    out = up.handle(request(7), 0.1)
    assert out == [mt.SendAck(M.MAV_MISSION_INVALID_SEQUENCE, 0)]
    assert up.failure.kind == "protocol" and up.failure.item == 7


def test_upload_ignores_late_answers_of_an_earlier_upload():
    """A MISSION_ACK (or request) does not say which upload it belongs to.  The vehicle
    repeats its final ACK for each repeated last item, so a late ACCEPTED of the previous
    upload can arrive after our MISSION_COUNT: it must not end this upload (whose items
    were never sent).  Likewise a late OPERATION_CANCELLED of a timed-out attempt (before
    the vehicle asked us for anything) and a late request beyond our count."""
    up = mt.Upload(ITEMS)
    up.start(0.0)
    assert up.handle(ack(), 0.01) == []  # ACCEPTED, but none of our items went out
    assert up.handle(ack(M.MAV_MISSION_OPERATION_CANCELLED), 0.02) == []
    assert up.handle(request(150), 0.03) == []  # of an earlier 200-item upload
    assert not up.done and up.phase is mt.Phase.RUNNING
    assert up.tick(T) == [mt.SendCount(5, 0)]  # still announcing
    for seq in range(4):
        up.handle(request(seq), T + 0.1)
    assert up.handle(ack(), T + 0.2) == [] and not up.done  # item 4 not sent yet
    up.handle(request(4), T + 0.3)
    up.handle(ack(), T + 0.4)
    assert up.ok
    # once the vehicle has asked for items, a cancel is ours
    up = mt.Upload(ITEMS)
    up.start(0.0)
    up.handle(request(0), 0.1)
    up.handle(ack(M.MAV_MISSION_OPERATION_CANCELLED), 0.2)
    up.tick(0.2 + mt.REASON_WAIT_S)
    assert up.done and up.failure.result == M.MAV_MISSION_OPERATION_CANCELLED
    # an empty list is ACCEPTED at once (nothing tells a late ACK from ours)
    empty = mt.Upload([])
    empty.start(0.0)
    empty.handle(ack(), 0.1)
    assert empty.ok


# --------------------------------------------------------------------------- download

def test_download_happy_path():
    down = mt.Download()
    assert down.start(0.0) == [mt.SendRequestList(0)]
    assert down.handle(count(len(ITEMS)), 0.1) == [mt.SendRequest(0, 0)]
    for seq, it in enumerate(ITEMS):
        out = down.handle(item_msg(seq, it), 0.2)
        if seq < len(ITEMS) - 1:
            assert out == [mt.SendRequest(seq + 1, 0)]
        else:
            assert out == [mt.SendAck(M.MAV_MISSION_ACCEPTED, 0)]
    assert down.ok
    assert down.items == list(ITEMS)


def test_download_lost_request_list_and_lost_count():
    down = mt.Download()
    down.start(0.0)
    assert down.tick(T) == [mt.SendRequestList(0)]  # list request or count lost
    assert down.handle(count(1), 2.0) == [mt.SendRequest(0, 0)]
    assert down.handle(count(1), 2.1) == []  # the count answering the repeat
    assert down.handle(item_msg(0, ITEMS[0]), 2.2) == [mt.SendAck(0, 0)]
    assert down.ok


def test_download_lost_item_is_requested_again_and_duplicates_are_ignored():
    down = mt.Download()
    down.start(0.0)
    down.handle(count(2), 0.1)
    assert down.tick(0.1 + T) == [mt.SendRequest(0, 0)]
    down.handle(item_msg(0, ITEMS[0]), 2.0)
    assert down.handle(item_msg(0, ITEMS[0]), 2.1) == []  # duplicate
    assert down.handle(item_msg(1, ITEMS[1]), 2.2) == [mt.SendAck(0, 0)]
    assert down.items == list(ITEMS[:2])


def test_download_of_an_empty_list_acks_at_once():
    down = mt.Download(mission_type=2)
    down.start(0.0)
    assert down.handle(count(0, 2), 0.1) == [mt.SendAck(0, 2)]
    assert down.ok and down.items == []


def test_download_error_ack_fails_and_silence_times_out():
    down = mt.Download()
    down.start(0.0)
    down.handle(count(3), 0.1)
    down.handle(ack(M.MAV_MISSION_INVALID_SEQUENCE), 0.2)
    assert down.failure.kind == "rejected" and down.failure.result == M.MAV_MISSION_INVALID_SEQUENCE
    quiet = mt.Download(max_retries=2)
    quiet.start(0.0)
    for k in range(1, 4):
        quiet.tick(k * T)
    assert quiet.failure.kind == "timeout" and "MISSION_REQUEST_LIST" in quiet.failure.reason


def test_download_ignores_a_late_cancel_of_an_earlier_upload():
    """The vehicle repeats an upload's OPERATION_CANCELLED over a lossy link; a copy in
    flight when the download starts is no refusal of it."""
    down = mt.Download()
    down.start(0.0)
    assert down.handle(ack(M.MAV_MISSION_OPERATION_CANCELLED), 0.05) == []
    down.handle(count(1), 0.1)
    assert down.handle(ack(M.MAV_MISSION_OPERATION_CANCELLED), 0.15) == []
    assert down.handle(item_msg(0, ITEMS[0]), 0.2) == [mt.SendAck(0, 0)]
    assert down.ok


def test_download_reads_legacy_mission_item_too():
    down = mt.Download()
    down.start(0.0)
    down.handle(count(1), 0.1)
    it = ITEMS[1]
    legacy = vehicle(M.MAVLink_mission_item_message(
        255, 190, 0, it.frame, it.command, 0, 1, *it.params, 0))  # x/y float degrees (float32)
    down.handle(legacy, 0.2)
    got = down.items[0]
    assert got.command == it.command
    assert abs(got.lat_deg - it.lat_deg) < 1e-5 and abs(got.lon_deg - it.lon_deg) < 1e-5


# --------------------------------------------------------------------------- clear

def test_clear_lost_then_accepted_and_refused():
    c = mt.Clear(255)
    assert c.start(0.0) == [mt.SendClearAll(255)]
    assert c.tick(T) == [mt.SendClearAll(255)]
    c.handle(ack(mission_type=255), 2.0)
    assert c.ok
    refused = mt.Clear(0)
    refused.start(0.0)
    refused.handle(ack(M.MAV_MISSION_DENIED), 0.1)
    assert refused.failure.result == M.MAV_MISSION_DENIED


# --------------------------------------------------------------------------- items

@pytest.mark.parametrize("it", [*ITEMS, set_mode_item("DRIVE")])
def test_items_survive_mission_item_int(it):
    down = mt.Download()
    down.start(0.0)
    down.handle(count(1), 0.0)
    down.handle(item_msg(0, it), 0.0)
    back = down.items[0]
    assert back.command == it.command and back.frame == it.frame
    for a, b in zip(back.params, it.params, strict=True):
        assert (math.isnan(a) and math.isnan(b)) or abs(a - b) < 1e-6


def test_result_names():
    assert mt.result_name(M.MAV_MISSION_UNSUPPORTED_FRAME) == "UNSUPPORTED_FRAME"
    assert mt.result_name(99) == "result 99"
