"""MAVLink 2 signing (docs/signing.md) against a real ``amsim run --signing-key``.

Who may command the vehicle: a GCS signing with the key; an unsigned or wrongly keyed
GCS still gets telemetry and read-only answers, but its commands, mission and parameter
writes change nothing and are counted; a replayed signed frame is rejected on any
socket; SETUP_SIGNING is accepted only from a loopback TCP client.
"""

from __future__ import annotations

import functools
import hashlib
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.signing import SigningKeyError, SigningState, read_key
from tests.helpers import mav
from tests.helpers.amgcs_cli import amgcs, fails, ok
from tests.helpers.mav import M, connect, custom_mode
from tests.helpers.sitl import ROOT, SitlProcess, start_sitl, stop_sitl

PASSPHRASE = "correct horse battery staple"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()
OTHER_KEY = hashlib.sha256(b"not the key").digest()
HOLD, DRIVE = (4, 3), (16, 0)


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    path = tmp_path / "signing.key"
    path.write_text(PASSPHRASE + "\n", encoding="utf-8")
    return path


@pytest.fixture
def signed_sitl(key_file: Path) -> Iterator[SitlProcess]:
    s = start_sitl("--signing-key", str(key_file))
    yield s
    stop_sitl(s)


def summary(sitl: SitlProcess) -> str:
    """Stop the vehicle; its ``amsim: stopped:`` line."""
    stop_sitl(sitl)
    out = sitl.proc.stdout.read()
    lines = [line for line in out.splitlines() if line.startswith("amsim: stopped:")]
    assert lines, out
    return lines[-1]


# the vehicle under test is system 1: answers from any other system do not count
wait_for = functools.partial(mav.wait_for, sysid=1)
command = functools.partial(mav.command, sysid=1)


def read_param(conn, name: str, seen: list | None = None) -> float:
    """PARAM_REQUEST_READ is read-only: answered signed or not.  Its answer also shows that
    everything sent before it on this socket has been handled."""
    conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == name, seen=seen).param_value


def mission_count(conn) -> int:
    conn.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
    return wait_for(conn, "MISSION_COUNT").count


