"""Onboard logs with real external tools: MAVProxy (``log list`` / ``log download``, ``ftp
list``, its FTP parameter fetch on connect) and MAVSDK (``log_files``, ``ftp``)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from pymavlink import DFReader, mavutil

from tests.conftest import SitlProcess, start_sitl, stop_sitl
from tests.test_external_tools import MavProxy

M = mavutil.mavlink
TIMEOUT_S = 30.0


def _one_armed_period(sitl: SitlProcess, seconds: float = 1.0) -> Path:
    """Arm, take off, wait ``seconds`` (wall), force a disarm; the log's path."""
    m = mavutil.mavlink_connection(sitl.tcp_url, source_system=254)
    try:
        assert m.wait_heartbeat(timeout=10) is not None
        for cmd, p in ((M.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0)),
                       (M.MAV_CMD_NAV_TAKEOFF, (0, 0)), (None, None),
                       (M.MAV_CMD_COMPONENT_ARM_DISARM, (0, 21196))):
            if cmd is None:
                time.sleep(seconds)
                continue
            alt = 3.0 if cmd == M.MAV_CMD_NAV_TAKEOFF else 0.0
            m.mav.command_long_send(1, 1, cmd, 0, p[0], p[1], 0, 0, 0, 0, alt)
            ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=10,
                               condition=f"COMMAND_ACK.command=={cmd}")
            assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, (cmd, ack)
        time.sleep(0.3)
    finally:
        m.close()
    assert sitl.state_dir is not None
    path = sitl.state_dir / "sysid-1" / "logs" / "00000001.BIN"
    assert path.is_file()
    return path


@pytest.fixture(scope="module")
def flown() -> Iterator[tuple[SitlProcess, Path]]:
    sitl = start_sitl(speedup=10)
    try:
        yield sitl, _one_armed_period(sitl)
    finally:
        stop_sitl(sitl)


def _records(path: Path) -> dict[str, int]:
    reader = DFReader.DFReader_binary(str(path))
    counts: dict[str, int] = {}
    while (m := reader.recv_msg()) is not None:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    return counts


# --------------------------------------------------------------------------- MAVProxy

def test_mavproxy_log_list_download_and_ftp_list(flown, tmp_path):
    sitl, disk = flown
    mp = MavProxy(sitl.tcp_url, tmp_path)
    try:
        mp.wait_for("Detected vehicle")
        # on connect MAVProxy fetches the parameters by FTP (@PARAM/param.pck)
        mp.wait_for("parameters (ftp)")
        mark = mp.send("log list")
        size = disk.stat().st_size
        mp.wait_for(f"Log 0  numLogs 1 lastLog 0 size {size}", start=mark)
        mark = mp.send("log download 0 got.bin")
        mp.wait_for("Finished downloading got.bin", start=mark)
        got = tmp_path / "got.bin"
        assert got.read_bytes() == disk.read_bytes()
        assert _records(got)["SIM"] > 100
        mark = mp.send("ftp list /logs")
        mp.wait_for("Total size", start=mark)
        listing = mp.output[mark:]
        assert f"00000001.BIN\t{size}" in listing
        mark = mp.send("ftp get /logs/00000001.BIN viaftp.bin")
        mp.wait_for("Wrote", start=mark)
        assert (tmp_path / "viaftp.bin").read_bytes() == disk.read_bytes()
        mark = mp.send("ftp rm /logs/00000001.BIN")
        mp.wait_for("Remove failed", start=mark)  # the NAK (FileProtected), at once
        assert disk.is_file()
        assert "request timed out" not in mp.output
    finally:
        mp.close()


# --------------------------------------------------------------------------- MAVSDK

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.ftp import Ftp, FtpError, FtpResult  # noqa: E402
from mavsdk.plugins.log_files import LogFiles, LogFilesResult  # noqa: E402


@pytest.fixture
def sdk_system(flown):
    sitl, _ = flown
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as m:
        m.add_any_connection(f"tcpout://127.0.0.1:{sitl.tcp_port}")
        system = m.first_autopilot(15.0)
        assert system is not None, "MAVSDK discovered no autopilot"
        yield system


def test_mavsdk_log_files_lists_and_downloads(flown, sdk_system, tmp_path):
    _, disk = flown
    logs = LogFiles(sdk_system)
    entries = logs.get_entries()
    assert [(e.id, e.size_bytes) for e in entries] == [(0, disk.stat().st_size)]
    done = threading.Event()
    results: list = []

    def progress(result, data, _user) -> None:
        if result != LogFilesResult.NEXT:
            results.append(result)
            done.set()

    target = tmp_path / "sdk.bin"
    logs.download_log_file_async(entries[0], str(target), progress)
    assert done.wait(TIMEOUT_S), "download_log_file never finished"
    assert results == [LogFilesResult.SUCCESS]
    assert target.read_bytes() == disk.read_bytes()
    assert _records(target)["GPS"] > 10


def test_mavsdk_ftp_lists_without_blocking_and_is_refused_writes(flown, sdk_system, tmp_path):
    _, disk = flown
    ftp = Ftp(sdk_system)
    listing = ftp.list_directory("/logs")
    names = {e.name: e.size_bytes for e in listing.entries}
    assert names.get("00000001.BIN") == disk.stat().st_size
    root = {e.name for e in ftp.list_directory("/").entries}
    assert "logs" in root
    with pytest.raises(FtpError) as err:
        ftp.remove_file("/logs/00000001.BIN")
    assert err.value.result == FtpResult.FILE_PROTECTED  # NAK FileProtected, not a timeout
    assert disk.is_file()
