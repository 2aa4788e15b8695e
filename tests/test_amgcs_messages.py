"""amgcs's handling of what the vehicle sends, without a link: long STATUSTEXTs sent in
chunks and joined again, and the ``fly`` verdict taken from the mission state."""

from __future__ import annotations

import itertools

import pytest

from amgcs.flight import Flight
from amgcs.link import Client
from amgcs.telemetry import StatusTextJoiner, whole_texts
from amsim.mavlink.dialect import STATUSTEXT_LEN, mavlink, roundtrip, statustext_messages
from amsim.mission_files import MissionItem

M = mavlink
TOUCHDOWN = "Touchdown on water at 0.50 m/s (impact 0.62 J), now SAIL"


def wire(msgs, src=(1, 1)):
    """The messages as a ground station receives them."""
    return [roundtrip(m, *src) for m in msgs]


# --------------------------------------------------------------------------- the vehicle's side

@pytest.mark.parametrize("length", [0, 1, 49, 50, 51, 99, 100, 101, 250])
def test_statustext_chunks_as_the_spec_says(length):
    text = "".join(itertools.islice(itertools.cycle("abcdefghij"), length))
    msgs = wire(statustext_messages(M.MAV_SEVERITY_INFO, text, 7))
    if length <= STATUSTEXT_LEN:
        assert len(msgs) == 1 and msgs[0].id == 0 and msgs[0].text == text
        return
    assert [m.chunk_seq for m in msgs] == list(range(len(msgs)))
    assert {m.id for m in msgs} == {7} and {m.severity for m in msgs} == {M.MAV_SEVERITY_INFO}
    # every chunk but the last is full; the last is shorter (a NUL ends it), empty when
    # the text fills its last chunk exactly
    assert all(len(m.text) == STATUSTEXT_LEN for m in msgs[:-1]) and len(msgs[-1].text) < STATUSTEXT_LEN
    assert "".join(m.text for m in msgs) == text


def test_statustext_chunked_id_must_be_nonzero():
    with pytest.raises(ValueError):
        statustext_messages(M.MAV_SEVERITY_INFO, TOUCHDOWN, 0)
    # a short text never needs one
    assert statustext_messages(M.MAV_SEVERITY_INFO, "Armed", 0)[0].id == 0


# --------------------------------------------------------------------------- joining

def test_joiner_hands_on_a_long_text_whole_once_its_last_chunk_arrived():
    joiner = StatusTextJoiner()
    first, last = wire(statustext_messages(M.MAV_SEVERITY_NOTICE, TOUCHDOWN, 5))
    assert joiner.feed(first) == []
    assert joiner.feed(last) == [(M.MAV_SEVERITY_NOTICE, TOUCHDOWN)]
    assert joiner.feed(last) == []  # the link repeated it: already handed on
    # the vehicle restarted and numbers its texts from 1 again: another text under id 5
    again = "Touchdown on ground at 0.40 m/s (impact 0.30 J), now DRIVE"
    assert [t for m in wire(statustext_messages(M.MAV_SEVERITY_NOTICE, again, 5))
            for t in joiner.feed(m)] == [(M.MAV_SEVERITY_NOTICE, again)]
    (short,) = wire(statustext_messages(M.MAV_SEVERITY_INFO, "Armed", 6))
    assert joiner.feed(short) == [(M.MAV_SEVERITY_INFO, "Armed")]


def test_joiner_puts_reordered_chunks_in_order():
    joiner = StatusTextJoiner()
    text = "x" * 50 + "y" * 50 + "z" * 7
    a, b, c = wire(statustext_messages(M.MAV_SEVERITY_INFO, text, 9))
    assert joiner.feed(c) == [] and joiner.feed(a) == []
    assert joiner.feed(b) == [(M.MAV_SEVERITY_INFO, text)]


def test_joiner_marks_lost_chunks_when_the_next_text_begins():
    joiner = StatusTextJoiner()
    a, _lost, c = wire(statustext_messages(M.MAV_SEVERITY_INFO, "x" * 50 + "y" * 50 + "z", 1))
    assert joiner.feed(a) == [] and joiner.feed(c) == []
    first, _lost_last = wire(statustext_messages(M.MAV_SEVERITY_INFO, TOUCHDOWN, 2))
    assert joiner.feed(first) == [(M.MAV_SEVERITY_INFO, "x" * 50 + "..." + "z")]
    (short,) = wire(statustext_messages(M.MAV_SEVERITY_INFO, "Armed", 3))
    assert joiner.feed(short) == [(M.MAV_SEVERITY_INFO, TOUCHDOWN[:50] + "..."),
                                  (M.MAV_SEVERITY_INFO, "Armed")]


