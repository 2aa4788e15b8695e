"""Onboard logs over MAVLink from a real ``amsim run``: the log protocol (LOG_REQUEST_*) and
MAVLink FTP, driven by a pymavlink client; the downloads read back with DFReader."""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from pymavlink import DFReader, mavutil

from amsim.mavlink.ftp import Err, Op, ardupilot_crc32
from amsim.mavlink.log_services import LogServices
from amsim.params import Params, flatten
from tests.helpers.sitl import SitlProcess, start_sitl, stop_sitl

M = mavutil.mavlink
TIMEOUT_S = 10.0
FORCE = 21196


class Client:
    """A pymavlink ground station on the vehicle's TCP server."""

    def __init__(self, sitl: SitlProcess) -> None:
        self.m = mavutil.mavlink_connection(sitl.tcp_url, source_system=255, source_component=190)
        assert self.m.wait_heartbeat(timeout=TIMEOUT_S) is not None
        self.ftp_seq = 0

    def command(self, cmd: int, *p: float) -> int:
        params = list(p) + [0.0] * (7 - len(p))
        self.m.mav.command_long_send(1, 1, cmd, 0, *params)
        ack = self.m.recv_match(type="COMMAND_ACK", blocking=True, timeout=TIMEOUT_S,
                                condition=f"COMMAND_ACK.command=={cmd}")
        assert ack is not None, f"no COMMAND_ACK for {cmd}"
        return ack.result

    def recv(self, kind: str, timeout: float = TIMEOUT_S):
        return self.m.recv_match(type=kind, blocking=True, timeout=timeout)

    def download(self, log_id: int, ofs: int = 0, count: int = 0xFFFFFFFF) -> bytes:
        self.m.mav.log_request_data_send(1, 1, log_id, ofs, count)
        data = bytearray()
        while True:
            d = self.recv("LOG_DATA")
            assert d is not None, f"LOG_DATA stopped at {ofs + len(data)}"
            assert d.id == log_id and d.ofs == ofs + len(data), (d.ofs, ofs + len(data))
            data += bytes(d.data[:d.count])
            if d.count == 0 or len(data) >= count:
                return bytes(data)

    def ftp(self, op: int, data: bytes = b"", offset: int = 0, session: int = 3,
            size: int | None = None, seq: int | None = None) -> tuple[tuple, bytes]:
        """One FTP request and its reply: (header fields, data)."""
        if seq is None:
            self.ftp_seq += 1
            seq = self.ftp_seq
        size = len(data) if size is None else size
        payload = struct.pack("<HBBBBBBI", seq, session, op, size, 0, 0, 0, offset) + data
        self.m.mav.file_transfer_protocol_send(0, 1, 1, payload.ljust(251, b"\0"))
        r = self.recv("FILE_TRANSFER_PROTOCOL")
        assert r is not None, f"no FTP reply to opcode {op}"
        return _split(r)

    def close(self) -> None:
        self.m.close()


def _split(msg) -> tuple[tuple, bytes]:
    raw = bytes(msg.payload)
    head = struct.unpack("<HBBBBBBI", raw[:12])
    return head, raw[12:12 + head[3]]


@pytest.fixture(scope="module")
def flown() -> Iterator[tuple[SitlProcess, Client]]:
    """A vehicle after one armed period (a takeoff, then a forced disarm)."""
    sitl = start_sitl(speedup=10)
    client = Client(sitl)
    try:
        assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        # an armed HEARTBEAT comes from a control period after the arming: the log is open and
        # has its first MODE (DRIVE) before the takeoff changes it
        beat = client.recv("HEARTBEAT")
        while beat is not None and not beat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED:
            beat = client.recv("HEARTBEAT")
        assert beat is not None, "no armed HEARTBEAT"
        assert client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3) == M.MAV_RESULT_ACCEPTED
        time.sleep(1.5)  # 15 s of sim time
        assert client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE) == M.MAV_RESULT_ACCEPTED
        time.sleep(0.3)
        yield sitl, client
    finally:
        client.close()
        stop_sitl(sitl)