def upload_two_waypoints(conn) -> int:
    """Upload a two-item mission; the MISSION_ACK type."""
    conn.mav.mission_count_send(1, 1, 2, M.MAV_MISSION_TYPE_MISSION)
    while True:
        m = wait_for(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
        if m.get_type() == "MISSION_ACK":
            return m.type
        conn.mav.mission_item_int_send(1, 1, m.seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                       M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                                       int(47.397742e7) + 100 * (m.seq + 1), int(8.545594e7), 0.0,
                                       M.MAV_MISSION_TYPE_MISSION)


def heartbeat(conn):
    return wait_for(conn, "HEARTBEAT", lambda m: m.autopilot == M.MAV_AUTOPILOT_GENERIC)


def try_writes(conn) -> list:
    """Arm, start a mission upload, set a parameter; what came back until the vehicle had
    handled them."""
    seen: list = []
    conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    conn.mav.mission_count_send(1, 1, 2, M.MAV_MISSION_TYPE_MISSION)
    conn.mav.param_set_send(1, 1, b"FLY_KP_Z", 7.0, M.MAV_PARAM_TYPE_REAL32)
    assert read_param(conn, "FLY_KP_Z", seen) == pytest.approx(2.5)  # unchanged
    return seen


def assert_writes_had_no_effect(conn, seen: list) -> None:
    kinds = {m.get_type() for m in seen}
    assert "COMMAND_ACK" not in kinds and "MISSION_REQUEST_INT" not in kinds, kinds
    assert not heartbeat(conn).base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert mission_count(conn) == 0


# ------------------------------------------------------------------ the key file


def test_key_file_raw_hex_or_passphrase(tmp_path: Path) -> None:
    raw = tmp_path / "raw"
    raw.write_bytes(bytes(range(32)))
    assert read_key(raw) == bytes(range(32))
    hexa = tmp_path / "hex"
    hexa.write_text(bytes(range(32)).hex().upper() + "\n")
    assert read_key(hexa) == bytes(range(32))
    text = tmp_path / "text"
    text.write_text(f"  {PASSPHRASE}\n")
    assert read_key(text) == KEY  # as MAVProxy's "signing setup PASSPHRASE"
    for name, content in (("empty", b""), ("blank", b" \n"), ("zero", bytes(32)), ("bin", b"\xff" * 5)):
        (tmp_path / name).write_bytes(content)
        with pytest.raises(SigningKeyError, match=name):
            read_key(tmp_path / name)
    with pytest.raises(SigningKeyError, match="no such file"):
        read_key(tmp_path / "missing")


def test_bad_key_file_is_one_line_and_exit_1(tmp_path: Path) -> None:
    missing = str(tmp_path / "missing.key")
    run = subprocess.run([sys.executable, "-m", "amsim.cli", "run", "--signing-key", missing, "--tcp", "off",
                          "--state", "off"],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert run.returncode == 1 and "Traceback" not in run.stderr
    assert run.stderr.strip().splitlines() == [f"Error: signing key {missing}: no such file"]
    assert "no such file" in fails(amgcs("--signing-key", missing, "status"))


def test_codec_drops_bad_signatures_and_replays_on_any_socket() -> None:
    gcs = Codec(255, 190, signing=SigningState(KEY), link_id=3)
    vehicle = SigningState(KEY)
    frame = gcs.encode(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    (msg,) = Codec(signing=vehicle).parse(frame, datagram=True)
    assert msg.get_signed()
    assert Codec(signing=vehicle).parse(frame, datagram=True) == []  # same frame, another peer
    forged = Codec(255, 190, signing=SigningState(OTHER_KEY)).encode(
        mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert Codec(signing=vehicle).parse(forged, datagram=True) == []
    (unsigned,) = Codec(signing=vehicle).parse(Codec(255, 190).encode(msg), datagram=True)
    assert not unsigned.get_signed()  # parsed, marked: the vehicle's policy decides
    assert (vehicle.replays, vehicle.bad_signatures) == (1, 1)
    # a forged frame must not move the stream's timestamp (pymavlink's own check does)
    later = gcs.encode(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    assert len(Codec(signing=vehicle).parse(later, datagram=True)) == 1


def test_a_badly_signed_frame_does_not_hold_back_the_next_on_a_stream() -> None:
    """A badly signed frame passed its CRC (the signature block is outside it): skipped whole,
    not rescanned, so a start byte in its signature cannot swallow the frames after it while
    it waits for a length that never comes (the wrongly-keyed GCS test lost frames so)."""
    forged = bytearray(Codec(255, 190, signing=SigningState(OTHER_KEY)).encode(
        mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)))
    forged[-6:-4] = bytes((mavlink.PROTOCOL_MARKER_V2, 255))  # a header asking for 255 more bytes
    honest = Codec(255, 190).encode(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    vehicle = SigningState(KEY)
    got = Codec(signing=vehicle).parse(bytes(forged) + honest)  # one TCP chunk, not a datagram
    assert [m.get_type() for m in got] == ["HEARTBEAT"]
    assert vehicle.bad_signatures == 1


# ------------------------------------------------------------------ against amsim run


def test_signed_gcs_arms_uploads_a_mission_and_sets_a_parameter(signed_sitl) -> None:
    conn = connect(signed_sitl.tcp_url, KEY)
    hb = heartbeat(conn)
    assert hb.get_signed()  # checked against our key by pymavlink
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert upload_two_waypoints(conn) == M.MAV_MISSION_ACCEPTED
    assert mission_count(conn) == 2
    conn.mav.param_set_send(1, 1, b"FLY_KP_Z", 3.0, M.MAV_PARAM_TYPE_REAL32)
    assert wait_for(conn, "PARAM_VALUE", lambda m: m.param_id == "FLY_KP_Z").param_value == \
        pytest.approx(3.0)
    assert "rejected 0 unsigned, 0 badly signed, 0 replayed" in summary(signed_sitl)


def test_unsigned_gcs_gets_telemetry_but_cannot_command(signed_sitl) -> None:
    conn = connect(f"udpin:127.0.0.1:{signed_sitl.udp_port}")  # no key: pymavlink accepts all
    att = wait_for(conn, "ATTITUDE")
    assert att._header.incompat_flags & M.MAVLINK_IFLAG_SIGNED  # telemetry flows, signed
    seen = try_writes(conn)
    assert_writes_had_no_effect(conn, seen)
    warn = next((m for m in getattr(conn, "texts", []) if m.text.startswith("Rejected")), None) \
        or wait_for(conn, "STATUSTEXT", lambda m: m.text.startswith("Rejected"))
    assert "unsigned/badly signed" in warn.text and warn.severity == M.MAV_SEVERITY_WARNING
    line = summary(signed_sitl)
    assert "rejected 3 unsigned, 0 badly signed" in line, line


def test_wrongly_keyed_gcs_cannot_command(signed_sitl) -> None:
    conn = connect(signed_sitl.tcp_url, OTHER_KEY, accept_all=True)
    conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    conn.mav.mission_count_send(1, 1, 2, M.MAV_MISSION_TYPE_MISSION)
    conn.mav.param_set_send(1, 1, b"FLY_KP_Z", 7.0, M.MAV_PARAM_TYPE_REAL32)
    conn.mav.param_request_read_send(1, 1, b"FLY_KP_Z", -1)  # dropped too: badly signed
    time.sleep(1.0)  # let the vehicle read them (absence has no answer to wait for)
    honest = connect(f"udpin:127.0.0.1:{signed_sitl.udp_port}", KEY)
    assert read_param(honest, "FLY_KP_Z") == pytest.approx(2.5)
    assert not heartbeat(honest).base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert mission_count(honest) == 0
    line = summary(signed_sitl)
    assert "0 unsigned, 4 badly signed, 0 replayed" in line, line


def test_replayed_signed_command_is_rejected_on_any_socket(signed_sitl) -> None:
    conn = connect(f"udpin:127.0.0.1:{signed_sitl.udp_port}", KEY)
    captured = conn.mav.command_long_encode(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, *HOLD, 0, 0, 0, 0)
    frame = captured.pack(conn.mav)  # the signed bytes, as an eavesdropper records them
    conn.write(frame)
    assert wait_for(conn, "COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_SET_MODE).result == \
        M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == custom_mode(*HOLD))
    assert command(conn, M.MAV_CMD_DO_SET_MODE, 1, *DRIVE) == M.MAV_RESULT_ACCEPTED
    wait_for(conn, "HEARTBEAT", lambda m: m.custom_mode == custom_mode(*DRIVE))
    seen: list = []
    conn.write(frame)  # the same socket
    read_param(conn, "FLY_KP_Z", seen)
    assert not [m for m in seen if m.get_type() == "COMMAND_ACK"]
    (vehicle_udp,) = conn.clients  # the vehicle's UDP socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other:  # another UDP source
        other.sendto(frame, vehicle_udp)
        with socket.create_connection(("127.0.0.1", signed_sitl.tcp_port)) as tcp:  # another link
            tcp.sendall(frame)
            time.sleep(1.0)  # let the vehicle read them
    assert heartbeat(conn).custom_mode == custom_mode(*DRIVE)
    line = summary(signed_sitl)
    assert "0 badly signed, 3 replayed" in line, line


def test_setup_signing_refused_over_udp_accepted_from_loopback_tcp(signed_sitl) -> None:
    udp = connect(f"udpin:127.0.0.1:{signed_sitl.udp_port}", KEY)
    udp.mav.setup_signing_send(1, 1, list(OTHER_KEY), 0)
    wait_for(udp, "STATUSTEXT", lambda m: "SETUP_SIGNING refused: untrusted link" in m.text)
    assert command(udp, M.MAV_CMD_DO_SET_MODE, 1, *HOLD) == M.MAV_RESULT_ACCEPTED  # old key in force
    tcp = connect(signed_sitl.tcp_url, KEY)
    tcp.mav.setup_signing_send(1, 1, list(OTHER_KEY), 0)  # unsigned? no: signed with the key
    tcp.setup_signing(OTHER_KEY, sign_outgoing=True, allow_unsigned_callback=None)
    wait_for(tcp, "STATUSTEXT", lambda m: "Signing on: key installed" in m.text)
    assert command(tcp, M.MAV_CMD_DO_SET_MODE, 1, *DRIVE) == M.MAV_RESULT_ACCEPTED
    # the all-zero key turns signing off: then an unsigned GCS may command
    tcp.mav.setup_signing_send(1, 1, [0] * 32, 0)
    tcp.disable_signing()
    wait_for(tcp, "STATUSTEXT", lambda m: m.text == "Signing off")
    assert command(tcp, M.MAV_CMD_DO_SET_MODE, 1, *HOLD) == M.MAV_RESULT_ACCEPTED
    line = summary(signed_sitl)
    assert "signing off: rejected 0 unsigned" in line and "1 SETUP_SIGNING" in line, line


def test_unsigned_setup_signing_refused_while_signing_is_on(signed_sitl) -> None:
    tcp = connect(signed_sitl.tcp_url)
    tcp.mav.setup_signing_send(1, 1, [0] * 32, 0)
    wait_for(tcp, "STATUSTEXT", lambda m: "SETUP_SIGNING refused: unsigned" in m.text)
    assert "1 SETUP_SIGNING" in summary(signed_sitl)


def test_amgcs_with_the_key_commands_without_it_says_why_it_fails(signed_sitl, key_file, tmp_path) -> None:
    fast = ("--retry-s", "0.3", "--retries", "1")
    ok(amgcs("--signing-key", str(key_file), *fast, "mode", "HOLD", sitl=signed_sitl, tcp=True))
    err = fails(amgcs(*fast, "mode", "DRIVE", sitl=signed_sitl, tcp=True))
    assert "no answer" in err and "signs its messages" in err and "--signing-key" in err, err
    wrong = tmp_path / "wrong.key"
    wrong.write_text("not the key\n")
    err = fails(amgcs("--signing-key", str(wrong), "--timeout", "2", "status", sitl=signed_sitl, tcp=True))
    assert "wrong --signing-key" in err, err
    status = ok(amgcs("--signing-key", str(key_file), "status", "--json", sitl=signed_sitl, tcp=True))
    assert '"HOLD"' in status


def test_without_a_key_nothing_is_signed(sitl) -> None:
    conn = connect(sitl.tcp_url)
    assert not heartbeat(conn)._header.incompat_flags & M.MAVLINK_IFLAG_SIGNED
    assert command(conn, M.MAV_CMD_DO_SET_MODE, 1, *HOLD) == M.MAV_RESULT_ACCEPTED
    assert "signing" not in summary(sitl)