def test_joiner_keeps_senders_apart():
    joiner = StatusTextJoiner()
    one = wire(statustext_messages(M.MAV_SEVERITY_INFO, TOUCHDOWN, 4), src=(1, 1))
    two = wire(statustext_messages(M.MAV_SEVERITY_INFO, TOUCHDOWN.upper(), 4), src=(2, 1))
    assert joiner.feed(one[0]) == [] and joiner.feed(two[0]) == []
    assert joiner.feed(two[1]) == [(M.MAV_SEVERITY_INFO, TOUCHDOWN.upper())]
    assert joiner.feed(one[1]) == [(M.MAV_SEVERITY_INFO, TOUCHDOWN)]


def test_client_state_and_reasons_carry_the_whole_text():
    """What the status display, the refusal reasons and ``fly`` read."""
    client = Client()
    client._process(roundtrip(M.MAVLink_heartbeat_message(M.MAV_TYPE_GROUND_ROVER, 0, 0, 0, 3, 3), 1, 1))
    mark = client.text_mark()
    handed = [client._process(m) for m in wire(statustext_messages(M.MAV_SEVERITY_WARNING, TOUCHDOWN, 8))]
    assert handed[0] == [] and [m.text for m in handed[1]] == [TOUCHDOWN]
    assert client.state.texts[-1].text == TOUCHDOWN
    assert client.texts_since(mark) == [TOUCHDOWN]
    # a replayed .tlog (the raw chunks) is joined the same way
    joiner = StatusTextJoiner()
    chunks = wire(statustext_messages(M.MAV_SEVERITY_WARNING, TOUCHDOWN, 8))
    assert [m.text for c in chunks for m in whole_texts(c, joiner)] == [TOUCHDOWN]


# --------------------------------------------------------------------------- fly's verdict

HOP = (MissionItem.from_params(M.MAV_CMD_NAV_TAKEOFF, 3, (0, 0, 0, 0, 47.4, 8.5, 3.0)),
       MissionItem.from_params(M.MAV_CMD_NAV_WAYPOINT, 3, (0, 0, 0, 0, 47.4, 8.5, 3.0)),
       MissionItem.from_params(M.MAV_CMD_NAV_LAND, 3, (0, 0, 0, 0, 47.4, 8.5, 0.0)))


def flight(items=HOP) -> tuple[Client, Flight, list[str]]:
    client = Client()
    client._process(roundtrip(M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, 0, 129, 0, 4, 3), 1, 1))
    echoed: list[str] = []
    return client, Flight(client.state, 3600.0, echoed.append, items), echoed


def feed(client: Client, fl: Flight, msg) -> bool:
    return any(fl.feed(client.state, m.get_type()) for m in client._process(roundtrip(msg, 1, 1)))


def test_fly_does_not_end_on_the_words_mission_complete():
    client, fl, echoed = flight()
    text = M.MAVLink_statustext_message(M.MAV_SEVERITY_INFO, b"Mission complete in 10 s", 0, 0)
    assert not feed(client, fl, text) and not fl.completed
    assert echoed[-1].endswith("Mission complete in 10 s")  # shown, not taken as the end


def test_fly_ends_when_the_last_item_is_reached():
    client, fl, _ = flight()
    assert not feed(client, fl, M.MAVLink_mission_item_reached_message(1))
    assert feed(client, fl, M.MAVLink_mission_item_reached_message(2)) and fl.completed


def test_fly_ends_on_mission_state_complete():
    client, fl, _ = flight()
    assert not feed(client, fl, M.MAVLink_mission_current_message(1, 3, M.MISSION_STATE_ACTIVE, 1))
    assert feed(client, fl, M.MAVLink_mission_current_message(2, 3, M.MISSION_STATE_COMPLETE, 0))
    assert fl.completed


def test_fly_a_last_do_jump_is_reached_every_lap():
    jump = MissionItem.from_params(M.MAV_CMD_DO_JUMP, 2, (0, 2, 0, 0, 0, 0, 0))
    client, fl, _ = flight((*HOP, jump))
    assert not feed(client, fl, M.MAVLink_mission_item_reached_message(3)) and not fl.completed