def _disk_log(sitl: SitlProcess, number: int = 1) -> Path:
    assert sitl.state_dir is not None
    return sitl.state_dir / "sysid-1" / "logs" / f"{number:08d}.BIN"


def test_log_list_and_download_match_the_file_and_dfreader_reads_it(flown, tmp_path):
    sitl, c = flown
    c.m.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    entry = c.recv("LOG_ENTRY")
    disk = _disk_log(sitl).read_bytes()
    assert (entry.id, entry.num_logs, entry.last_log_num, entry.size) == (0, 1, 0, len(disk))
    assert abs(entry.time_utc - time.time()) < 600
    data = c.download(0)
    assert data == disk
    out = tmp_path / "down.bin"
    out.write_bytes(data)
    reader = DFReader.DFReader_binary(str(out))
    sims = []
    while (m := reader.recv_match(type=["SIM", "MODE"])) is not None:
        sims.append(m)
    modes = [m.Mode for m in sims if m.get_type() == "MODE"]
    assert modes[0] == "DRIVE" and "TAKEOFF" in modes
    heights = [m.PD for m in sims if m.get_type() == "SIM"]
    assert len(heights) > 125 and min(heights) < heights[0] - 2.0  # it climbed


def test_partial_requests_unknown_ids_and_end(flown):
    sitl, c = flown
    disk = _disk_log(sitl).read_bytes()
    assert c.download(0, 900, 270) == disk[900:1170]  # within the log: no end marker needed
    c.m.mav.log_request_data_send(1, 1, 0, len(disk) - 10, 100)  # past the end: 10 bytes + 0
    last, end = c.recv("LOG_DATA"), c.recv("LOG_DATA")
    assert (last.ofs, last.count) == (len(disk) - 10, 10) and bytes(last.data[:10]) == disk[-10:]
    assert (end.ofs, end.count) == (len(disk), 0)
    c.m.mav.log_request_data_send(1, 1, 7, 0, 90)  # no log 7: an empty answer, not silence
    none = c.recv("LOG_DATA")
    assert (none.id, none.count) == (7, 0)
    c.m.mav.log_request_data_send(1, 1, 0, 0, 0xFFFFFFFF)
    assert c.recv("LOG_DATA") is not None
    c.m.mav.log_request_end_send(1, 1)
    time.sleep(0.3)
    while c.m.recv_match(type="LOG_DATA", blocking=False) is not None:
        pass
    assert c.recv("LOG_DATA", timeout=1.0) is None  # stopped


def test_ftp_lists_reads_and_checks_the_log(flown):
    sitl, c = flown
    disk = _disk_log(sitl).read_bytes()
    head, data = c.ftp(Op.LIST_DIRECTORY, b"/\0")
    assert head[2] == Op.ACK and data.split(b"\0")[0] == b"Dlogs"
    assert c.ftp(Op.LIST_DIRECTORY, b"/\0", offset=1)[0][2] == Op.NAK  # EOF after the last
    head, data = c.ftp(Op.LIST_DIRECTORY, b"/logs")
    assert f"F00000001.BIN\t{len(disk)}".encode() in data.split(b"\0")
    head, data = c.ftp(Op.OPEN_FILE_RO, b"/logs/00000001.BIN\0")
    assert head[2] == Op.ACK and struct.unpack("<I", data)[0] == len(disk)
    # a burst: seq counts up from the request's, the last packet ends it, then NAK EOF
    c.ftp_seq += 1
    payload = struct.pack("<HBBBBBBI", c.ftp_seq, 3, Op.BURST_READ_FILE, 239, 0, 0, 0, 0)
    c.m.mav.file_transfer_protocol_send(0, 1, 1, payload.ljust(251, b"\0"))
    got = bytearray()
    expect_seq = c.ftp_seq + 1
    while True:
        head, data = _split(c.recv("FILE_TRANSFER_PROTOCOL"))
        assert head[0] == expect_seq and head[4] == Op.BURST_READ_FILE
        expect_seq += 1
        if head[2] == Op.NAK:
            assert data == bytes((Err.EOF,))
            break
        assert head[7] == len(got)
        got += data
        if head[5] and len(data) < 239:
            continue  # burst complete at the end of the file; the NAK EOF follows
    assert bytes(got) == disk
    head, data = c.ftp(Op.READ_FILE, offset=1000, size=100)
    assert head[2] == Op.ACK and data == disk[1000:1100]
    assert c.ftp(Op.READ_FILE, offset=len(disk), size=100)[1] == bytes((Err.EOF,))
    head, data = c.ftp(Op.CALC_FILE_CRC32, b"/logs/00000001.BIN")
    assert struct.unpack("<I", data)[0] == ardupilot_crc32(disk)
    assert c.ftp(Op.TERMINATE_SESSION)[0][2] == Op.ACK
    assert c.ftp(Op.READ_FILE, size=10)[1] == bytes((Err.INVALID_SESSION,))


def test_ftp_refuses_every_write_and_unknown_op_with_the_right_nak(flown):
    _, c = flown
    for op in (Op.CREATE_FILE, Op.WRITE_FILE, Op.REMOVE_FILE, Op.CREATE_DIRECTORY,
               Op.REMOVE_DIRECTORY, Op.OPEN_FILE_WO, Op.TRUNCATE_FILE, Op.RENAME):
        head, data = c.ftp(op, b"/logs/00000001.BIN\0")
        assert (head[2], head[4], data) == (Op.NAK, op, bytes((Err.FILE_PROTECTED,))), op.name
    for op in (16, 42, 127):
        head, data = c.ftp(op)
        assert (head[2], data) == (Op.NAK, bytes((Err.UNKNOWN_COMMAND,))), op
    head, data = c.ftp(Op.OPEN_FILE_RO, b"/logs/nothing.bin\0")
    assert data == bytes((Err.FILE_NOT_FOUND,))
    assert c.ftp(Op.LIST_DIRECTORY, b"/nowhere\0")[1] == bytes((Err.FILE_NOT_FOUND,))
    assert c.ftp(Op.OPEN_FILE_RO, b"/logs\0")[1] == bytes((Err.FAIL,))  # a folder
    assert c.ftp(Op.LIST_DIRECTORY, b"")[1] == bytes((Err.INVALID_DATA_SIZE,))
    assert c.ftp(Op.RESET_SESSIONS)[0][2] == Op.ACK


def test_ftp_answers_a_resent_request_with_the_same_reply_and_does_it_once(flown):
    _, c = flown
    first = c.ftp(Op.OPEN_FILE_RO, b"/logs/00000001.BIN\0", session=9)
    again = c.ftp(Op.OPEN_FILE_RO, b"/logs/00000001.BIN\0", session=9, seq=c.ftp_seq)
    assert first == again and first[0][2] == Op.ACK  # not "already open" (Fail)
    assert first[0][0] == c.ftp_seq + 1
    assert c.ftp(Op.OPEN_FILE_RO, b"/logs/00000001.BIN\0", session=9)[1] == bytes((Err.FAIL,))
    assert c.ftp(Op.TERMINATE_SESSION, session=9)[0][2] == Op.ACK


def test_ftp_param_pck_holds_every_parameter(flown):
    _, c = flown
    from MAVProxy.modules.lib.param_ftp import ftp_param_decode

    head, data = c.ftp(Op.OPEN_FILE_RO, b"@PARAM/param.pck?withdefaults=1\0", session=11)
    size = struct.unpack("<I", data)[0]
    blob = bytearray()
    while len(blob) < size:
        head, data = c.ftp(Op.READ_FILE, offset=len(blob), size=239, session=11)
        assert head[2] == Op.ACK
        blob += data
    c.ftp(Op.TERMINATE_SESSION, session=11)
    pdata = ftp_param_decode(bytes(blob))
    values = {n.decode(): v for n, v, _t in pdata.params}
    assert values.keys() == flatten(Params()).keys()
    assert values["NAV_TKO_ALT"] == pytest.approx(flatten(Params())["NAV_TKO_ALT"])


def test_autopilot_version_advertises_ftp(flown):
    _, c = flown
    c.m.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                              M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    v = c.recv("AUTOPILOT_VERSION")
    assert v.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP


def test_erase_keeps_nothing_and_the_list_says_no_logs(tmp_path):
    sitl = start_sitl(speedup=10, state=tmp_path)
    c = Client(sitl)
    try:
        for _ in range(2):
            assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
            time.sleep(0.2)
            assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
        time.sleep(0.2)
        c.m.mav.log_request_list_send(1, 1, 0, 0xFFFF)
        entries = [c.recv("LOG_ENTRY"), c.recv("LOG_ENTRY")]
        assert [(e.id, e.num_logs, e.last_log_num) for e in entries] == [(0, 2, 1), (1, 2, 1)]
        c.m.mav.log_erase_send(1, 1)
        text = c.m.recv_match(type="STATUSTEXT", blocking=True, timeout=TIMEOUT_S,
                              condition="STATUSTEXT.text.startswith('Logs erased')")
        assert text is not None and text.text == "Logs erased: 2"
        c.m.mav.log_request_list_send(1, 1, 0, 0xFFFF)
        e = c.recv("LOG_ENTRY")
        assert (e.id, e.num_logs, e.size) == (0, 0, 0)
        assert not list((tmp_path / "sysid-1" / "logs").glob("*.BIN"))
    finally:
        c.close()
        stop_sitl(sitl)


def test_without_a_state_store_logs_go_to_a_temporary_folder_removed_at_close():
    class _V:
        params = Params()

        def say(self, _text: str) -> None:
            pass

    services = LogServices.for_state_folder(_V(), None)
    folder = services.folder.path
    assert folder.is_dir() and folder.name.startswith("amsim-logs-")
    services.close()
    assert not folder.exists()


def test_random_ftp_requests_each_get_an_answer_and_stray_log_messages_are_ignored(flown):
    """Fuzz: 300 FTP requests of random opcode, session, seq, size, offset and data (no ACK or
    NAK, which are replies): each is answered (seq + 1, its opcode), none stops the vehicle;
    LOG_ENTRY and LOG_DATA, which only vehicles send, are ignored."""
    import random

    _, c = flown
    rng = random.Random(13)
    for _ in range(300):
        op = rng.choice([o for o in range(256) if o not in (Op.ACK, Op.NAK)])
        seq = rng.randrange(65536)
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 240)))
        payload = struct.pack("<HBBBBBBI", seq, rng.randrange(256), op, rng.randrange(256),
                              rng.randrange(256), rng.randrange(2), 0, rng.randrange(2**32)) + data
        c.m.mav.file_transfer_protocol_send(0, 1, 1, payload.ljust(251, b"\0"))
        reply = c.m.recv_match(type="FILE_TRANSFER_PROTOCOL", blocking=True, timeout=TIMEOUT_S,
                               condition=f"FILE_TRANSFER_PROTOCOL.payload[5]=={op}")
        assert reply is not None, f"no answer to opcode {op}"
        head, _ = _split(reply)
        assert head[0] == (seq + 1) & 0xFFFF and head[2] in (Op.ACK, Op.NAK)
    c.m.mav.log_entry_send(0, 1, 0, 0, 0)
    c.m.mav.log_data_send(0, 0, 0, [0] * 90)
    c.m.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    assert c.recv("LOG_ENTRY").num_logs == 1  # still serving
    assert c.ftp(Op.RESET_SESSIONS)[0][2] == Op.ACK
